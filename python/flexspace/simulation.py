"""Run a scenario in the C++ closed loop and summarise it.

``run(scenario)`` is the one-call entry point: it designs the controller (P, LQR), runs the whole
closed loop in C++ with the GIL released and returns a :class:`Result` with every signal.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from .config import Scenario
from .specs import controller_spec, core_controller_config, core_simulation_config, initial_state
from .step_choice import resolve_step

SIGNALS = ("t", "q", "qd", "tau", "th_d", "th_h", "e", "f_hat", "F", "weight_norm")


@dataclasses.dataclass
class Result:
    """Every recorded signal of one closed-loop run (row k is time t[k])."""

    scenario: Scenario
    signals: dict[str, np.ndarray]
    status: str  # "" when the run reached its duration, else why it stopped
    t_stop: float
    design: dict[str, Any]  # mu, LQR eigenvalues, P ... (JSON-serialisable)
    wall_time_s: float = float("nan")  # [s] the C++ stepping loop, measured in C++
    dt_rule: str = "fixed"  # how the plant step was set ("fixed" or the "auto" rule applied)

    @property
    def ok(self) -> bool:
        return self.status == ""

    def __getitem__(self, key: str) -> np.ndarray:
        return self.signals[key]

    @property
    def n_modes(self) -> int:
        return self.scenario.plant.n_modes

    def metrics(self, t_settle: float = 4.0, t_late: float = 7.0, window: float = 0.1) -> dict[str, Any]:
        return compute_metrics(self.signals, t_settle=t_settle, t_late=t_late, window=window)

    def save(self, path: str | Path) -> Path:
        """Write ``.npz`` (signals + metadata JSON) and a ``.csv`` beside it."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "scenario": self.scenario.name,
            "scheme": self.scenario.controller.scheme,
            "status": self.status,
            "t_stop": self.t_stop,
            "n_modes": self.n_modes,
            **run_metadata(self.scenario, self.wall_time_s, self.dt_rule),
            "design": self.design,
            "plant": self.scenario.plant.to_dict(),
        }
        np.savez_compressed(path.with_suffix(".npz"), **self.signals, metadata=json.dumps(meta))
        write_csv(self.signals, path.with_suffix(".csv"), self.n_modes)
        return path.with_suffix(".npz")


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
    for key in ("tau", "th_d", "th_h", "e", "f_hat", "F"):
        cols.append(signals[key])
        names += [f"{key}{i}" for i in range(3)]
    cols.append(signals["weight_norm"][:, None])
    names.append("weight_norm")
    np.savetxt(path, np.hstack(cols), delimiter=",", header=",".join(names), comments="", fmt="%.10g")


def moving_average(x: np.ndarray, samples: int) -> np.ndarray:
    """Centred moving average along axis 0 (edges use the available samples)."""
    samples = max(1, int(samples))
    kernel = np.ones(samples)
    num = np.apply_along_axis(lambda c: np.convolve(c, kernel, mode="same"), 0, x)
    den = np.convolve(np.ones(x.shape[0]), kernel, mode="same")
    return num / den[:, None]


def compute_metrics(
    signals: dict[str, np.ndarray], t_settle: float = 4.0, t_late: float = 7.0, window: float = 0.1
) -> dict[str, Any]:
    """The figures the report compares with the paper.

    tracking_error_after: max |th_i - th_d,i| for t >= t_settle (the paper's "after about 4 s").
    deflection_late: max |eta_i| for t >= t_late (envelope, includes the quasi-static bending).
    vibration_late / vibration_early: max |eta_i - moving average over `window`| for t >= t_late /
    t <= 1 s: the oscillation about the quasi-static deflection (model-spec section 4).
    """
    t, q, e, tau = signals["t"], signals["q"], signals["e"], signals["tau"]
    eta = q[:, 3:]
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    vib = eta - moving_average(eta, round(window / dt))
    settle, late, early = t >= t_settle, t >= t_late, t <= 1.0

    def amax(x, mask):
        return np.abs(x[mask]).max(axis=0).tolist() if mask.any() else [float("nan")] * x.shape[1]

    qd = signals["qd"]
    power = np.abs(np.sum(tau * qd[:, :3], axis=1))
    return {
        "tracking_error_after": amax(e, settle),
        "tracking_error_rms_after": np.sqrt(np.mean(e[settle] ** 2, axis=0)).tolist() if settle.any() else None,
        "deflection_late": amax(eta, late),
        "deflection_max": amax(eta, t >= 0),
        "vibration_late": amax(vib, late),
        "vibration_early": amax(vib, early),
        "peak_torque": amax(tau, t >= 0),
        "energy_used": float(np.sum(power) * dt),
        "t_end": float(t[-1]) if t.size else 0.0,
    }


def run(scenario: Scenario, scheme: str | None = None) -> Result:
    """Design and run one scenario (optionally with another scheme) in the C++ closed loop."""
    if scheme is not None:
        scenario = scenario.with_scheme(scheme)
    scenario, dt_rule = resolve_step(scenario)
    spec = controller_spec(scenario)
    loop = _core.ClosedLoop(scenario.plant.to_cpp(), core_controller_config(spec), core_simulation_config(scenario))
    q0, qd0 = initial_state(scenario)
    out = loop.run(q0, qd0)
    signals = {k: np.asarray(out[k]) for k in SIGNALS}
    design: dict[str, Any] = {"P": spec.rbf.P.tolist(), "rbf_nodes": spec.rbf.n_nodes}
    if spec.hybrid_design is not None:
        h = spec.hybrid_design
        design |= {
            "mu": h.mu,
            "K_F": h.K_F.tolist(),
            "lqr_closed_loop_max_real_eig": float(np.max(h.closed_loop_eigenvalues.real)),
            "design_point": None if h.q_design is None else h.q_design.tolist(),
        }
    return Result(
        scenario=scenario,
        signals=signals,
        status=out["status"],
        t_stop=float(out["t_stop"]),
        design=design,
        wall_time_s=float(out["wall_time_s"]),
        dt_rule=dt_rule,
    )


def load_result(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read a saved ``.npz`` back: (signals, metadata)."""
    with np.load(path, allow_pickle=False) as data:
        signals = {k: data[k] for k in data.files if k != "metadata"}
        meta = json.loads(str(data["metadata"])) if "metadata" in data.files else {}
    return signals, meta
