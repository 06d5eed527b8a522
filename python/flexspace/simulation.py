"""Run a scenario in the C++ closed loop and summarise it.

``run(scenario)`` is the one-call entry point: it designs the controller (P, LQR), runs the whole
closed loop in C++ with the GIL released and returns a :class:`Result` with every signal.
``run(scenario, controller=obj)`` runs a controller of your own in that loop instead
(flexspace.own_controller).
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .config import Scenario, check_record_interval
from .outputs import atomic_path
from .own_controller import own_controller, scenario_for
from .specs import controller_spec, core_controller_config, core_simulation_config, initial_state
from .status import ControlLimits, control_status, is_ok
from .step_choice import StepBoundWarning, bound_report, resolve_step, step_bounds, step_warning

SIGNALS = ("t", "q", "qd", "tau", "tau_command", "th_d", "th_h", "e", "f_hat", "F", "weight_norm")


@dataclasses.dataclass
class Result:
    """Every recorded signal of one closed-loop run (row k is time t[k])."""

    scenario: Scenario
    signals: dict[str, np.ndarray]
    status: str  # "ok", or what went wrong with the control or the numerics (flexspace.status)
    t_stop: float
    design: dict[str, Any]  # mu, LQR eigenvalues, P ... (JSON-serialisable)
    numerics_status: str = ""  # the closed loop's own: "" when it reached its duration
    wall_time_s: float = float("nan")  # [s] the C++ stepping loop, measured in C++
    dt_rule: str = "fixed"  # how the plant step was set ("fixed" or the "auto" rule applied)
    saturated_fraction: float = 0.0  # of the plant steps, with a torque or rate limit active
    modal_oracle: bool = False  # the controller was handed the plant's modal coordinates
    step_bound: str = ""  # the integrator's accuracy bound and its value for this plant and step
    controller: str = ""  # a controller of the user's own that ran instead of a scheme ("PD.step"), or ""
    exception: BaseException | None = None  # what that controller raised, when it stopped the run

    @property
    def ok(self) -> bool:
        """The run did what it was for: reached its duration and held the trajectory."""
        return is_ok(self.status)

    @property
    def completed(self) -> bool:
        """The integration reached the duration (whatever the control did)."""
        return self.numerics_status == ""

    def __repr__(self) -> str:
        t = self.signals.get("t", ())
        return (
            f"<Result {self.scenario.name!r}/{self.controller or self.scenario.controller.scheme}: "
            f"{self.status.split(':', 1)[0] or 'ok'}, "
            f"t = 0..{self.t_stop:g} s, {len(t)} samples, {self.n_modes} modes, signals {', '.join(self.signals)}>"
        )

    def __getitem__(self, key: str) -> np.ndarray:
        return self.signals[key]

    @property
    def n_modes(self) -> int:
        return self.scenario.plant.n_modes

    def metrics(self, t_settle: float = 4.0, t_late: float = 7.0, window: float = 0.1) -> dict[str, Any]:
        """:func:`compute_metrics` of this run (NumPy arrays; NaN where a window is empty)."""
        return compute_metrics(
            self.signals,
            t_settle=t_settle,
            t_late=t_late,
            window=window,
            tip_shape=tip_shape(self.scenario.plant),
            saturated_fraction=self.saturated_fraction,
        )

    def save(self, path: str | Path) -> Path:
        """Write ``.npz`` (signals + metadata JSON) and a ``.csv`` beside it."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "scenario": self.scenario.name,
            "scheme": "" if self.controller else self.scenario.controller.scheme,
            "controller": self.controller,
            "status": self.status,
            "numerics_status": self.numerics_status,
            "t_stop": self.t_stop,
            "n_modes": self.n_modes,
            "model_n_modes": self.scenario.n_model,
            "modal_oracle": self.modal_oracle,
            "saturated_fraction": self.saturated_fraction,
            **run_metadata(self.scenario, self.wall_time_s, self.dt_rule),
            "step_bound": self.step_bound,
            "design": self.design,
            "plant": self.scenario.plant.to_dict(),
        }
        npz = path.with_suffix(".npz")
        with atomic_path(npz) as tmp:
            with open(tmp, "wb") as f:
                np.savez_compressed(f, **self.signals, metadata=json.dumps(meta))
        with atomic_path(path.with_suffix(".csv")) as tmp:
            write_csv(self.signals, tmp, self.n_modes)
        return npz


def run_metadata(scenario: Scenario, wall_time_s: float, dt_rule: str) -> dict[str, Any]:
    """What every result records about how it was integrated."""
    sim = scenario.simulation
    meta: dict[str, Any] = {"integrator": sim.integrator, "dt": sim.dt, "dt_rule": dt_rule, "mode": sim.mode}
    if sim.integrator == "generalized_alpha":
        meta["rho_inf"] = sim.rho_inf
    if sim.mode == "sampled":
        meta["control_period"] = sim.control_period
    meta["wall_time_s"] = wall_time_s
    return meta


def write_csv(signals: dict[str, np.ndarray], path: Path, n_modes: int) -> None:
    cols, names = [signals["t"][:, None]], ["t"]
    q_names = ["th0", "th1", "th2"] + [f"eta{i + 1}" for i in range(n_modes)]
    for key, labels in (("q", q_names), ("qd", [f"{n}_rate" for n in q_names])):
        cols.append(signals[key])
        names += labels
    for key in ("tau", "tau_command", "th_d", "th_h", "e", "f_hat", "F"):
        cols.append(signals[key])
        names += [f"{key}{i}" for i in range(3)]
    cols.append(signals["weight_norm"][:, None])
    names.append("weight_norm")
    np.savetxt(path, np.hstack(cols), delimiter=",", header=",".join(names), comments="", fmt="%.10g")


def moving_average(x: np.ndarray, samples: int) -> np.ndarray:
    """Centred moving average along axis 0 (edges use the available samples). The window is
    clamped to the signal's length, so short signals (early divergence) work too."""
    if x.shape[0] == 0:
        return x.astype(float)
    samples = min(max(1, int(samples)), x.shape[0])
    kernel = np.ones(samples)
    num = np.apply_along_axis(lambda c: np.convolve(c, kernel, mode="same"), 0, x)
    den = np.convolve(np.ones(x.shape[0]), kernel, mode="same")
    return num / den[:, None]


def tip_shape(params) -> np.ndarray:
    """phi_i(l2), i = 1..n: the tip deflection is u(l2) = sum eta_i phi_i(l2)."""
    x = np.array([params.l2])
    return np.array(
        [_core.shape_function(params.to_cpp().shapes, i, params.l2, x)[0] for i in range(1, params.n_modes + 1)]
    )


def compute_metrics(
    signals: dict[str, np.ndarray],
    t_settle: float = 4.0,
    t_late: float = 7.0,
    window: float = 0.1,
    tip_shape: np.ndarray | None = None,
    saturated_fraction: float = float("nan"),
) -> dict[str, Any]:
    """The figures the report compares with the paper, for a run of any length.

    tracking_error_after: max |th_i - th_d,i| for t >= t_settle (the paper's "after about 4 s").
    tracking_error_rms_after: RMS of th_i - th_d,i for t >= t_settle.
    deflection_late: max |eta_i| for t >= t_late (envelope, includes the quasi-static bending).
    deflection_max, peak_torque: max |eta_i|, max |tau_i| over the whole run.
    vibration_late / vibration_early: max |eta_i - moving average over `window`| for t >= t_late /
    t <= 1 s: the oscillation about the quasi-static deflection (docs/conventions.md, C6). Only
    samples whose whole
    averaging window lies inside the run count: a one-sided average at the ends would read the
    slope of the quasi-static deflection as vibration.
    tip_deflection_max: max |u(l2)| over the run, given `tip_shape` = phi_i(l2) (else NaN).
    energy_used: sum |tau . th'| dt [J]; t_end: the last recorded time [s].
    torque_rms: RMS of the applied tau_i over the run [N m]; peak_torque_command: max |tau_i| the
    controller commanded (before any limit; NaN without a tau_command signal); saturated_fraction:
    the fraction of the run's plant steps with a torque or rate limit active, as given.

    Vector metrics are float arrays (one entry per joint or mode). A metric whose time window
    holds no sample (a run that stopped before t_settle or t_late, or recorded nothing) is NaN
    in every entry, never an error and never a value from another window; energy_used needs two
    samples and t_end one, else NaN.
    """
    t, q, e, tau, qd = (np.asarray(signals[k], dtype=float) for k in ("t", "q", "e", "tau", "qd"))
    eta = q[:, 3:]
    dt = float(t[1] - t[0]) if t.size > 1 else float("nan")
    vib = eta - moving_average(eta, round(window / dt) if t.size > 1 else 1)
    settle, late, early, every = t >= t_settle, t >= t_late, t <= 1.0, np.ones(t.shape, dtype=bool)
    # the vibration windows keep only samples whose whole averaging window is inside the run
    interior = (t >= t[0] + 0.5 * window) & (t <= t[-1] - 0.5 * window) if t.size else every
    vib_late, vib_early = late & interior, early & interior

    def amax(x: np.ndarray, mask: np.ndarray) -> np.ndarray:
        return np.abs(x[mask]).max(axis=0) if mask.any() else np.full(x.shape[1], np.nan)

    def rms(x: np.ndarray, mask: np.ndarray) -> np.ndarray:
        return np.sqrt(np.mean(x[mask] ** 2, axis=0)) if mask.any() else np.full(x.shape[1], np.nan)

    power = np.abs(np.sum(tau * qd[:, :3], axis=1))
    return {
        "tracking_error_after": amax(e, settle),
        "tracking_error_rms_after": rms(e, settle),
        "deflection_late": amax(eta, late),
        "deflection_max": amax(eta, every),
        "vibration_late": amax(vib, vib_late),
        "vibration_early": amax(vib, vib_early),
        "peak_torque": amax(tau, every),
        "tip_deflection_max": float(np.abs(eta @ tip_shape).max())
        if tip_shape is not None and t.size
        else float("nan"),
        "energy_used": float(np.sum(power) * dt) if t.size > 1 else float("nan"),
        "t_end": float(t[-1]) if t.size else float("nan"),
        "torque_rms": rms(tau, every),
        "peak_torque_command": amax(np.asarray(signals["tau_command"], dtype=float), every)
        if "tau_command" in signals
        else np.full(3, np.nan),
        "saturated_fraction": float(saturated_fraction),
    }


# Recorded signals of one run: refuse before allocating more than this.
MAX_RECORDING_BYTES = 4 << 30


def recording_bytes(scenario: Scenario) -> int:
    """Memory the recorded signals of ``scenario`` take (float64): t, q, qd, tau, th_d, th_h,
    e, f_hat, F, weight_norm per recorded sample."""
    sim = scenario.simulation
    samples = int(sim.duration / (sim.dt * sim.record_every)) + 2
    per_sample = 1 + 2 * (3 + scenario.plant.n_modes) + 7 * 3 + 1
    return samples * per_sample * 8


def check_recording_size(scenario: Scenario) -> None:
    """ValueError (with the record_every that fits) when the run would record too much."""
    need = recording_bytes(scenario)
    if need > MAX_RECORDING_BYTES:
        sim = scenario.simulation
        fit = sim.record_every * -(-need // MAX_RECORDING_BYTES)
        raise ValueError(
            f"[simulation] duration = {sim.duration:g} s at dt = {sim.dt:g} s, record_every = {sim.record_every} "
            f"would record {need / 2**30:.1f} GiB (limit {MAX_RECORDING_BYTES / 2**30:.0f} GiB): set "
            f"record_every >= {fit}, or shorten the run"
        )


def run(scenario: Scenario, scheme: str | None = None, spec=None, controller: Any = None) -> Result:
    """Design and run one scenario (optionally with another scheme) in the C++ closed loop.

    `spec` reuses a design made before (flexspace.specs.controller_spec) instead of designing
    again. `controller` runs a controller of your own instead of the scenario's scheme: an object
    with step(t, measurement) -> tau or a callable (t, measurement) -> tau, called once per
    control period by the sampled-data loop on the scenario's sensors and actuators
    (flexspace.own_controller says what it is given and what it may have). Result.status is
    flexspace.status.control_status of the run."""
    own = None
    if controller is not None:
        if scheme is not None or spec is not None:
            raise ValueError("run: give either controller= (your own) or scheme= / spec= (a built-in one), not both")
        own = own_controller(controller)
        # The built-in configuration the loop still needs carries only the trajectory th_d (for the
        # record's e and the metrics): computed torque, whose design is nothing but its gains.
        scenario = scenario_for(scenario.with_scheme("computed_torque"), own)
    if scheme is not None:
        scenario = scenario.with_scheme(scheme)
    scenario, dt_rule = resolve_step(scenario)
    sim = scenario.simulation
    check_record_interval(sim.record_every, sim.dt, sim.duration)
    bounds = step_bounds(scenario)
    if dt_rule == "fixed" and (message := step_warning(scenario, bounds)):
        warnings.warn(message, StepBoundWarning, stacklevel=2)
    check_recording_size(scenario)
    if spec is None:
        spec = controller_spec(scenario)
    loop = _core.ClosedLoop(scenario.plant.to_cpp(), core_controller_config(spec), core_simulation_config(scenario))
    q0, qd0 = initial_state(scenario)
    if own is None:
        out = loop.run(q0, qd0)
    else:
        out = loop.run_with(own.step, own.reset, own.name, q0, qd0)
    signals = {k: np.asarray(out[k]) for k in SIGNALS}
    design: dict[str, Any] = {"P": spec.rbf.P.tolist(), "rbf_nodes": spec.rbf.n_nodes}
    if own is not None:
        design = {"controller": own.name}
    elif spec.hybrid_design is not None:
        h = spec.hybrid_design
        design |= {
            "mu": h.mu,
            "K_F": h.K_F.tolist(),
            "lqr_closed_loop_max_real_eig": float(np.max(h.closed_loop_eigenvalues.real)),
            "design_point": None if h.q_design is None else h.q_design.tolist(),
        }
    if spec.flight is not None:
        design["flight"] = spec.flight.to_dict()
    if spec.sampled_check is not None:
        design["sampled_check_max_radius"] = spec.sampled_check.max_radius
    numerics = str(out["status"])
    if own is not None and out["controller_error"]:
        numerics = f"controller error: {out['controller_error']}"
    if numerics.startswith("diverged"):
        numerics += divergence_detail(signals, scenario)
    steps = int(out["steps_completed"])
    saturated = int(out["saturated_steps"]) / steps if steps > 0 else 0.0
    metrics = compute_metrics(
        signals, t_settle=scenario.status.t_settle, tip_shape=tip_shape(scenario.plant), saturated_fraction=saturated
    )
    status = control_status(
        numerics, metrics, ControlLimits.from_scenario(scenario), modal_oracle=oracle_note(scenario)
    )
    return Result(
        scenario=scenario,
        signals=signals,
        status=status,
        t_stop=float(out["t_stop"]),
        design=design,
        numerics_status=numerics,
        wall_time_s=float(out["wall_time_s"]),
        dt_rule=dt_rule,
        saturated_fraction=saturated,
        modal_oracle=scenario.uses_modal_oracle,
        step_bound=bound_report(scenario, bounds),
        controller=own.name if own is not None else "",
        exception=out["controller_exception"] if own is not None else None,
    )


def oracle_note(scenario: Scenario) -> bool:
    """Whether the status says "(modal oracle)": a run that models flight hardware ([sensors] or
    [actuators] set) but still hands the controller the plant's modal coordinates."""
    bench = not (scenario.sensors.ideal and scenario.actuators.pass_through)
    return bench and scenario.uses_modal_oracle


def divergence_detail(signals: dict[str, np.ndarray], scenario: Scenario) -> str:
    """Which divergence guard of [simulation] stopped the run, as text: the configured guard the
    last recorded sample came nearest to (relative to its limit); the closed loop reports only
    that one of them fired."""
    sim = scenario.simulation
    q, qd, tau = (np.asarray(signals[k]) for k in ("q", "qd", "tau"))
    if not q.shape[0]:
        return ""
    guards = []  # (value / limit, key, limit, value, unit)
    if math.isfinite(sim.max_abs_state):
        value = float(max(np.max(np.abs(q[-1])), np.max(np.abs(qd[-1]))))
        guards.append(
            (value / sim.max_abs_state, "max_abs_state", sim.max_abs_state, value, "(rad, m, and their rates)")
        )
    if math.isfinite(sim.max_abs_torque):
        value = float(np.max(np.abs(tau[-1])))
        guards.append((value / sim.max_abs_torque, "max_abs_torque", sim.max_abs_torque, value, "N m"))
    if math.isfinite(sim.max_energy):
        from .plant import Plant

        value = float(Plant(scenario.plant).energy(q[-1], qd[-1]))
        guards.append((value / sim.max_energy, "max_energy", sim.max_energy, value, "J"))
    if not guards:
        return ""
    _, key, limit, value, unit = max(guards)
    return f": [simulation].{key} = {limit:g} {unit} (the last recorded sample is at {value:.4g})"


def load_result(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read a saved ``.npz`` back: (signals, metadata). A FIFO or device is refused, not read."""
    from .guards import check_regular_file

    check_regular_file(path, "result file", limit=1 << 40)
    with open(path, "rb") as f, np.load(f, allow_pickle=False) as data:  # a torn file is closed too
        signals = {k: data[k] for k in data.files if k != "metadata"}
        meta = json.loads(str(data["metadata"])) if "metadata" in data.files else {}
    return signals, meta
