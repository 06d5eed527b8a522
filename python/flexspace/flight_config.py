"""Controller configuration files for flight builds.

``write_controller_config(config, path)`` writes a ``_core.ControllerConfig`` (gains, nominal
model, trajectory, RBF centres and widths, the LQR gain K_F, ...) as the plain ``key = value``
text that the C++ library reads with ``flexspace::load_controller_config`` -- no Python, TOML
or NumPy on the flight side. The format is specified in ``docs/config-file.md``; the C++ writer
(``flexspace::save_controller_config``) emits the same keys. Every float is written with
``repr`` (the shortest string that reads back to the same double), so the C++ side loads
exactly the numbers Python designed. The first line is the format header, the last line an end
marker with the FNV-1a 64 checksum of every byte before it (the C++ writer computes the same),
so the C++ reader refuses a truncated or damaged file; the file is written to a temporary name
and renamed, so a reader never sees half of it.

Typical use::

    from flexspace import specs, config
    from flexspace.flight_config import write_controller_config

    scenario = config.load_scenario("scenario.toml")
    spec = specs.controller_spec(scenario)
    write_controller_config(specs.core_controller_config(spec), "controller.cfg",
                            trajectory=spec.trajectory)
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from .guards import read_regular_text
from .outputs import write_text_atomic

FORMAT = "flexspace-controller 2"
END_PREFIX = "end = fnv1a64 "

_PLANT_FIELDS = ("m0", "l0", "J0", "m1", "l1", "a1", "J1", "l2", "rho", "EI")
# Optional plant keys and the paper arm's value of each (rotors and payload absent).
_BUILT_ARM_FIELDS = (("rotor_inertia", (0.0, 0.0)), ("gear_ratio", (1.0, 1.0)), ("tip_mass", 0.0), ("tip_inertia", 0.0))
_TRAJECTORY_KINDS = ("paper", "sinusoid", "constant", "quintic", "table")


def fnv1a64(data: bytes) -> int:
    """FNV-1a 64-bit hash (offset basis 0xcbf29ce484222325, prime 0x100000001b3), as C++
    ``flexspace::fnv1a64``."""
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def end_line(content: str) -> str:
    """The end-marker line for a file whose text before it is ``content``."""
    return f"{END_PREFIX}{fnv1a64(content.encode('utf-8')):016x}\n"


def seal(content: str) -> str:
    """``content`` (ending with a newline) followed by its end marker. A stale end marker at the
    end of ``content`` is replaced, so ``seal`` also reseals a deliberately edited file."""
    lines = content.splitlines(keepends=True)
    if lines and lines[-1].startswith(END_PREFIX.split("=")[0]):
        content = "".join(lines[:-1])
    if not content.endswith("\n"):
        content += "\n"
    return content + end_line(content)


def _num(x: Any) -> str:
    v = float(x)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(v)


def _nums(values: Iterable[Any]) -> list[str]:
    return [_num(v) for v in np.asarray(values, dtype=float).ravel()]


def _line(key: str, tokens: Iterable[str] | str) -> str:
    if isinstance(tokens, str):
        tokens = [tokens]
    tokens = list(tokens)
    return f"{key} = {' '.join(tokens)}".rstrip() + "\n"


def _rows(key: str, values: Any, cols: int) -> str:
    """A row-major matrix, `cols` numbers per line, joined by continuation backslashes."""
    flat = _nums(values)
    if not flat:
        return f"{key} =\n"
    cols = cols if cols > 0 else len(flat)
    indent = " " * (len(key) + 3)
    chunks = [" ".join(flat[i : i + cols]) for i in range(0, len(flat), cols)]
    return f"{key} = " + (" \\\n" + indent).join(chunks) + "\n"


def _vec3(name: str, v: Any) -> list[str]:
    a = np.asarray(v, dtype=float).ravel()
    if a.shape != (3,):
        raise ValueError(f"{name} must have 3 entries, got shape {np.shape(v)}")
    return _nums(a)


def _enum_name(value: Any) -> str:
    name = getattr(value, "name", None)
    if name is None:
        name = str(value).rsplit(".", 1)[-1]
    name = str(name)
    if len(name) > 1 and name[0] == "k" and name[1].isupper():  # C++-style kCantilever
        name = name[1:]
    return name.lower()


# ---------------------------------------------------------------------------------------------
# Trajectory: from an explicit spec, from spec getters on the core object, or recognised


def _get(obj: Any, name: str) -> Any:
    if isinstance(obj, dict):
        return obj[name]
    return getattr(obj, name)


def _trajectory_from_spec(spec: Any) -> str:
    """`spec`: a flexspace.config.TrajectoryConfig or a dict with the same field names."""
    kind = str(_get(spec, "kind"))
    if kind not in _TRAJECTORY_KINDS:
        raise ValueError(f"trajectory kind {kind!r} is not one of {_TRAJECTORY_KINDS}")
    out = _line("trajectory", kind)
    if kind == "sinusoid":
        for f in ("offset", "amplitude", "angular_frequency", "phase"):
            out += _line(f"trajectory.{f}", _vec3(f"trajectory.{f}", _get(spec, f)))
    elif kind == "constant":
        out += _line("trajectory.position", _vec3("trajectory.position", _get(spec, "position")))
    elif kind == "quintic":
        out += _line("trajectory.start", _vec3("trajectory.start", _get(spec, "start")))
        out += _line("trajectory.goal", _vec3("trajectory.goal", _get(spec, "goal")))
        out += _line("trajectory.t_start", _num(_get(spec, "t_start")))
        out += _line("trajectory.duration", _num(_get(spec, "duration")))
    elif kind == "table":
        time = np.asarray(_get(spec, "time"), dtype=float).ravel()
        out += _rows("trajectory.time", time, 0)
        for f in ("table_position", "table_velocity", "table_acceleration"):
            m = np.asarray(_get(spec, f), dtype=float)
            if m.shape != (time.size, 3):
                raise ValueError(f"trajectory.{f} must be ({time.size}, 3), got {m.shape}")
            out += _rows(f"trajectory.{f}", m, 3)
    return out


def _same_trajectory(a: Any, b: Any) -> bool:
    t = np.linspace(-1.0, 20.0, 211)
    return all(np.array_equal(x, y) for x, y in zip(a.sample(t), b.sample(t)))


def _trajectory_from_core(traj: Any) -> str:
    """Read a _core.DesiredTrajectory: its spec getters when the binding has them, otherwise the
    kinds that can be recognised exactly (the paper's trajectory, a constant)."""
    kind = str(traj.kind)
    core = type(traj)
    if kind == "sinusoid" and hasattr(core, "paper") and _same_trajectory(traj, core.paper()):
        return _line("trajectory", "paper")
    getters = {
        "sinusoid": "sinusoid_spec",
        "constant": "constant_position",
        "quintic": "quintic_spec",
        "table": "table_spec",
    }
    getter = getters.get(kind)
    if getter is not None and hasattr(traj, getter):
        s = getattr(traj, getter)
        s = s() if callable(s) else s
        if kind == "constant":
            return _trajectory_from_spec({"kind": "constant", "position": s})
        if kind == "table":
            return _trajectory_from_spec(
                {
                    "kind": "table",
                    "time": _get(s, "time"),
                    "table_position": _get(s, "position"),
                    "table_velocity": _get(s, "velocity"),
                    "table_acceleration": _get(s, "acceleration"),
                }
            )
        return _trajectory_from_spec({"kind": kind, **{f: _get(s, f) for f in _spec_fields(kind)}})
    if kind == "constant":
        position = traj.evaluate(0.0)[0]
        candidate = core.constant(np.asarray(position, dtype=float))
        if _same_trajectory(traj, candidate):
            return _trajectory_from_spec({"kind": "constant", "position": position})
    raise ValueError(
        f"cannot read the parameters of this {kind!r} trajectory from the core object; pass its "
        "specification too: write_controller_config(config, path, trajectory=spec) with a "
        "flexspace.config.TrajectoryConfig (e.g. specs.controller_spec(scenario).trajectory)"
    )


def _spec_fields(kind: str) -> tuple[str, ...]:
    return {
        "sinusoid": ("offset", "amplitude", "angular_frequency", "phase"),
        "quintic": ("start", "goal", "t_start", "duration"),
    }[kind]


# ---------------------------------------------------------------------------------------------


def _check_trajectory_matches(config: Any, spec: Any) -> None:
    """Refuse a ``trajectory=`` specification that does not describe ``config.trajectory``
    (otherwise the file would carry another trajectory than the one designed for)."""
    from flexspace import config as scenario_config
    from flexspace import specs

    tc = spec
    if isinstance(spec, dict):
        tc = scenario_config.TrajectoryConfig(**spec)
    core = getattr(config, "trajectory", None)
    if core is None or not hasattr(core, "sample"):
        return
    if not _same_trajectory(core, specs.core_trajectory(tc)):
        raise ValueError(
            f"trajectory= gives a {_get(spec, 'kind')!r} trajectory that differs from config.trajectory "
            f"(a {core.kind!r} trajectory): pass the specification config.trajectory was built from, or none "
            "(the writer then reads config.trajectory)"
        )


def controller_config_text(config: Any, trajectory: Any = None, comment: str | None = None) -> str:
    """The file's text for a ``_core.ControllerConfig`` (see :func:`write_controller_config`)."""
    nominal = config.nominal
    p = nominal.params
    n = int(p.n_modes)
    out = _line("format", FORMAT)
    out += "# flexspace controller configuration (docs/config-file.md), written by flexspace.flight_config\n"
    if comment:
        out += "".join(f"# {line}".rstrip() + "\n" for line in comment.splitlines())
    out += "\n# Nominal model: D0 = mass_scale D_req(nominal), C0 = bias_scale C_req(nominal)\n"
    for f in _PLANT_FIELDS:
        out += _line(f"nominal.{f}", _num(getattr(p, f)))
    out += _line("nominal.n_modes", str(n))
    out += _line("nominal.shapes", _enum_name(p.shapes))
    out += _rows("nominal.damping_ratio", list(p.damping_ratio)[:n], 0)
    # The arm as built: written only when set (as the C++ writer does), so a file of the paper's
    # arm reads as it always did.
    for f, paper_value in _BUILT_ARM_FIELDS:
        value = getattr(p, f)
        if isinstance(paper_value, tuple):
            if tuple(value) != paper_value:
                out += _rows(f"nominal.{f}", list(value), 0)
        elif value != paper_value:
            out += _line(f"nominal.{f}", _num(value))
    out += _line("nominal.mass_scale", _num(nominal.mass_scale))
    out += _line("nominal.bias_scale", _num(nominal.bias_scale))

    out += "\n# Desired trajectory\n"
    if trajectory is not None:
        _check_trajectory_matches(config, trajectory)
        out += _trajectory_from_spec(trajectory)
    else:
        out += _trajectory_from_core(config.trajectory)

    out += "\n# Computed torque gains (diagonal)\n"
    out += _line("kp", _vec3("kp", config.kp))
    out += _line("kv", _vec3("kv", config.kv))

    r = config.rbf
    indices = [int(i) for i in r.input_indices]
    out += "\n# RBF compensation: centres are n_nodes rows of len(input_indices) scaled inputs\n"
    out += _line("use_rbf", "true" if config.use_rbf else "false")
    out += _line("rbf.n_nodes", str(int(r.n_nodes)))
    out += _line("rbf.input_indices", [str(i) for i in indices])
    out += _rows("rbf.input_offset", r.input_offset, 0)
    out += _rows("rbf.input_scale", r.input_scale, 0)
    out += _rows("rbf.centres", r.centres, len(indices))
    out += _rows("rbf.widths", r.widths, 0)
    out += _line("rbf.gamma", _num(r.gamma))
    P = np.asarray(r.P, dtype=float)
    out += _rows("rbf.P", P if P.size else [], 6)
    out += _line("rbf.bound", _enum_name(r.bound))
    out += _line("rbf.max_weight_norm", _num(r.max_weight_norm))
    out += _line("rbf.sigma", _num(r.sigma))
    if r.normalized_update:
        out += _line("rbf.normalized_update", "true")
    out += _rows("rbf.initial_weights", np.asarray(r.initial_weights, dtype=float), 3)

    h = config.hybrid
    K = np.asarray(h.K_F, dtype=float)
    out += "\n# Hybrid trajectory: e_h'' + a e_h' + b e_h = F, F = -K_F z, z = (eta, e, eta', e')\n"
    out += _line("hybrid.enabled", "true" if h.enabled else "false")
    out += _line("hybrid.a", _vec3("hybrid.a", h.a))
    out += _line("hybrid.b", _vec3("hybrid.b", h.b))
    if len(h.schedule_theta1):
        out += "# gain schedule over (th1, th2): one K_F per grid node, th1 index major\n"
        out += _rows("hybrid.schedule_theta1", np.asarray(h.schedule_theta1, dtype=float), 0)
        out += _rows("hybrid.schedule_theta2", np.asarray(h.schedule_theta2, dtype=float), 0)
        m = 2 * int(config.nominal.params.n_modes) + 6
        out += _rows("hybrid.K_F", K.reshape(-1, m), m)
    else:
        out += _rows("hybrid.K_F", K, K.shape[1] if K.ndim == 2 else 0)

    observer = config.structure == "observer_lqr"
    out += "\n# Structure: paper (the law above) or observer_lqr (sampled-data flight structure)\n"
    out += _line("structure", config.structure)
    out += _line("start_blend", _num(config.start_blend_time))
    if observer:
        o = config.observer_lqr
        m = 2 * n + 9
        out += "# disturbance observer + discrete integral LQR, u = r'' - K x, x = (xi, e, eta, e', eta')\n"
        out += _line("observer_lqr.period", _num(o.period))
        out += _line("observer_lqr.observer_gain", _num(o.observer_gain))
        out += _line("observer_lqr.prediction", o.prediction)
        if len(o.schedule_theta1):
            out += "# gain schedule over (th1, th2): one K per grid node, th1 index major\n"
            out += _rows("observer_lqr.schedule_theta1", np.asarray(o.schedule_theta1, dtype=float), 0)
            out += _rows("observer_lqr.schedule_theta2", np.asarray(o.schedule_theta2, dtype=float), 0)
        out += _rows("observer_lqr.K", np.asarray(o.K, dtype=float).reshape(-1, m), m)
    if config.structure == "output_feedback":
        out += _output_feedback_text(config.output_feedback, n)
    return seal(out + "\n")


def _output_feedback_text(o: Any, n: int) -> str:
    """The output-feedback section, line for line as the C++ writer puts it."""
    ns = 2 * (3 + n)
    out = (
        "# Kalman filter on (th - r, th' - r', gauge curvatures) + integral LQR on torque + inverse-dynamics\n"
        "# feed-forward (output_feedback.hpp); matrices row-major\n"
    )
    out += _line("output_feedback.period", _num(o.period))
    out += _rows("output_feedback.gauges", np.asarray(o.gauges, dtype=float), 0)
    for key in ("torque_limit", "torque_rate_limit"):
        v = np.asarray(getattr(o, key), dtype=float)
        if np.all(np.isfinite(v)):
            out += _line(f"output_feedback.{key}", _nums(v))
    out += "# the workspace region (th1, th2) [rad] the fixed gains were checked over\n"
    region = o.region
    out += _line("output_feedback.region_theta1", _nums(region[:2]))
    out += _line("output_feedback.region_theta2", _nums(region[2:]))
    point = tuple(o.design_point)
    if all(math.isfinite(x) for x in point):
        out += "# (th1, th2) [rad] where the model was linearized for Ad, Bd, Bf\n"
        out += _line("output_feedback.design_point", _nums(point))
    G = len(o.gauges)
    for key, cols in (("Ad", ns), ("Bd", 3), ("Bf", n), ("L", 6 + G), ("K", ns + 6)):
        out += _rows(f"output_feedback.{key}", np.asarray(getattr(o, key), dtype=float), cols)
    k = o.check
    if k.plant_n_modes > 0:
        out += "# what the design was checked against (plant modes, plants, worst radius and late error, delay, set)\n"
        out += _line("output_feedback.check.plant_n_modes", str(k.plant_n_modes))
        out += _line("output_feedback.check.cases", str(k.cases))
        if math.isfinite(k.worst_radius):
            out += _line("output_feedback.check.worst_radius", _num(k.worst_radius))
        if math.isfinite(k.worst_late_error):
            out += _line("output_feedback.check.worst_late_error", _num(k.worst_late_error))
        out += _line("output_feedback.check.delay", _num(k.delay))
        out += _line("output_feedback.check.relative_uncertainty", _num(k.relative_uncertainty))
        out += _line("output_feedback.check.tip_mass_range", _nums([k.tip_mass_min, k.tip_mass_max]))
    return out


def write_controller_config(
    config: Any, path: str | os.PathLike[str], trajectory: Any = None, comment: str | None = None
) -> Path:
    """Write ``config`` (a ``flexspace._core.ControllerConfig``) to ``path`` for
    ``flexspace::load_controller_config`` in C++.

    ``trajectory`` optionally gives the desired trajectory's specification (a
    ``flexspace.config.TrajectoryConfig`` or a dict with its field names: ``kind`` and the
    fields of that kind). Without it the trajectory is read from ``config.trajectory``; a
    trajectory whose parameters the core object does not expose and that cannot be recognised
    (only the paper's trajectory and constants can) raises ``ValueError``; so does a
    specification that does not describe ``config.trajectory``. ``comment`` (free text) is
    written as comment lines after the header. The text goes to a temporary file beside
    ``path`` that is then renamed over it. Returns the path written.
    """
    text = controller_config_text(config, trajectory, comment)
    path = Path(path)
    write_text_atomic(path, text)
    return path


__all__ = ["FORMAT", "controller_config_text", "end_line", "fnv1a64", "seal", "write_controller_config"]


def main(argv: list[str] | None = None) -> int:
    """``python -m flexspace.flight_config seal FILE...``: rewrite each FILE's end marker after a
    deliberate hand edit (the C++ reader refuses a file whose checksum does not match)."""
    import sys

    args = sys.argv[1:] if argv is None else argv
    if len(args) < 2 or args[0] != "seal":
        print("usage: python -m flexspace.flight_config seal FILE...", file=sys.stderr)
        return 2
    for name in args[1:]:
        path = Path(name)
        try:
            text = read_regular_text(path, "controller file")  # a FIFO or /dev/zero is refused, not read
            if "\r" in text:
                raise ValueError("carriage returns: convert the file to LF line endings first")
            if not text.startswith(f"format = {FORMAT}\n"):
                raise ValueError(f"the first line is not 'format = {FORMAT}'")
            write_text_atomic(path, seal(text))
        except (OSError, UnicodeDecodeError, ValueError) as e:
            print(f"{path}: {e}", file=sys.stderr)
            return 1
        print(f"{path}: sealed")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
