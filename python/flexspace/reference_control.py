"""Pure-NumPy reference of the closed loop: readable, slow, and the oracle the C++ is tested
against. Same equations and the same discrete-time choices as ``cpp/src/controller.cpp`` and
``cpp/src/closed_loop.cpp`` (docs/controllers.md):

    tau = D0 (th''_ref - kv e_r' - kp e_r) + C0 - D0 f_hat
    f_hat = W^T alpha(X),  W' = gamma alpha x^T P B,  x = (e_r, e_r')
    e_h'' = -a e_h' - b e_h + F,  F = -K_F z,  z = (eta, e, eta', e')

Continuous mode integrates (q, q', W, e_h, e_h') together by RK4 with the law evaluated at every
stage; the RBF's th'' input is the plant's rigid acceleration from the first stage of the
previous step (docs/conventions.md, E7).
"""

from __future__ import annotations

import math

import numpy as np

from .config import SENSOR_FIELDS, Scenario, TrajectoryConfig
from .params import PlantParams
from .specs import ControllerSpec

# ---------------------------------------------------------------------------------------------
# Trajectories


def desired(traj: TrajectoryConfig, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(th_d, th_d', th_d'') at time t."""
    if traj.kind in ("paper", "sinusoid"):
        if traj.kind == "paper":
            off, amp = np.array([0.0, math.pi / 3, -math.pi / 3]), np.array([0.0, 1.0, 1.0])
            w, ph = np.array([0.0, math.pi / 3, math.pi / 3]), np.array([0.0, math.pi / 2, 0.0])
        else:
            off, amp = np.array(traj.offset), np.array(traj.amplitude)
            w, ph = np.array(traj.angular_frequency), np.array(traj.phase)
        arg = w * t + ph
        return off + amp * np.sin(arg), amp * w * np.cos(arg), -amp * w * w * np.sin(arg)
    if traj.kind == "constant":
        return np.array(traj.position), np.zeros(3), np.zeros(3)
    if traj.kind == "quintic":
        s0, s1 = np.array(traj.start), np.array(traj.goal)
        tau = min(max((t - traj.t_start) / traj.duration, 0.0), 1.0)
        inside = 0.0 < tau < 1.0
        p = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        dp = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / traj.duration if inside else 0.0
        ddp = (60 * tau - 180 * tau**2 + 120 * tau**3) / traj.duration**2 if inside else 0.0
        return s0 + (s1 - s0) * p, (s1 - s0) * dp, (s1 - s0) * ddp
    # table: quintic Hermite per segment
    T = np.asarray(traj.time)
    P, V, A = (np.asarray(x) for x in (traj.table_position, traj.table_velocity, traj.table_acceleration))
    if t <= T[0]:
        return P[0].copy(), np.zeros(3), np.zeros(3)
    if t >= T[-1]:
        return P[-1].copy(), np.zeros(3), np.zeros(3)
    k = int(np.searchsorted(T, t, side="right") - 1)
    h = T[k + 1] - T[k]
    s = (t - T[k]) / h
    p0, v0, a0, p1, v1, a1 = P[k], V[k] * h, A[k] * h * h, P[k + 1], V[k + 1] * h, A[k + 1] * h * h
    # Coefficients of p(s) = sum c_i s^i matching value, slope, curvature at both ends.
    c0, c1, c2 = p0, v0, a0 / 2
    c3 = 10 * (p1 - p0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
    c4 = -15 * (p1 - p0) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
    c5 = 6 * (p1 - p0) - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
    pos = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
    vel = (c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))) / h
    acc = (2 * c2 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))) / (h * h)
    return pos, vel, acc


# ---------------------------------------------------------------------------------------------
# Dynamics backends


class NumpyDynamics:
    """Plant dynamics from :mod:`flexspace.reference_dynamics` (pure NumPy)."""

    def __init__(self, params: PlantParams) -> None:
        from . import reference_dynamics

        self._rd = reference_dynamics
        self.params = params

    def mass_matrix_and_bias(self, q, qd):
        return self._rd.mass_matrix_and_bias(self.params, q, qd)


class CppDynamics:
    """Plant dynamics from the C++ core (for fast cross-checks of the control logic alone)."""

    def __init__(self, params: PlantParams) -> None:
        from .plant import Plant

        self.plant = Plant(params)

    def mass_matrix_and_bias(self, q, qd):
        return self.plant.mass_matrix(q), self.plant.bias_forces(q, qd)


def _make(backend: str, params: PlantParams):
    if backend == "numpy":
        return NumpyDynamics(params)
    if backend == "cpp":
        return CppDynamics(params)
    raise ValueError(f"backend = {backend!r} is unknown: use 'numpy' or 'cpp'")


def reduced(D: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(D_req, C_req) of docs/conventions.md, C5."""
    X = np.linalg.solve(D[3:, 3:], D[3:, :3])
    return D[:3, :3] - D[:3, 3:] @ X, h[:3] - X.T @ h[3:]


# ---------------------------------------------------------------------------------------------
# Controller


class ReferenceController:
    def __init__(self, spec: ControllerSpec, backend: str = "numpy") -> None:
        self.spec = spec
        self.nominal = _make(backend, spec.nominal_params)

    def initial_state(self):
        return np.zeros((self.spec.rbf.n_nodes, 3)), np.zeros(3), np.zeros(3)

    def gain(self, th1: float, th2: float) -> np.ndarray:
        """K_F, or its bilinear interpolation over the schedule's grid (clamped at the edges)."""
        s = self.spec
        if not s.schedule_gains.size:
            return s.K_F

        def cell(axis: np.ndarray, x: float) -> tuple[int, int, float]:
            if axis.size == 1 or x <= axis[0]:
                return 0, 0, 0.0
            if x >= axis[-1]:
                return axis.size - 2, axis.size - 1, 1.0
            i = int(np.searchsorted(axis, x, side="right") - 1)
            return i, i + 1, (x - axis[i]) / (axis[i + 1] - axis[i])

        i, i1, u = cell(s.schedule_theta1, th1)
        j, j1, v = cell(s.schedule_theta2, th2)
        G = s.schedule_gains
        return (1 - u) * (1 - v) * G[i, j] + (1 - u) * v * G[i, j1] + u * (1 - v) * G[i1, j] + u * v * G[i1, j1]

    def clamp_to_bound(self, W: np.ndarray) -> np.ndarray:
        """After each step the projection bound rescales W back onto |W|_F <= max: the
        continuous-time projection alone lets a finite step overshoot the sphere."""
        r = self.spec.rbf
        if self.spec.use_rbf and r.bound == "projection":
            norm = np.linalg.norm(W)
            if norm > r.max_weight_norm:
                return W * (r.max_weight_norm / norm)
        return W

    def evaluate(self, t, q, qd, qdd_est, W, eh, ehd) -> dict:
        s = self.spec
        n = s.n_modes
        th, thd, eta, etad = q[:3], qd[:3], q[3:], qd[3:]
        pd, vd, ad = desired(s.trajectory, t)
        e, ed = th - pd, thd - vd
        if s.hybrid_enabled:
            F = -self.gain(th[1], th[2]) @ np.concatenate([eta, e, etad, ed])
            ehdd = -s.a * ehd - s.b * eh + F
            ref = (pd + eh, vd + ehd, ad + ehdd)
        else:
            F, ehdd, ref = np.zeros(3), np.zeros(3), (pd, vd, ad)
        er, erd = th - ref[0], thd - ref[1]
        D, h = self.nominal.mass_matrix_and_bias(q, qd)
        Dreq, Creq = reduced(D, h)
        D0, C0 = s.mass_scale * Dreq, s.bias_scale * Creq
        f_hat, dW = np.zeros(3), np.zeros_like(W)
        if s.use_rbf:
            r = s.rbf
            X = np.concatenate([th, thd, qdd_est, eta, etad, er, erd])
            assert X.size == 15 + 2 * n
            Xs = (X[r.input_indices] - r.input_offset) / r.input_scale
            alpha = np.exp(-np.sum((Xs[None, :] - r.centres) ** 2, axis=1) / r.widths**2)
            f_hat = W.T @ alpha
            PBx = (r.P @ np.concatenate([er, erd]))[3:]
            dW = r.gamma * np.outer(alpha, PBx)
            if r.bound == "sigma":
                dW -= r.gamma * r.sigma * W
            elif r.bound == "projection":
                w2 = float(np.sum(W * W))
                inner = float(np.sum(W * dW))
                if w2 >= (1.0 - 1e-9) * r.max_weight_norm**2 and inner > 0:  # on the sphere, to round-off
                    dW -= inner / w2 * W
        tau = D0 @ (ref[2] - s.kv * erd - s.kp * er) + C0 - D0 @ f_hat
        return {
            "tau": tau,
            "th_d": pd,
            "th_h": ref[0],
            "e": e,
            "f_hat": f_hat,
            "F": F,
            "weight_norm": float(np.linalg.norm(W)),
            "dW": dW,
            "deh": ehd,
            "dehd": ehdd,
        }


# ---------------------------------------------------------------------------------------------
# Closed loop


def simulate(scenario: Scenario, spec: ControllerSpec, backend: str = "numpy", steps: int | None = None) -> dict:
    """Run the closed loop in NumPy (continuous or sampled mode), same record as the C++ run."""
    from .specs import initial_state
    from .step_choice import resolve_step

    scenario = resolve_step(scenario)[0]  # the step the C++ run of the scenario takes
    sim = scenario.simulation
    if any(getattr(sim, k) > 0 for k in SENSOR_FIELDS) or math.isfinite(sim.max_energy):
        raise ValueError("the NumPy reference has no sensor model and no energy guard: switch them off to compare")
    plant = _make(backend, scenario.plant)
    ctrl = ReferenceController(spec, backend)
    q, qd = initial_state(scenario)
    W, eh, ehd = ctrl.initial_state()
    dt = sim.dt
    n_steps = int(round(sim.duration / dt)) if steps is None else steps
    sat = np.asarray(sim.torque_saturation)

    def accel(q, qd, tau):
        D, h = plant.mass_matrix_and_bias(q, qd)
        rhs = -h
        rhs[:3] += np.clip(tau, -sat, sat)
        return np.linalg.solve(D, rhs)

    rec: dict[str, list] = {k: [] for k in ("t", "q", "qd", "tau", "th_d", "th_h", "e", "f_hat", "F", "weight_norm")}

    def record(t, out, tau):
        rec["t"].append(t)
        rec["q"].append(q.copy())
        rec["qd"].append(qd.copy())
        rec["tau"].append(np.clip(tau, -sat, sat))
        for k in ("th_d", "th_h", "e", "f_hat", "F", "weight_norm"):
            rec[k].append(out[k])

    qdd_prev = np.zeros(3)
    status = ""
    per_control = int(round(sim.control_period / dt))
    tau_held, thd_prev = np.zeros(3), qd[:3].copy()
    for k in range(n_steps):
        t = k * dt
        if sim.mode == "continuous":
            out = ctrl.evaluate(t, q, qd, qdd_prev, W, eh, ehd)
            if k % sim.record_every == 0:
                record(t, out, out["tau"])
            ks = []
            y = (q, qd, W, eh, ehd)
            for i, c in enumerate((0.0, 0.5, 0.5, 1.0)):
                if i == 0:
                    o, ys = out, y
                else:
                    prev = ks[-1]
                    ys = tuple(a + c * dt * b for a, b in zip(y, prev))
                    o = ctrl.evaluate(t + c * dt, ys[0], ys[1], qdd_prev, ys[2], ys[3], ys[4])
                qdd = accel(ys[0], ys[1], o["tau"])
                if i == 0:
                    qdd_first = qdd[:3].copy()
                ks.append((ys[1], qdd, o["dW"], o["deh"], o["dehd"]))
            q, qd, W, eh, ehd = (a + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4) for a, k1, k2, k3, k4 in zip(y, *ks))
            W = ctrl.clamp_to_bound(W)
            qdd_prev = qdd_first
        else:
            if k % per_control == 0:
                Tc = per_control * dt
                est = qdd_prev if sim.acceleration_source == "previous" else (qd[:3] - thd_prev) / Tc
                thd_prev = qd[:3].copy()
                out = ctrl.evaluate(t, q, qd, est, W, eh, ehd)
                W = ctrl.clamp_to_bound(W + Tc * out["dW"])
                ehd = ehd + Tc * out["dehd"]
                eh = eh + Tc * ehd
                tau_held = out["tau"]
            if k % sim.record_every == 0:
                record(t, out, tau_held)
            k1q, k1v = qd, accel(q, qd, tau_held)
            qdd_prev = k1v[:3].copy()
            k2q, k2v = qd + 0.5 * dt * k1v, accel(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v, tau_held)
            k3q, k3v = qd + 0.5 * dt * k2v, accel(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v, tau_held)
            k4q, k4v = qd + dt * k3v, accel(q + dt * k3q, qd + dt * k3v, tau_held)
            q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            qd = qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            status = "state became non-finite (NaN or inf)"
            break
    return {k: np.asarray(v) for k, v in rec.items()} | {"status": status}
