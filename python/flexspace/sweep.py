"""Monte-Carlo and parameter sweeps over a scenario (issue 5).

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
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .config import SCHEMES, ConfigError, Scenario, load_scenario, read_toml, scenario_from_mapping
from .specs import controller_spec, core_controller_config, core_simulation_config, initial_state

DISTRIBUTIONS = ("uniform", "normal", "loguniform", "grid")
METRICS = ("tracking_error_after", "deflection_late", "peak_torque", "energy_used", "diverged")
# Scenario fields a sweep may vary: "section.field" or "section.field[i]" for vector fields.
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


def _err(msg: str) -> ConfigError:
    return ConfigError(msg)


def _parse_parameter(name: str, t: Mapping[str, Any]) -> Parameter:
    where = f"parameters.{name}"
    allowed = {"target", "distribution", "low", "high", "mean", "std", "values", "relative"}
    unknown = sorted(set(t) - allowed)
    if unknown:
        raise _err(f"unknown key(s) in [{where}]: {', '.join(unknown)} (allowed: {', '.join(sorted(allowed))})")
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
        "relative": bool(t.get("relative", False)),
    }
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
        p["values"] = tuple(float(v) for v in vals)
    return Parameter(**p)


def sweep_from_mapping(data: Mapping[str, Any], base_dir: Path | None = None, text: str = "") -> Sweep:
    allowed = {"scenario", "schemes", "runs", "seed", "chunk_size", "t_settle", "t_late", "success_error", "parameters"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise _err(f"unknown key(s) in the sweep file: {', '.join(unknown)} (allowed: {', '.join(sorted(allowed))})")
    ref = data.get("scenario", "bundled:paper")
    if isinstance(ref, str):
        if ref.startswith("bundled:"):
            from .cli import bundled_scenario

            scenario = load_scenario(bundled_scenario(ref.split(":", 1)[1]))
        else:
            path = Path(ref)
            if not path.is_absolute() and base_dir is not None:
                path = base_dir / path
            scenario = load_scenario(path)
    elif isinstance(ref, Mapping):
        scenario = scenario_from_mapping(ref)
    else:
        raise _err(f"scenario = {ref!r} must be a path, 'bundled:NAME' or an inline table")
    schemes = data.get("schemes", ["hybrid"])
    if not isinstance(schemes, list) or not schemes or any(s not in SCHEMES for s in schemes):
        raise _err(f"schemes = {schemes!r} must be a non-empty list of {', '.join(SCHEMES)}")

    def posint(key: str, default: int) -> int:
        v = data.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise _err(f"{key} = {v!r} must be a positive integer")
        return v

    params_t = data.get("parameters", {})
    if not isinstance(params_t, Mapping) or not params_t:
        raise _err("[parameters] must hold at least one table, e.g. [parameters.payload]")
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
        t_settle=float(data.get("t_settle", 4.0)),
        t_late=float(data.get("t_late", 7.0)),
        success_error=float(data.get("success_error", 0.05)),
        text=text,
    )
    for p in parameters:  # fail early on a target the scenario does not have
        apply_parameters(scenario, {p.target: _base_value(scenario, p.target)})
    return sweep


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


def _items(sweep: Sweep, values: np.ndarray, rows: Iterable[int]) -> tuple[list, list[str]]:
    items, errors = [], []
    for k in rows:
        scheme = sweep.schemes[k % len(sweep.schemes)]
        run_values = values[k // len(sweep.schemes)]
        try:
            sc = apply_parameters(sweep.scenario, {p.target: v for p, v in zip(sweep.parameters, run_values)})
            sc = sc.with_scheme(scheme)
            spec = controller_spec(sc)
            q0, qd0 = initial_state(sc)
            sim = core_simulation_config(sc)  # resolves dt = "auto" for this plant
            items.append((sc.plant.to_cpp(), core_controller_config(spec), sim, q0, qd0))
            errors.append("")
        except (ValueError, np.linalg.LinAlgError) as exc:  # a drawn point with no valid design
            items.append(None)
            errors.append(f"invalid: {exc}")
    return items, errors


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
    n = len(rows)
    out = {
        "run": np.array([r // len(sweep.schemes) for r in rows], dtype=np.int64),
        "scheme": np.array([sweep.schemes[r % len(sweep.schemes)] for r in rows]),
        "status": np.array(errors, dtype=object),
        "t_stop": np.full(n, np.nan),
        "energy_used": np.full(n, np.nan),
        "integrator": np.array([sweep.scenario.simulation.integrator] * n),
        "dt": np.full(n, np.nan),
        "wall_time_s": np.full(n, np.nan),
    }
    for k in ("tracking_error_after", "peak_torque"):
        out[k] = np.full((n, 3), np.nan)
    out["deflection_late"] = np.full((n, sweep.scenario.plant.n_modes), np.nan)
    j = 0
    for i, it in enumerate(items):
        if it is None:
            continue
        out["status"][i] = batch["status"][j]
        out["t_stop"][i] = batch["t_stop"][j]
        out["energy_used"][i] = batch["energy_used"][j]
        out["dt"][i] = it[2].dt
        out["wall_time_s"][i] = batch["wall_time_s"][j]
        out["tracking_error_after"][i] = batch["tracking_error_after"][j]
        out["peak_torque"][i] = batch["peak_torque"][j]
        out["deflection_late"][i] = batch["deflection_late"][j][: sweep.scenario.plant.n_modes]
        j += 1
    out["diverged"] = np.array([s != "" for s in out["status"]])
    out["success"] = ~out["diverged"] & np.all(
        np.nan_to_num(out["tracking_error_after"], nan=np.inf) < sweep.success_error, axis=1
    )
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


def write_table_atomic(table: Mapping[str, np.ndarray], path: Path) -> None:
    names, cols = columns(table)
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    with tmp.open("w") as f:
        f.write(",".join(names) + "\n")
        for row in zip(*cols):
            f.write(",".join(_cell(x) for x in row) + "\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _cell(x) -> str:
    if isinstance(x, (str, np.str_)):
        return '"' + str(x).replace('"', "'") + '"' if ("," in str(x) or '"' in str(x)) else str(x)
    if isinstance(x, (bool, np.bool_)):
        return "1" if x else "0"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return repr(float(x))


def read_table(path: Path) -> dict[str, np.ndarray]:
    import csv

    with path.open() as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = list(reader)
    out: dict[str, np.ndarray] = {}
    for i, name in enumerate(header):
        col = [r[i] for r in rows]
        if name in ("scheme", "status", "integrator"):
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

    Writes results.csv (every column but wall_time_s) and timings.csv (run, scheme, integrator,
    dt [s], wall_time_s: the C++ stepping loop of each run, measured in C++).

    `stop_after` (chunks) simulates an interruption, for tests of --resume."""
    out = Path(out)
    chunks_dir = out / "chunks"
    chunks_dir.mkdir(parents=True, exist_ok=True)
    names, values = draw(sweep)
    bounds = chunk_bounds(sweep, values.shape[0])
    for torn in chunks_dir.glob("chunk_*.csv.tmp*"):  # left by a process killed mid-write
        torn.unlink()
    if not resume:
        for old in chunks_dir.glob("chunk_*.csv"):
            old.unlink()
    (out / "sweep.toml").write_text(sweep.text)
    from . import __version__

    (out / "version.json").write_text(
        json.dumps({"flexspace": __version__, "seed": sweep.seed, "rows": len(bounds)}, indent=2)
    )
    todo = [(i, a, b) for i, (a, b) in enumerate(bounds) if not (chunks_dir / f"chunk_{i:05d}.csv").exists()]
    done = len(bounds) - len(todo)
    if stop_after is not None:
        todo = todo[:stop_after]
    if progress:
        progress(done, len(bounds))

    def finish(i: int, table: Mapping[str, np.ndarray]) -> None:
        nonlocal done
        write_table_atomic(table, chunks_dir / f"chunk_{i:05d}.csv")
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
    files = sorted(chunks_dir.glob("chunk_*.csv"))
    table = concat([read_table(f) for f in files])
    if table and len(files) == len(bounds):
        # The C++ loop times go beside the results, so that results.csv stays reproducible byte for byte.
        write_table_atomic({k: v for k, v in table.items() if k != "wall_time_s"}, out / "results.csv")
        write_table_atomic(
            {k: table[k] for k in ("run", "scheme", "integrator", "dt", "wall_time_s")}, out / "timings.csv"
        )
    return table


def summarize(table: Mapping[str, np.ndarray], sweep: Sweep) -> str:
    lines = [
        f"| scheme | runs | completed | success (late max abs e < {sweep.success_error:g} rad) "
        "| median late max abs e (th0, th1, th2) |",
        "|---|---|---|---|---|",
    ]
    for scheme in sweep.schemes:
        m = table["scheme"] == scheme
        n = int(m.sum())
        ok = int((~table["diverged"][m]).sum())
        succ = int(table["success"][m].sum())
        med = [np.nanmedian(table[f"tracking_error_after{i}"][m]) if n else math.nan for i in range(3)]
        lines.append(
            f"| {scheme} | {n} | {ok} | {succ} ({100.0 * succ / max(n, 1):.1f} %) | {', '.join(f'{x:.3g}' for x in med)} |"
        )
    return "\n".join(lines)


def summary_plots(table: Mapping[str, np.ndarray], sweep: Sweep, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    paths = []
    metrics = [f"tracking_error_after{i}" for i in range(3)] + ["deflection_late0", "peak_torque0", "energy_used"]
    fig, axes = plt.subplots(2, 3, figsize=(10, 6))
    for ax, key in zip(axes.flat, metrics):
        for scheme in sweep.schemes:
            v = table[key][(table["scheme"] == scheme) & ~table["diverged"]]
            v = v[np.isfinite(v) & (v > 0)]
            if v.size:
                ax.hist(np.log10(v), bins=30, alpha=0.5, label=scheme)
        ax.set_title(f"log10 {key}", fontsize=9)
    axes.flat[0].legend(fontsize=7)
    fig.tight_layout()
    paths.append(out / "histograms.png")
    fig.savefig(paths[-1], dpi=80)
    plt.close(fig)
    for p in sweep.parameters:
        fig, ax = plt.subplots(figsize=(6, 4))
        for scheme in sweep.schemes:
            m = table["scheme"] == scheme
            ax.semilogy(
                table[f"param_{p.name}"][m],
                np.nanmax(np.column_stack([table[f"tracking_error_after{i}"][m] for i in range(3)]), axis=1),
                ".",
                label=scheme,
                ms=3,
            )
        ax.set_xlabel(f"{p.name} ({p.target})")
        ax.set_ylabel("late max abs e [rad]")
        ax.legend(fontsize=7)
        fig.tight_layout()
        paths.append(out / f"scatter_{p.name}.png")
        fig.savefig(paths[-1], dpi=80)
        plt.close(fig)
    return paths
