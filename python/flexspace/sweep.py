"""Monte-Carlo and parameter sweeps over a scenario.

A sweep file (TOML) names a scenario, the parameters to vary and how, the schemes, the number of
runs and a seed. Every run's parameters are drawn up front from one seeded generator, so the
table is the same whichever executor runs it and however it is chunked. Chunks of runs are
executed by the C++ batch entry point (threads, GIL released) locally or as Dask tasks, and each
chunk is written atomically (write then rename) so an interrupted sweep resumes where it stopped.

    flexspace sweep SWEEP.toml --out DIR [--executor local|dask] [--scheduler tcp://host:port] [--resume]
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import secrets
import socket
import time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .config import (
    FLIGHT_SCHEMES,
    SCHEMES,
    ConfigError,
    Scenario,
    load_scenario,
    read_toml,
    scenario_from_mapping,
    scenario_path,
)
from .guards import read_regular_text
from .outputs import save_figure, write_text_atomic
from .specs import controller_spec, core_controller_config, core_simulation_config, initial_state
from .status import ControlLimits, control_status, is_ok

DISTRIBUTIONS = ("uniform", "normal", "loguniform", "grid")
METRICS = ("tracking_error_after", "deflection_late", "peak_torque", "energy_used", "diverged")
# Scenario fields a sweep may vary: "section.field" or "section.field[i]" for vector fields.
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
MAX_RUNS = 10_000_000  # drawn points x grid size x schemes: beyond this the table alone is gigabytes
_TARGET = re.compile(r"^(plant|nominal|controller|rbf|lqr|simulation|initial)\.([A-Za-z_0-9]+)(?:\[(\d+)\])?$")


@dataclasses.dataclass(frozen=True)
class Parameter:
    name: str
    target: str
    distribution: str
    low: float = math.nan
    high: float = math.nan
    mean: float = math.nan
    std: float = math.nan
    values: tuple[float, ...] = ()
    relative: bool = False  # draw a factor and multiply the scenario's value


@dataclasses.dataclass(frozen=True)
class Sweep:
    scenario: Scenario
    parameters: tuple[Parameter, ...]
    schemes: tuple[str, ...] = ("hybrid",)
    runs: int = 100
    seed: int = 0
    chunk_size: int = 50
    t_settle: float = 4.0
    t_late: float = 7.0
    success_error: float = 0.05  # [rad] a run "succeeds" if it completes and every late |e| is below
    text: str = ""  # the sweep file as given, stored with the results
    schemes_given: bool = True  # False: the file has no `schemes`, the scenario's own scheme runs


def _err(msg: str) -> ConfigError:
    return ConfigError(msg)


def _parse_parameter(name: str, t: Mapping[str, Any]) -> Parameter:
    where = f"parameters.{name}"
    allowed = {"target", "distribution", "low", "high", "mean", "std", "values", "relative"}
    unknown = sorted(set(t) - allowed)
    if unknown:
        raise _err(f"unknown key(s) in [{where}]: {', '.join(unknown)} (allowed: {', '.join(sorted(allowed))})")
    if not _NAME.match(name):
        raise _err(
            f"parameter name {name!r} is invalid: use letters, digits and _ (it becomes the CSV column param_{name})"
        )
    target = t.get("target")
    if not isinstance(target, str) or not _TARGET.match(target):
        raise _err(f"[{where}].target = {target!r} must look like 'plant.m1' or 'initial.theta[1]'")
    dist = t.get("distribution", "uniform")
    if dist not in DISTRIBUTIONS:
        raise _err(f"[{where}].distribution = {dist!r} is not one of {', '.join(DISTRIBUTIONS)}")

    def num(key: str) -> float:
        v = t.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise _err(f"[{where}].{key} = {v!r} must be a finite number (required for {dist})")
        return float(v)

    p: dict[str, Any] = {
        "name": name,
        "target": target,
        "distribution": dist,
        "relative": t.get("relative", False),
    }
    if not isinstance(p["relative"], bool):
        raise _err(f"[{where}].relative = {p['relative']!r} must be true or false (a TOML boolean, not a string)")
    if dist in ("uniform", "loguniform"):
        p["low"], p["high"] = num("low"), num("high")
        if not p["low"] < p["high"]:
            raise _err(f"[{where}]: low = {p['low']} must be below high = {p['high']}")
        if dist == "loguniform" and p["low"] <= 0:
            raise _err(f"[{where}].low = {p['low']} must be positive for loguniform")
    elif dist == "normal":
        p["mean"], p["std"] = num("mean"), num("std")
        if p["std"] <= 0:
            raise _err(f"[{where}].std = {p['std']} must be positive")
    else:
        vals = t.get("values")
        if not isinstance(vals, list) or not vals:
            raise _err(f"[{where}].values must be a non-empty list for grid")
        for i, v in enumerate(vals):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
                raise _err(f"[{where}].values[{i}] = {v!r} must be a finite number")
        p["values"] = tuple(float(v) for v in vals)
    return Parameter(**p)


def sweep_from_mapping(data: Mapping[str, Any], base_dir: Path | None = None, text: str = "") -> Sweep:
    allowed = {"scenario", "schemes", "runs", "seed", "chunk_size", "t_settle", "t_late", "success_error", "parameters"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise _err(f"unknown key(s) in the sweep file: {', '.join(unknown)} (allowed: {', '.join(sorted(allowed))})")
    ref = data.get("scenario", "bundled:paper")
    if isinstance(ref, str):
        scenario = load_scenario(scenario_path(ref, base_dir))
    elif isinstance(ref, Mapping):
        scenario = scenario_from_mapping(ref)
    else:
        raise _err(f"scenario = {ref!r} must be a path, 'bundled:NAME' or an inline table")
    schemes_given = "schemes" in data
    schemes = data.get("schemes", [scenario.controller.scheme])  # none given: the scenario's own
    if not isinstance(schemes, list) or not schemes or any(s not in SCHEMES for s in schemes):
        raise _err(f"schemes = {schemes!r} must be a non-empty list of {', '.join(SCHEMES)}")

    def posint(key: str, default: int) -> int:
        v = data.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise _err(f"{key} = {v!r} must be a positive integer")
        if v > MAX_RUNS:
            raise _err(f"{key} = {v!r} is too large (at most {MAX_RUNS})")
        return v

    duration = float(scenario.simulation.duration)

    def time_in_run(key: str, default: float) -> float:
        v = data.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise _err(f"{key} = {v!r} must be a finite number of seconds")
        if not 0.0 <= float(v) <= duration:
            raise _err(f"{key} = {v!r} s must lie in [0, duration = {duration:g} s] of the scenario")
        return float(v)

    success_error = data.get("success_error", 0.05)
    if (
        isinstance(success_error, bool)
        or not isinstance(success_error, (int, float))
        or not (math.isfinite(float(success_error)) and success_error > 0)
    ):
        raise _err(f"success_error = {success_error!r} must be a positive finite number [rad]")

    params_t = data.get("parameters", {})
    if not isinstance(params_t, Mapping) or not params_t:
        raise _err("[parameters] must hold at least one table, e.g. [parameters.link1_mass]")
    parameters = tuple(_parse_parameter(k, v) for k, v in params_t.items())
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _err(f"seed = {seed!r} must be a non-negative integer")
    sweep = Sweep(
        scenario=scenario,
        parameters=parameters,
        schemes=tuple(schemes),
        runs=posint("runs", 100),
        seed=seed,
        chunk_size=posint("chunk_size", 50),
        t_settle=time_in_run("t_settle", 4.0),
        t_late=time_in_run("t_late", 7.0),
        success_error=float(success_error),
        text=text,
        schemes_given=schemes_given,
    )
    for p in parameters:  # fail early on a target the scenario does not have
        apply_parameters(scenario, {p.target: _base_value(scenario, p.target)})
    grid = math.prod(len(p.values) for p in parameters if p.distribution == "grid")
    if sweep.runs * grid * len(sweep.schemes) > MAX_RUNS:
        raise _err(
            f"runs = {sweep.runs} x {grid} grid points x {len(sweep.schemes)} schemes = "
            f"{sweep.runs * grid * len(sweep.schemes)} runs is more than {MAX_RUNS}"
        )
    return sweep


def schemes_text(sweep: Sweep) -> str:
    """Which schemes a sweep runs, and where that came from, in words."""
    where = "the sweep file's schemes" if sweep.schemes_given else "the scenario's [controller].scheme"
    return f"{', '.join(sweep.schemes)} ({where})"


def load_sweep(path: str | Path) -> Sweep:
    path = Path(path)
    text, data = read_toml(path, "sweep")
    try:
        return sweep_from_mapping(data, base_dir=path.parent, text=text)
    except ConfigError as exc:
        raise _err(f"{path}: {exc}") from exc


# ---------------------------------------------------------------------------------------------
# Drawing the runs


def _split(target: str) -> tuple[str, str, int | None]:
    m = _TARGET.match(target)
    assert m is not None
    return m.group(1), m.group(2), None if m.group(3) is None else int(m.group(3))


def _base_value(scenario: Scenario, target: str) -> float:
    section, field, index = _split(target)
    obj = getattr(scenario, section)
    if not hasattr(obj, field):
        raise _err(f"sweep target {target!r}: [{section}] has no field {field!r}")
    v = getattr(obj, field)
    if index is not None:
        if not isinstance(v, tuple) or index >= len(v):
            raise _err(f"sweep target {target!r}: {section}.{field} has no entry {index}")
        v = v[index]
    if isinstance(v, tuple):
        raise _err(f"sweep target {target!r} is a vector: give an index, e.g. {target}[0]")
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _err(f"sweep target {target!r} is not numeric")
    return float(v)


def apply_parameters(scenario: Scenario, values: Mapping[str, float]) -> Scenario:
    """A copy of `scenario` with each dotted target set (validated again)."""
    by_section: dict[str, dict[str, Any]] = {}
    for target, value in values.items():
        section, field, index = _split(target)
        obj = getattr(scenario, section)
        if not hasattr(obj, field):
            raise _err(f"sweep target {target!r}: [{section}] has no field {field!r}")
        changes = by_section.setdefault(section, {})
        current = changes.get(field, getattr(obj, field))
        if index is not None:
            lst = list(current)
            lst[index] = float(value)
            changes[field] = tuple(lst)
        else:
            changes[field] = (
                int(round(value)) if isinstance(current, int) and not isinstance(current, bool) else float(value)
            )
    out = scenario
    if "plant" in by_section:
        # Robustness: the plant changes, the controller's belief does not. Pin the nominal model
        # (and the LQR design) to the scenario's own plant values for every swept plant field.
        pinned = {k: getattr(scenario.plant, k) for k in by_section["plant"]} | dict(scenario.nominal.params)
        by_section.setdefault("nominal", {}).setdefault("params", pinned)
        by_section.setdefault("lqr", {}).setdefault("flexible_blocks", "nominal")
    for section, changes in by_section.items():
        try:
            out = out.replace(section, **changes)
        except (TypeError, ValueError) as exc:
            raise _err(f"sweep: {exc}") from exc
    return out


def draw(sweep: Sweep) -> tuple[list[str], np.ndarray]:
    """(names, values) with one row per run (schemes expand later). Grid parameters form a
    Cartesian product that is repeated `runs` times with the random parameters drawn anew."""
    rng = np.random.default_rng(sweep.seed)
    grid = [p for p in sweep.parameters if p.distribution == "grid"]
    rand = [p for p in sweep.parameters if p.distribution != "grid"]
    points = (
        np.array(np.meshgrid(*[p.values for p in grid], indexing="ij")).reshape(len(grid), -1).T
        if grid
        else np.zeros((1, 0))
    )
    n = sweep.runs * points.shape[0]
    cols: dict[str, np.ndarray] = {}
    for j, p in enumerate(grid):
        cols[p.name] = np.tile(points[:, j], sweep.runs)
    for p in rand:
        if p.distribution == "uniform":
            cols[p.name] = rng.uniform(p.low, p.high, n)
        elif p.distribution == "loguniform":
            cols[p.name] = np.exp(rng.uniform(math.log(p.low), math.log(p.high), n))
        else:
            cols[p.name] = rng.normal(p.mean, p.std, n)
    names = [p.name for p in sweep.parameters]
    values = np.column_stack([cols[k] for k in names]) if names else np.zeros((n, 0))
    base = np.array([_base_value(sweep.scenario, p.target) for p in sweep.parameters])
    relative = np.array([p.relative for p in sweep.parameters], dtype=bool)
    values = np.where(relative[None, :], values * base[None, :], values)
    return names, values


# ---------------------------------------------------------------------------------------------
# Running a chunk


# The schemes whose design reads the plant only through the nominal model (and its n_modes): for
# them, runs that differ only in the plant share one design. An LQR designed on the plant's own
# flexible blocks is left out.
_DESIGN_SHARED_SCHEMES = ("computed_torque", "rbf", "hybrid", "hybrid_without_rbf")


def _design_key(sc: Scenario) -> str | None:
    if sc.controller.scheme not in _DESIGN_SHARED_SCHEMES or sc.lqr.flexible_blocks != "nominal":
        return None
    return repr((sc.controller, sc.rbf, sc.lqr, sc.nominal, sc.nominal_params, sc.trajectory, sc.plant.n_modes))


# The flight designs of this process by the hash of their whole design scenario: the chunks of a
# sweep run one after the other here (the local executor) share them.
_FLIGHT_DESIGNS: dict[str, Any] = {}


def design_scenario(sweep: Sweep, sc: Scenario) -> Scenario:
    """What a run's controller is designed on. The flight schemes' design (its plant step, its
    sampled-data check) would otherwise read the drawn plant, which the controller does not
    know: it is made on the sweep scenario's plant, the nominal values, so one design serves
    every drawn plant of a grid point (the run itself integrates its drawn plant at the step
    chosen for it)."""
    if sc.controller.scheme not in FLIGHT_SCHEMES or sc.plant.n_modes != sweep.scenario.plant.n_modes:
        return sc
    return dataclasses.replace(sc, plant=sweep.scenario.plant)


def _items(sweep: Sweep, values: np.ndarray, rows: Iterable[int]) -> tuple[list, list[str]]:
    from . import design_cache

    items, errors = [], []
    designs: dict[str, Any] = {}  # design key -> the C++ controller config made for it (or its refusal)
    for k in rows:
        scheme = sweep.schemes[k % len(sweep.schemes)]
        run_values = values[k // len(sweep.schemes)]
        try:
            sc = apply_parameters(sweep.scenario, {p.target: v for p, v in zip(sweep.parameters, run_values)})
            sc = sc.with_scheme(scheme)
            target = design_scenario(sweep, sc)
            key = _design_key(sc) if target is sc else design_cache.key("sweep design", target)
            memo = designs if target is sc else _FLIGHT_DESIGNS  # the latter keyed by every input: kept across chunks
            controller = memo.get(key) if key is not None else None
            if controller is None:
                try:
                    controller = core_controller_config(controller_spec(target))
                except (ValueError, np.linalg.LinAlgError) as exc:
                    controller = exc  # refused once for every run that shares the design
                if key is not None:
                    if len(memo) > 256:
                        memo.clear()
                    memo[key] = controller
            if isinstance(controller, Exception):
                raise controller
            q0, qd0 = initial_state(sc)
            sim = core_simulation_config(sc)  # resolves dt = "auto" for this plant
            items.append((sc.plant.to_cpp(), controller, sim, q0, qd0))
            errors.append("")
        except (ValueError, np.linalg.LinAlgError) as exc:  # a drawn point with no valid design
            items.append(None)
            errors.append(f"invalid: {exc}")
    return items, errors


def _run_metrics(table: Mapping[str, np.ndarray], i: int) -> dict[str, Any]:
    return {
        # A run that never reached t_settle has no tracking figure: control_status says unverified.
        "tracking_error_after": table["tracking_error_after"][i],
        "peak_torque": table["peak_torque"][i],
        "peak_torque_command": table["peak_torque_command"][i],
        "saturated_fraction": table["saturated_fraction"][i],
        "tip_deflection_max": table["tip_deflection_max"][i],
    }


def run_chunk(sweep: Sweep, values: np.ndarray, start: int, stop: int, threads: int = 0) -> dict[str, np.ndarray]:
    """Runs rows [start, stop) of the sweep table (rows = runs x schemes) in the C++ batch."""
    rows = list(range(start, stop))
    items, errors = _items(sweep, values, rows)
    valid = [it for it in items if it is not None]
    batch = (
        _core.run_batch(valid, threads=threads or (os.cpu_count() or 1), t_settle=sweep.t_settle, t_late=sweep.t_late)
        if valid
        else None
    )
    if valid and any(str(s).startswith("interrupted") for s in batch["status"]):
        raise KeyboardInterrupt  # a chunk with unfinished runs is never written as a whole one
    n = len(rows)
    out = {
        "run": np.array([r // len(sweep.schemes) for r in rows], dtype=np.int64),
        "scheme": np.array([sweep.schemes[r % len(sweep.schemes)] for r in rows]),
        "status": np.array(errors, dtype=object),
        "t_stop": np.full(n, np.nan),
        "energy_used": np.full(n, np.nan),
        "tip_deflection_max": np.full(n, np.nan),
        "saturated_fraction": np.full(n, np.nan),
        "integrator": np.array([sweep.scenario.simulation.integrator] * n),
        "dt": np.full(n, np.nan),
        "wall_time_s": np.full(n, np.nan),
    }
    for k in ("tracking_error_after", "peak_torque", "peak_torque_command"):
        out[k] = np.full((n, 3), np.nan)
    out["deflection_late"] = np.full((n, sweep.scenario.plant.n_modes), np.nan)
    j = 0
    for i, it in enumerate(items):
        if it is None:
            continue
        out["status"][i] = batch["status"][j]
        out["t_stop"][i] = batch["t_stop"][j]
        out["energy_used"][i] = batch["energy_used"][j]
        out["tip_deflection_max"][i] = batch["tip_deflection_max"][j]
        out["dt"][i] = it[2].dt
        out["wall_time_s"][i] = batch["wall_time_s"][j]
        out["tracking_error_after"][i] = batch["tracking_error_after"][j]
        out["peak_torque"][i] = batch["peak_torque"][j]
        out["peak_torque_command"][i] = batch["peak_torque_command"][j]
        out["saturated_fraction"][i] = batch["saturated_fraction"][j]
        out["deflection_late"][i] = batch["deflection_late"][j][: sweep.scenario.plant.n_modes]
        j += 1
    out["diverged"] = np.array([s != "" for s in out["status"]])
    # What the run was for: flexspace.status.control_status with the sweep's success_error as
    # the tracking limit (torque and tip-deflection limits from the scenario's [status]).
    limits = dataclasses.replace(
        ControlLimits.from_scenario(sweep.scenario), tracking_error=sweep.success_error, t_settle=sweep.t_settle
    )
    out["control_status"] = np.array(
        [
            str(s) if str(s).startswith("invalid") else control_status(str(s), _run_metrics(out, i), limits)
            for i, s in enumerate(out["status"])
        ],
        dtype=object,
    )
    out["success"] = np.array([is_ok(c) for c in out["control_status"]])
    names, _ = [p.name for p in sweep.parameters], None
    for c, name in enumerate(names):
        out[f"param_{name}"] = values[out["run"], c]
    return out


# ---------------------------------------------------------------------------------------------
# Table I/O (CSV, one chunk per file, atomic)


def columns(table: Mapping[str, np.ndarray]) -> tuple[list[str], list[np.ndarray]]:
    names, cols = [], []
    for key, v in table.items():
        if v.ndim == 2:
            for i in range(v.shape[1]):
                names.append(f"{key}{i}")
                cols.append(v[:, i])
        else:
            names.append(key)
            cols.append(v)
    return names, cols


TRAILER = "# end rows="


def table_text(table: Mapping[str, np.ndarray], trailer: bool = True) -> str:
    """CSV text; with ``trailer`` a last line ``# end rows=N fnv1a64=H`` proves the chunk whole
    (N data rows, H the FNV-1a 64 of every byte before the trailer)."""
    from .flight_config import fnv1a64

    names, cols = columns(table)
    lines = [",".join(names)] + [",".join(_cell(x) for x in row) for row in zip(*cols)]
    text = "\n".join(lines) + "\n"
    if trailer:
        text += f"{TRAILER}{len(lines) - 1} fnv1a64={fnv1a64(text.encode()):016x}\n"
    return text


def write_table_atomic(table: Mapping[str, np.ndarray], path: Path, trailer: bool = False) -> None:
    write_text_atomic(path, table_text(table, trailer))


def chunk_problem(
    path: Path, start: int, stop: int, n_schemes: int, sweep: Sweep | None = None, values: np.ndarray | None = None
) -> str:
    """Empty when the chunk file holds exactly rows [start, stop) and its trailer matches; else
    what is wrong (for the resume message). With ``sweep`` and ``values`` (the drawn table) the
    chunk's schemes and every ``param_*`` column must be this sweep's too: a chunk copied from
    another sweep proves itself whole but holds other runs."""
    from .flight_config import fnv1a64

    try:
        text = read_regular_text(path, "sweep chunk", chunk_byte_limit(stop - start))
    except (OSError, ValueError) as exc:
        return f"unreadable ({exc})"
    body, _, last = text.rstrip("\n").rpartition("\n")
    if not last.startswith(TRAILER):
        return "no end line (torn or cut)"
    body += "\n"
    m = re.fullmatch(r"# end rows=(\d+) fnv1a64=([0-9a-f]{16})", last)
    if not m or f"{fnv1a64(body.encode()):016x}" != m.group(2):
        return "checksum mismatch"
    if int(m.group(1)) != stop - start or body.count("\n") - 1 != stop - start:
        return f"{body.count(chr(10)) - 1} rows, expected {stop - start}"
    try:
        table = read_table(path)
    except (ValueError, IndexError, StopIteration) as exc:
        return f"unreadable table ({exc})"
    expected = np.array([r // n_schemes for r in range(start, stop)], dtype=np.int64)
    if not np.array_equal(table.get("run", np.array([])), expected):
        return "run ids differ from the chunk's rows"
    if sweep is not None and values is not None:
        return _drawn_values_problem(table, sweep, values, start, stop)
    return ""


def _drawn_values_problem(
    table: Mapping[str, np.ndarray], sweep: Sweep, values: np.ndarray, start: int, stop: int
) -> str:
    rows = np.arange(start, stop)
    schemes = [sweep.schemes[r % len(sweep.schemes)] for r in rows]
    if list(table.get("scheme", [])) != schemes:
        return "its schemes are not this sweep's"
    names = [p.name for p in sweep.parameters]
    columns = sorted(k for k in table if k.startswith("param_"))
    if columns != sorted(f"param_{n}" for n in names):
        return f"its parameter columns {columns} are not this sweep's"
    for c, name in enumerate(names):
        drawn = values[rows // len(sweep.schemes), c]
        if not np.array_equal(table[f"param_{name}"], drawn):
            k = int(np.flatnonzero(table[f"param_{name}"] != drawn)[0])
            return (
                f"param_{name} of run {int(rows[k]) // len(sweep.schemes)} is {table[f'param_{name}'][k]!r}, "
                f"this sweep drew {drawn[k]!r}"
            )
    return ""


def fingerprint(sweep: Sweep) -> dict[str, str]:
    """What identifies a sweep's results: the resolved sweep (every field but the file text),
    the resolved scenario and the package version. Each part is kept, to name what differs."""
    from . import __version__

    fields = {f.name: getattr(sweep, f.name) for f in dataclasses.fields(sweep) if f.name not in ("text", "scenario")}
    out = {k: repr(v) for k, v in fields.items()}
    out["scenario"] = repr(sweep.scenario)
    out["flexspace"] = __version__
    return out


class SweepLock:
    """An exclusive lock on an output folder, so two sweeps never write into one folder.

    ``DIR/.lock`` holds JSON: the owner's pid, host, start time, the process's own start time
    as the kernel counts it (``/proc/PID/stat``) and a random token. A lock is live when its
    host is this one and its pid runs *and* that process started when the lock says: a pid
    reused by an unrelated process, or a file that is not such a lock (``echo 1 > .lock``), is
    stale and taken over. A lock from another host cannot be checked and is refused, naming it.
    """

    def __init__(self, out: Path) -> None:
        self.path = Path(out) / ".lock"
        self.token = secrets.token_hex(8)

    def _record(self) -> dict[str, Any]:
        return {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "process_start": _process_start(os.getpid()),
            "token": self.token,
        }

    def __enter__(self) -> SweepLock:
        for _ in range(3):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = _lock_holder(self.path)
                if holder is not None:
                    raise _err(
                        f"{self.path.parent}: another sweep (pid {holder.get('pid')} on {holder.get('host')}, "
                        f"started {holder.get('started')}) is writing into this folder; wait for it or use another "
                        f"--out (lock {self.path}; remove it only if that sweep is gone)"
                    ) from None
                self.path.unlink(missing_ok=True)  # stale: its process is gone, or it is no sweep's lock
                continue
            with os.fdopen(fd, "w") as f:
                f.write(json.dumps(self._record()) + "\n")
            return self
        raise _err(f"{self.path}: cannot take the sweep lock")

    def __exit__(self, *exc: object) -> None:
        holder = _read_lock(self.path)
        if holder is None or holder.get("token") == self.token:  # never remove another sweep's lock
            self.path.unlink(missing_ok=True)


def _read_lock(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(read_regular_text(path, "sweep lock", 4096))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _lock_holder(path: Path) -> dict[str, Any] | None:
    """The lock's record if a live sweep holds it (or one on another host, which cannot be
    checked), None if the lock is stale or is not a sweep's lock at all."""
    data = _read_lock(path)
    if data is None or not isinstance(data.get("pid"), int) or not isinstance(data.get("token"), str):
        return None
    if data.get("host") != socket.gethostname():
        return data
    pid = data["pid"]
    if pid <= 0 or not _alive(pid):
        return None
    recorded, now = data.get("process_start"), _process_start(pid)
    if recorded is not None and now is not None and recorded != now:
        return None  # the pid was reused by another process
    return data


def _process_start(pid: int) -> int | None:
    """When the process started, in clock ticks since boot (Linux); None where unknown."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat_line = f.read(4096).decode("ascii", "replace")
        return int(stat_line.rpartition(")")[2].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OverflowError:
        return False
    return True


def _cell(x) -> str:
    if isinstance(x, (str, np.str_)):
        return '"' + str(x).replace('"', "'") + '"' if ("," in str(x) or '"' in str(x)) else str(x)
    if isinstance(x, (bool, np.bool_)):
        return "1" if x else "0"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return repr(float(x))


def chunk_byte_limit(rows: int) -> int:
    """Bytes a chunk of ``rows`` runs can hold: a row is a few hundred bytes, a long status included."""
    return 64 * 1024 + 8192 * rows


def read_table(path: Path, limit: int | None = None) -> dict[str, np.ndarray]:
    import csv
    import io

    text = read_regular_text(path, "sweep table", limit if limit is not None else 1 << 34)
    reader = csv.reader(io.StringIO(text))
    header = next(reader)
    rows = [r for r in reader if r and not r[0].startswith("#")]
    out: dict[str, np.ndarray] = {}
    for i, name in enumerate(header):
        col = [r[i] for r in rows]
        if name in ("scheme", "status", "control_status", "integrator"):
            out[name] = np.array(col, dtype=object)
        elif name in ("run",):
            out[name] = np.array(col, dtype=np.int64)
        elif name in ("diverged", "success"):
            out[name] = np.array([c == "1" for c in col])
        else:
            out[name] = np.array([float(c) for c in col])
    return out


def concat(tables: list[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {k: np.concatenate([t[k] for t in tables]) for k in tables[0]} if tables else {}


# ---------------------------------------------------------------------------------------------
# Executors


def chunk_bounds(sweep: Sweep, n_runs: int) -> list[tuple[int, int]]:
    total = n_runs * len(sweep.schemes)
    step = sweep.chunk_size * len(sweep.schemes)
    return [(a, min(a + step, total)) for a in range(0, total, step)]


def execute(
    sweep: Sweep,
    out: Path,
    executor: str = "local",
    scheduler: str | None = None,
    resume: bool = False,
    threads: int = 0,
    progress: Callable[[int, int], None] | None = None,
    stop_after: int | None = None,
) -> dict[str, np.ndarray]:
    """Runs every chunk not yet on disk, writes it atomically, returns the whole table.

    One folder belongs to one sweep: a lock refuses a second sweep writing into it, and
    ``resume`` refuses a sweep whose fingerprint (resolved sweep, scenario, package version)
    differs from the one the folder was started with, naming what differs. A chunk on disk is
    kept only if it proves itself whole (its trailer's row count and checksum, its run ids);
    a damaged chunk is named on stderr and run again. results.csv is written from whole chunks
    only. `stop_after` (chunks) simulates an interruption, for tests of --resume.

    Writes results.csv (every column but wall_time_s) and timings.csv (run, scheme, integrator,
    dt [s], wall_time_s: the C++ stepping loop of each run, measured in C++)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with SweepLock(out):
        return _execute(sweep, out, executor, scheduler, resume, threads, progress, stop_after)


def _execute(
    sweep: Sweep,
    out: Path,
    executor: str,
    scheduler: str | None,
    resume: bool,
    threads: int,
    progress: Callable[[int, int], None] | None,
    stop_after: int | None,
) -> dict[str, np.ndarray]:
    import sys

    chunks_dir = out / "chunks"
    chunks_dir.mkdir(parents=True, exist_ok=True)
    names, values = draw(sweep)
    bounds = chunk_bounds(sweep, values.shape[0])
    fp = fingerprint(sweep)
    fp_path = out / "fingerprint.json"
    if resume and fp_path.exists():
        try:
            old = json.loads(read_regular_text(fp_path, "sweep fingerprint"))
        except (OSError, ValueError) as exc:
            raise _err(f"{fp_path}: unreadable ({exc}); cannot tell which sweep this folder holds") from None
        differ = sorted(k for k in set(fp) | set(old) if fp.get(k) != old.get(k))
        if differ:
            raise _err(
                f"{out}: --resume refused: this folder was started by another sweep (differs in: "
                f"{', '.join(differ)}); rerun without --resume to start over, or use another --out"
            )
    elif resume and any(chunks_dir.glob("chunk_*.csv")):
        raise _err(f"{out}: --resume refused: the folder has chunks but no fingerprint.json (not this version's sweep)")
    # Temporary files of a writer killed mid-write (the lock says no live sweep owns them).
    for torn in [*chunks_dir.glob(".chunk_*.csv.tmp*"), *out.glob(".*.tmp[0-9]*")]:
        torn.unlink(missing_ok=True)
    if not resume:
        for old_chunk in chunks_dir.glob("chunk_*.csv"):
            old_chunk.unlink()
    # results.csv stands for a finished sweep: it goes until this run has written every chunk,
    # so that an interrupted resume leaves none, as an interrupted sweep does.
    for finished in ("results.csv", "timings.csv"):
        (out / finished).unlink(missing_ok=True)
    write_text_atomic(fp_path, json.dumps(fp, indent=2) + "\n")
    write_text_atomic(out / "sweep.toml", sweep.text)
    from . import __version__

    write_text_atomic(
        out / "version.json",
        json.dumps({"flexspace": __version__, "seed": sweep.seed, "rows": len(bounds)}, indent=2),
    )
    n_schemes = len(sweep.schemes)
    for i, (a, b) in enumerate(bounds):
        path = chunks_dir / f"chunk_{i:05d}.csv"
        if path.exists():
            problem = chunk_problem(path, a, b, n_schemes, sweep, values)
            if problem:
                sys.stderr.write(f"flexspace sweep: {path} is damaged ({problem}): running it again\n")
                path.unlink()
    for extra in chunks_dir.glob("chunk_*.csv"):  # chunks beyond this sweep's table
        if int(extra.stem.split("_")[1]) >= len(bounds):
            extra.unlink()
    todo = [(i, a, b) for i, (a, b) in enumerate(bounds) if not (chunks_dir / f"chunk_{i:05d}.csv").exists()]
    done = len(bounds) - len(todo)
    if stop_after is not None:
        todo = todo[:stop_after]
    if progress:
        progress(done, len(bounds))

    def finish(i: int, table: Mapping[str, np.ndarray]) -> None:
        nonlocal done
        write_table_atomic(table, chunks_dir / f"chunk_{i:05d}.csv", trailer=True)
        done += 1
        if progress:
            progress(done, len(bounds))

    if executor == "local":
        for i, a, b in todo:
            finish(i, run_chunk(sweep, values, a, b, threads))
    elif executor == "dask":
        from dask.distributed import Client, LocalCluster, as_completed

        cluster = None
        if scheduler:
            client = Client(scheduler)
        else:
            cluster = LocalCluster(
                n_workers=min(2, os.cpu_count() or 1), threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = Client(cluster)
        try:
            futures = {client.submit(run_chunk, sweep, values, a, b, 1, pure=False): i for i, a, b in todo}
            for fut in as_completed(futures):
                finish(futures[fut], fut.result())
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    else:
        raise _err(f"executor = {executor!r} is unknown: use 'local' or 'dask'")
    whole = [
        chunks_dir / f"chunk_{i:05d}.csv"
        for i, (a, b) in enumerate(bounds)
        if (chunks_dir / f"chunk_{i:05d}.csv").exists()
        and not chunk_problem(chunks_dir / f"chunk_{i:05d}.csv", a, b, n_schemes, sweep, values)
    ]
    table = concat([read_table(f) for f in whole])
    if table and len(whole) == len(bounds):
        # The C++ loop times go beside the results, so that results.csv stays reproducible byte for byte.
        write_table_atomic({k: v for k, v in table.items() if k != "wall_time_s"}, out / "results.csv")
        write_table_atomic(
            {k: table[k] for k in ("run", "scheme", "integrator", "dt", "wall_time_s")}, out / "timings.csv"
        )
    return table


def summarize(table: Mapping[str, np.ndarray], sweep: Sweep) -> str:
    limits = dataclasses.replace(ControlLimits.from_scenario(sweep.scenario), tracking_error=sweep.success_error)
    lines = [
        f"| scheme | runs | completed | success (status ok: late max abs e <= {limits.tracking_error:g} rad, "
        f"peak abs tau <= {limits.torque:g} N m, tip deflection <= {limits.tip_deflection:g} m) "
        "| failures by status | median late max abs e (th0, th1, th2) [rad] |",
        "|---|---|---|---|---|---|",
    ]
    statuses = table.get("control_status", np.array([], dtype=object))
    for scheme in sweep.schemes:
        m = table["scheme"] == scheme
        n = int(m.sum())
        ok = int((~table["diverged"][m]).sum())
        succ = int(table["success"][m].sum())
        kinds: dict[str, int] = {}
        for c in statuses[m] if statuses.size else []:
            if not is_ok(c):
                kind = str(c).split(":", 1)[0]
                kinds[kind] = kinds.get(kind, 0) + 1
        failures = ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())) or "-"
        med = [_median_of_numbers(table[f"tracking_error_after{i}"][m]) for i in range(3)]
        lines.append(
            f"| {scheme} | {n} | {ok} | {succ} ({100.0 * succ / max(n, 1):.1f} %) | {failures} | "
            f"{', '.join(f'{x:.3g}' for x in med)} |"
        )
    return "\n".join(lines)


def _median_of_numbers(values: np.ndarray) -> float:
    """Median of the entries that are not NaN; NaN when there is none (no all-NaN warning)."""
    values = values[~np.isnan(values)]
    return float(np.median(values)) if values.size else math.nan


UNITS = {
    "tracking_error_after": "rad",
    "deflection_late": "m",
    "peak_torque": "N m",
    "peak_torque_command": "N m",
    "energy_used": "J",
}


def _unit(key: str) -> str:
    return UNITS.get(key.rstrip("0123456789"), "")


def summary_plots(table: Mapping[str, np.ndarray], sweep: Sweep, out: Path) -> list[Path]:
    """Histograms (bins shared by every scheme, log10 axis with units) and one scatter per
    parameter. Runs that did not complete (diverged, invalid) are never dropped silently: the
    legend counts them and the scatter marks them with an x at the top of the axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    paths = []
    metrics = [f"tracking_error_after{i}" for i in range(3)] + ["deflection_late0", "peak_torque0", "energy_used"]
    fig, axes = plt.subplots(2, 3, figsize=(11, 6.5))
    for ax, key in zip(axes.flat, metrics):
        shown = {}
        for scheme in sweep.schemes:
            v = table[key][(table["scheme"] == scheme) & ~table["diverged"]]
            shown[scheme] = np.log10(v[np.isfinite(v) & (v > 0)])
        everything = np.concatenate(list(shown.values()))
        bins = np.histogram_bin_edges(everything, bins=30) if everything.size else 30
        for scheme, v in shown.items():
            m = table["scheme"] == scheme
            left_out = int(m.sum()) - v.size
            label = scheme + (f" ({left_out} not shown: diverged, invalid or 0)" if left_out else "")
            ax.hist(v, bins=bins, alpha=0.5, label=label)
        ax.set_xlabel(f"log10 {key} [{_unit(key)}]", fontsize=8)
        ax.set_ylabel("runs", fontsize=8)
        ax.legend(fontsize=6)
    fig.tight_layout()
    paths.append(out / "histograms.png")
    save_figure(fig, paths[-1], dpi=80)
    plt.close(fig)
    # fmax skips NaN (a run that stopped before t_settle) without nanmax's all-NaN warning
    late = np.fmax.reduce(np.column_stack([table[f"tracking_error_after{i}"] for i in range(3)]), axis=1)
    finite = late[np.isfinite(late) & (late > 0)]
    top = float(finite.max()) * 3.0 if finite.size else 1.0
    for p in sweep.parameters:
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        x = table[f"param_{p.name}"]
        for scheme in sweep.schemes:
            m = (table["scheme"] == scheme) & ~table["diverged"]
            ax.semilogy(x[m], late[m], ".", label=scheme, ms=3)
        bad = table["diverged"]
        if bad.any():
            ax.semilogy(
                x[bad],
                np.full(int(bad.sum()), top),
                "x",
                color="red",
                ms=5,
                label=f"did not complete ({int(bad.sum())}), drawn at the top",
            )
        ax.axhline(
            sweep.success_error, color="grey", lw=0.8, ls="--", label=f"success limit {sweep.success_error:g} rad"
        )
        unit = _target_unit(p.target)
        ax.set_xlabel(f"{p.name} ({p.target}){f' [{unit}]' if unit else ''}")
        ax.set_ylabel("late max abs e, any joint [rad]")
        ax.legend(fontsize=7)
        fig.tight_layout()
        paths.append(out / f"scatter_{p.name}.png")
        save_figure(fig, paths[-1], dpi=80)
        plt.close(fig)
    return paths


_TARGET_UNITS = {
    "m0": "kg",
    "m1": "kg",
    "l0": "m",
    "l1": "m",
    "l2": "m",
    "a1": "m",
    "J0": "kg m^2",
    "J1": "kg m^2",
    "rho": "kg/m",
    "EI": "N m^2",
    "theta": "rad",
    "theta_rate": "rad/s",
    "eta": "m",
    "eta_rate": "m/s",
    "kp": "1/s^2",
    "kv": "1/s",
    "dt": "s",
    "duration": "s",
    "control_period": "s",
    "max_abs_torque": "N m",
}


def _target_unit(target: str) -> str:
    return _TARGET_UNITS.get(_split(target)[1], "")
