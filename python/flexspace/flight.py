"""Flight-rate control: design of the sampled-data observer-LQR and the stability check.

The flight structure (``ControllerConfig.structure = "observer_lqr"``, C++ ``observer_lqr.hpp``)
runs once per control period T on the measured state: a disturbance observer estimates the
acceleration the nominal model gets wrong, and a discrete-time LQR with integral action commands
the joint accelerations that a computed-torque inner loop turns into a torque held over T.

Design (:func:`design_observer_lqr`): at each node of a grid over (th1, th2) the exact one-step
map of the nominal n-mode plant under that held torque, ``s_{k+1} = A s_k + B u_k`` with
``s = (q, q')``, is linearized at rest with eta = 0 by central differences through the plant's own
integrator, augmented with the error integral ``xi_{k+1} = xi_k + T e_k``, and the discrete
Riccati equation gives ``K``. The plant's pinned-beam modes are a few thousand rad/s, so over
one period the held torque does not give the acceleration a continuous-time ``th'' = u`` model
predicts; the exact map is what keeps n = 4 and 6 stable.

Check (:func:`stability_check`): the sampled closed loop, plant + hold + the controller's own
update rule (through the C++ controller), is run period by period; at points along the run its
one-period map is linearized by central differences and the spectral radius of that Jacobian
is reported. A radius >= 1 at any point predicts that the design loses the trajectory.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import scipy.linalg

from . import _core
from .params import PlantParams
from .plant import Plant

# Size of a central-difference step relative to the magnitude of each coordinate.
_FD_RELATIVE = 1e-6
_FD_ABSOLUTE = 1e-7
# The stability check estimates its own noise where the radius is this close to 1, and calls a
# point unresolved when |1 - radius| is within this factor of that noise.
_RESOLUTION_NEEDED = 1e-4
_RESOLUTION_FACTOR = 3.0


@dataclasses.dataclass(frozen=True)
class ObserverLqrWeights:
    """Diagonal LQR weights on x = (xi, e, eta, e', eta') and u (rad/s^2) per unit of T."""

    integral: float = 1e4  # on xi [rad s]
    error: float = 1e2  # on e [rad]
    modal: float = 1e2  # on eta [m]
    rate: float = 1.0  # on e' [rad/s]
    modal_rate: float = 1e-2  # on eta' [m/s]
    control: float = 1e-6  # on u [rad/s^2]


@dataclasses.dataclass
class ObserverLqrDesign:
    period: float  # [s]
    schedule_theta1: np.ndarray  # (N1,) [rad]
    schedule_theta2: np.ndarray  # (N2,) [rad]
    gains: np.ndarray  # (N1, N2, 3, 2n + 9)
    design_radius: np.ndarray  # (N1, N2) spectral radius of A - B K of the design model per node
    model: str  # "exact" (held-torque one-step map) or "acceleration" (th'' = u held)


def _integrate(plant: Plant, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, steps: int, dt: float, integrator: str):
    # The bound rollout itself (what Plant.rollout calls after checking its Python arguments, all
    # of them made here): this runs once per control period of every check, a million times in
    # a `flexspace paper`.
    Q, QD, _, status = plant._rollout(q, qd, tau, steps, dt, integrator, 1.0)
    if status:
        raise RuntimeError(f"plant integration failed in the design linearization: {status}")
    return Q[-1], QD[-1]


def held_torque_map(
    plant: Plant, q: np.ndarray, qd: np.ndarray, u: np.ndarray, period: float, dt: float, integrator: str = "rk4"
) -> tuple[np.ndarray, np.ndarray]:
    """(q, q') one control period later when the exact computed-torque law for the commanded
    joint acceleration u, tau = D_req(q) u + C_req(q, q'), is held over the period."""
    D, C = plant.reduced_dynamics(q, qd)
    steps = max(1, round(period / dt))
    return _integrate(plant, q, qd, D @ u + C, steps, dt, integrator)


_LINEARIZATIONS: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}


def linearized_held_torque_map(
    plant: Plant, q0: np.ndarray, period: float, dt: float, integrator: str = "rk4"
) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of s_{k+1} = A s_k + B u_k about (q0, q' = 0, u = 0), s = (q, q'). Cached per plant,
    point, period, step and integrator: a design tried with other weights reuses it."""
    key = (repr(sorted(plant.params.to_dict().items())), tuple(np.asarray(q0, float)), period, dt, integrator)
    if key not in _LINEARIZATIONS:
        if len(_LINEARIZATIONS) > 4096:
            _LINEARIZATIONS.clear()
        _LINEARIZATIONS[key] = _linearize_held_torque_map(plant, q0, period, dt, integrator)
    A, B = _LINEARIZATIONS[key]
    return A.copy(), B.copy()


def _linearize_held_torque_map(
    plant: Plant, q0: np.ndarray, period: float, dt: float, integrator: str
) -> tuple[np.ndarray, np.ndarray]:
    nd = plant.n_dof
    s0 = np.concatenate([q0, np.zeros(nd)])

    def f(s: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.concatenate(held_torque_map(plant, s[:nd], s[nd:], u, period, dt, integrator))

    A = np.empty((2 * nd, 2 * nd))
    for i in range(2 * nd):
        h = _FD_RELATIVE * max(1.0, abs(s0[i])) if i < 3 else _FD_ABSOLUTE
        sp, sm = s0.copy(), s0.copy()
        sp[i] += h
        sm[i] -= h
        A[:, i] = (f(sp, np.zeros(3)) - f(sm, np.zeros(3))) / (2 * h)
    B = np.empty((2 * nd, 3))
    for j in range(3):
        h = 1e-4
        up, um = np.zeros(3), np.zeros(3)
        up[j], um[j] = h, -h
        B[:, j] = (f(s0, up) - f(s0, um)) / (2 * h)
    return A, B


def acceleration_model_map(plant: Plant, q0: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the continuous model th'' = u, D_ff eta'' + K eta = -D_fr u at q0, discretized
    exactly with u held (zero-order hold): the simpler design model, wrong for stiff pinned modes."""
    nd = plant.n_dof
    D = plant.mass_matrix(q0)
    Dff, Dfr = D[3:, 3:], D[3:, :3]
    K = plant.stiffness
    Ac = np.zeros((2 * nd, 2 * nd))
    Bc = np.zeros((2 * nd, 3))
    Ac[:nd, nd:] = np.eye(nd)
    Ac[nd + 3 :, 3:nd] = -np.linalg.solve(Dff, K)
    Bc[nd : nd + 3, :] = np.eye(3)
    Bc[nd + 3 :, :] = -np.linalg.solve(Dff, Dfr)
    M = np.zeros((2 * nd + 3, 2 * nd + 3))
    M[: 2 * nd, : 2 * nd] = Ac
    M[: 2 * nd, 2 * nd :] = Bc
    E = scipy.linalg.expm(M * period)
    return E[: 2 * nd, : 2 * nd], E[: 2 * nd, 2 * nd :]


def integral_augmented(A: np.ndarray, B: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """x = (xi, q, q') with xi_{k+1} = xi_k + T (th_k - r_k): the design model of the LQR."""
    ns = A.shape[0]
    Aa = np.zeros((ns + 3, ns + 3))
    Aa[:3, :3] = np.eye(3)
    Aa[:3, 3:6] = period * np.eye(3)
    Aa[3:, 3:] = A
    Ba = np.vstack([np.zeros((3, 3)), B])
    return Aa, Ba


def discrete_lqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """K of u = -K x minimizing sum x^T Q x + u^T R u for x_{k+1} = A x_k + B u_k."""
    try:
        P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"the discrete LQR design has no stabilizing solution ({exc})") from exc
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    if not np.all(np.isfinite(K)):
        raise ValueError("the discrete LQR design gave a non-finite gain")
    return K


def weight_matrices(weights: ObserverLqrWeights, n_modes: int, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Q, R of the discrete LQR: the continuous-time weights times T (a sum over samples
    approximates the integral), so a design means the same thing at every rate."""
    w = weights
    q = np.concatenate(
        [
            np.full(3, w.integral),
            np.full(3, w.error),
            np.full(n_modes, w.modal),
            np.full(3, w.rate),
            np.full(n_modes, w.modal_rate),
        ]
    )
    return np.diag(q) * period, np.eye(3) * w.control * period


def design_observer_lqr(
    params: PlantParams,
    period: float,
    dt: float,
    schedule_theta1: Sequence[float],
    schedule_theta2: Sequence[float],
    th0: float = 0.0,
    weights: ObserverLqrWeights | None = None,
    model: str = "exact",
    integrator: str = "rk4",
) -> ObserverLqrDesign:
    """One discrete integral LQR per (th1, th2) node on the nominal plant at the flight period."""
    if not (period > 0 and math.isfinite(period)):
        raise ValueError(f"period = {period!r} must be positive and finite")
    if model not in ("exact", "acceleration"):
        raise ValueError(f"model = {model!r} is not one of exact, acceleration")
    weights = weights or ObserverLqrWeights()
    plant = Plant(params)
    n = params.n_modes
    Q, R = weight_matrices(weights, n, period)
    t1 = np.asarray(schedule_theta1, float)
    t2 = np.asarray(schedule_theta2, float)
    gains = np.zeros((t1.size, t2.size, 3, 2 * n + 9))
    radius = np.zeros((t1.size, t2.size))
    for i, a in enumerate(t1):
        for j, b in enumerate(t2):
            q0 = np.zeros(3 + n)
            q0[:3] = (th0, a, b)
            if model == "exact":
                A, B = linearized_held_torque_map(plant, q0, period, dt, integrator)
            else:
                A, B = acceleration_model_map(plant, q0, period)
            Aa, Ba = integral_augmented(A, B, period)
            try:
                K = discrete_lqr(Aa, Ba, Q, R)
            except ValueError as exc:
                raise ValueError(f"observer-LQR design at (th1, th2) = ({a:g}, {b:g}) rad: {exc}") from None
            gains[i, j] = K
            radius[i, j] = float(np.max(np.abs(np.linalg.eigvals(Aa - Ba @ K))))
    return ObserverLqrDesign(period, t1, t2, gains, radius, model)


def schedule_axes(
    theta_min: np.ndarray, theta_max: np.ndarray, nodes: int = 5, margin: float = 0.1
) -> tuple[np.ndarray, np.ndarray]:
    """Grid axes for th1, th2 that cover [min - margin, max + margin] with `nodes` nodes each."""
    axes = []
    for k in (1, 2):
        lo, hi = float(theta_min[k]) - margin, float(theta_max[k]) + margin
        axes.append(np.linspace(lo, hi, nodes) if nodes > 1 else np.array([0.5 * (lo + hi)]))
    return axes[0], axes[1]


# ---------------------------------------------------------------------------------------------
# The stability check: the linearized sampled closed loop along the run


@dataclasses.dataclass
class StabilityCheck:
    times: np.ndarray  # [s] where the one-period map was linearized
    radius: np.ndarray  # spectral radius of its Jacobian at each time
    period: float
    diverged_at: float | None = None  # [s] when the nonlinear loop itself left the state bounds
    late_error: float = float("nan")  # [rad] max |th - th_d| after t_settle along the checked run
    # [-] per point: how far the radius moves when the finite-difference step changes (0 where the
    # radius is far enough from 1 not to need the estimate)
    resolution: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))

    @property
    def unresolved_at(self) -> float | None:
        """[s] the first point whose radius is within its finite-difference noise of 1 (the
        check cannot say on which side of 1 it lies), None if every point is resolved."""
        for t, r, res in zip(self.times, self.radius, self.resolution):
            if abs(1.0 - r) <= _RESOLUTION_FACTOR * res:
                return float(t)
        return None

    @property
    def max_radius(self) -> float:
        """Largest radius at the points linearized (all before a divergence, if any)."""
        return float(np.max(self.radius)) if self.radius.size else float("nan")

    @property
    def stable(self) -> bool:
        return (
            self.diverged_at is None and bool(self.radius.size) and self.max_radius < 1.0 and self.unresolved_at is None
        )

    def summary(self) -> str:
        k = int(np.argmax(self.radius)) if self.radius.size else 0
        text = (
            f"spectral radius of the sampled closed loop (T = {self.period * 1e3:g} ms): max {self.max_radius:.6f} "
            f"at t = {self.times[k]:.3g} s over {self.radius.size} points"
            if self.radius.size
            else f"sampled closed loop (T = {self.period * 1e3:g} ms): no point linearized"
        )
        if self.unresolved_at is not None:
            i = int(np.flatnonzero(self.times == self.unresolved_at)[0])
            text += (
                f"; the check cannot resolve the radius from 1 at t = {self.unresolved_at:.3g} s: |1 - radius| = "
                f"{abs(1.0 - self.radius[i]):.2g} is within the finite-difference noise {self.resolution[i]:.2g} "
                "(the control period is too short for this check to decide)"
            )
        return text + (f"; the loop diverged at t = {self.diverged_at:.3g} s" if self.diverged_at is not None else "")


class SampledLoop:
    """The sampled closed loop driven period by period from Python: the C++ controller's own
    step (its update rule) and the C++ plant under the held, saturated torque."""

    def __init__(
        self, plant_params: PlantParams, controller_config, period: float, dt: float, integrator: str, saturation
    ):
        self.plant = Plant(plant_params)
        self.n = plant_params.n_modes
        # The controller's model may have fewer modes than this plant: it is given the first ones.
        self.n_model = int(controller_config.nominal.params.n_modes)
        if self.n_model > self.n:
            raise ValueError(
                f"the controller's model has n_modes = {self.n_model} but the plant only n_modes = {self.n}"
            )
        self.ctl = _core.Controller(controller_config, self.n_model)
        self.period, self.dt, self.integrator = period, dt, integrator
        self.steps = max(1, round(period / dt))
        self.saturation = np.asarray(saturation, float)
        self.saturated = bool(np.isfinite(self.saturation).any())
        hybrid = controller_config.hybrid.enabled
        observer = controller_config.structure == "observer_lqr"
        nW = 3 * controller_config.rbf.n_nodes if controller_config.use_rbf else 0
        # Which packed controller states have dynamics (see Controller.packed_state): W, e_h, e_h',
        # xi, d_hat, rate_prev, acc_prev, tau_prev, blend (constant), samples (a counter).
        active = np.zeros(self.ctl.packed_state.size, bool)
        active[:nW] = True
        active[nW : nW + 6] = hybrid
        active[nW + 6 : nW + 21] = observer
        self.active = active
        self.nW = nW

    def map(self, t: float, q: np.ndarray, qd: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        self.ctl.packed_state = c
        nd = 3 + self.n_model
        tau = self.ctl.step(t, q[:nd], qd[:nd], np.zeros(3), self.period)
        if self.saturated:  # np.minimum/maximum: np.clip's values at a fraction of its call cost
            tau = np.maximum(np.minimum(tau, self.saturation), -self.saturation)
        q1, qd1 = _integrate(self.plant, q, qd, tau, self.steps, self.dt, self.integrator)
        return q1, qd1, self.ctl.packed_state

    def jacobian_radius(
        self, t: float, q: np.ndarray, qd: np.ndarray, c: np.ndarray, rbf_alpha=None, step_scale: float = 1.0
    ) -> float:
        nd = q.size
        idx = np.flatnonzero(self.active)
        z0 = np.concatenate([q, qd, c[idx]])
        m = z0.size

        def f(z: np.ndarray) -> np.ndarray:
            cc = c.copy()
            cc[idx] = z[2 * nd :]
            q1, qd1, c1 = self.map(t, z[:nd], z[nd : 2 * nd], cc)
            return np.concatenate([q1, qd1, c1[idx]])

        J = np.empty((m, m))
        for i in range(m):
            h = step_scale * _FD_RELATIVE * max(1.0, abs(z0[i]))
            zp, zm = z0.copy(), z0.copy()
            zp[i] += h
            zm[i] -= h
            J[:, i] = (f(zp) - f(zm)) / (2 * h)
        if self.nW:
            if rbf_alpha is None:  # the activations at this point, from the controller itself
                self.map(t, q, qd, c)
                rbf_alpha = self.ctl.rbf_activations
            J = _reduce_weights(J, 2 * nd, self.nW, np.asarray(rbf_alpha))
        return float(np.max(np.abs(np.linalg.eigvals(J))))


def _reduce_weights(J: np.ndarray, n_plant: int, nW: int, alpha: np.ndarray) -> np.ndarray:
    """Restrict J to the plant states + the 3 weight directions W = a f^T (a = alpha / |alpha|):
    weight changes orthogonal to the activations leave f_hat unchanged and only add eigenvalues
    exactly 1 (neutral directions of the weight law), which say nothing about the loop."""
    a = alpha / max(np.linalg.norm(alpha), 1e-300)
    nodes = nW // 3
    m = J.shape[0]
    basis = np.zeros((m, m - nW + 3))
    basis[:n_plant, :n_plant] = np.eye(n_plant)
    for j in range(3):
        col = np.zeros(nW)
        col[j::3] = a[:nodes]
        basis[n_plant : n_plant + nW, n_plant + j] = col
    rest = m - n_plant - nW
    basis[n_plant + nW :, n_plant + 3 :] = np.eye(rest)
    return np.linalg.pinv(basis) @ J @ basis


def stability_check(
    plant_params: PlantParams,
    controller_config,
    q0: np.ndarray,
    qd0: np.ndarray,
    period: float,
    dt: float,
    duration: float,
    integrator: str = "rk4",
    saturation=(math.inf, math.inf, math.inf),
    points: int = 24,
    stop_when_unstable: bool = False,
    desired=None,
    t_settle: float = 4.0,
) -> StabilityCheck:
    """Spectral radius of the linearized one-period closed-loop map at `points` times of the run
    (plant `plant_params`, the controller built from `controller_config` with its own update rule).
    The run stops early if the loop diverges, or with `stop_when_unstable` at the first point
    whose radius reaches 1 (the verdict is then known); the points reached are kept. With
    `desired` (a DesiredTrajectory) the run's max |th - th_d| after `t_settle` is recorded too."""
    loop = SampledLoop(plant_params, controller_config, period, dt, integrator, saturation)
    samples = int(round(duration / period))
    check_at = set(np.unique(np.linspace(1, samples - 1, points).round().astype(int)).tolist())
    q, qd = np.asarray(q0, float).copy(), np.asarray(qd0, float).copy()
    loop.ctl.reset()
    c = loop.ctl.packed_state
    times, radius, resolution = [], [], []
    diverged_at = None
    late = math.nan  # stays NaN unless a sample at or after t_settle is checked: never a false 0
    for k in range(samples):
        t = k * period
        if desired is not None and t >= t_settle:
            error = float(np.max(np.abs(q[:3] - desired.evaluate(t)[0])))
            late = error if math.isnan(late) else max(late, error)
        if k in check_at:
            radius.append(loop.jacobian_radius(t, q, qd, c))
            times.append(t)
            # Near 1 the verdict may turn on finite-difference noise (periods of 1e-5 s put the
            # radius at 1 - 3e-7): estimate it from a second Jacobian at ten times the step.
            noise = 0.0
            if abs(1.0 - radius[-1]) < _RESOLUTION_NEEDED:
                noise = abs(radius[-1] - loop.jacobian_radius(t, q, qd, c, step_scale=10.0))
            resolution.append(noise)
            if stop_when_unstable and (radius[-1] >= 1.0 or abs(1.0 - radius[-1]) <= _RESOLUTION_FACTOR * noise):
                break
        try:
            q, qd, c = loop.map(t, q, qd, c)
        except (RuntimeError, ValueError):
            diverged_at = t
            break
        if not (np.all(np.isfinite(q)) and np.abs(q).max() < 1e3 and np.abs(qd).max() < 1e6):
            diverged_at = t
            break
    if diverged_at is not None or len(times) < len(check_at):
        late = math.nan  # the run did not reach its end: no late figure
    return StabilityCheck(np.asarray(times), np.asarray(radius), period, diverged_at, late, np.asarray(resolution))


# ---------------------------------------------------------------------------------------------
# From a scenario: the design the flight schemes run, with its automatic choices checked


@dataclasses.dataclass
class FlightDesign:
    """What `flexspace design` produces: the gains, the choices made, and the check."""

    design: ObserverLqrDesign
    bandwidth: float  # [rad/s]
    observer_gain: float
    prediction: str
    check: StabilityCheck | None
    tried: list[str]  # one line per candidate tried, in order
    modal: float = 1e8  # the modal LQR weight used ([flight].modal or a candidate)

    def to_dict(self) -> dict:
        d = {
            "period": self.design.period,
            "bandwidth_rad_s": self.bandwidth,
            "modal_weight": self.modal,
            "observer_gain": self.observer_gain,
            "prediction": self.prediction,
            "design_model": self.design.model,
            "schedule_theta1": self.design.schedule_theta1.tolist(),
            "schedule_theta2": self.design.schedule_theta2.tolist(),
            "design_radius_max": float(self.design.design_radius.max()),
            "candidates_tried": self.tried,
        }
        if self.check is not None:
            d |= {
                "check_max_radius": self.check.max_radius,
                "check_times": self.check.times.tolist(),
                "check_radius": self.check.radius.tolist(),
            }
        return d


class FlightDesignError(ValueError):
    """No candidate design passed the sampled-data stability check. ``tried`` holds one line per
    candidate, ``radii`` its largest spectral radius (NaN where the design itself failed)."""

    def __init__(self, message: str, tried: list[str] | None = None, radii: list[float] | None = None) -> None:
        super().__init__(message)
        self.tried, self.radii = list(tried or []), list(radii or [])

    def __reduce__(self):  # pickled whole (design cache, process pools): the candidates too
        return type(self), (str(self), self.tried, self.radii)

    def summary(self, best: int = 3) -> str:
        """The refusal in a few lines: how many candidates, the closest ones (smallest radii)."""
        head = str(self).split("; tried: ", 1)[0]
        ranked = sorted(
            (r, line) for r, line in zip(self.radii, self.tried) if r == r
        )  # NaN: the design failed, no radius
        lines = [f"{head}: {len(self.tried)} candidates tried"]
        if ranked:
            lines.append(f"closest to stable (of {len(ranked)} with a radius):")
            lines += [f"  {line}" for _, line in ranked[:best]]
        failed = len(self.tried) - len(ranked)
        if failed:
            lines.append(f"{failed} candidates could not be designed at all")
        return "\n".join(lines)


def weights_for(bandwidth: float, settings, modal: float | None = None) -> ObserverLqrWeights:
    """LQR weights for an integral-error bandwidth (rad/s) and the scenario's [flight] factors
    (`modal` replaces [flight].modal when given)."""
    from .config import ConfigError

    r = 1e-6
    try:
        weights = ObserverLqrWeights(
            integral=bandwidth**6 * r,
            error=settings.error_factor * bandwidth**4 * r,
            modal=(settings.modal if modal is None else modal) * r,
            rate=settings.rate_factor * bandwidth**2 * r,
            modal_rate=settings.modal_rate * r,
            control=r,
        )
    except OverflowError:
        weights = None
    if weights is None or not all(math.isfinite(v) for v in dataclasses.astuple(weights)):
        raise ConfigError(
            f"[flight] bandwidth = {bandwidth:g} rad/s with error_factor = {settings.error_factor:g}, rate_factor = "
            f"{settings.rate_factor:g}, modal = {settings.modal:g}, modal_rate = {settings.modal_rate:g}: the LQR "
            "weights (bandwidth^6 ...) overflow double precision"
        )
    return weights


def candidate_settings(period: float, bandwidth, observer_gain, modal: float) -> list[tuple[float, float, float]]:
    """(bandwidth, observer gain, modal weight) candidates in order of preference. The bandwidth
    scales as T^-0.4 from 100 rad/s at 1 ms. Measured on the paper's arm: 100 rad/s with gain 1
    holds n = 2 and 4 at 1 ms and 50-65 rad/s n = 2 at 4 ms; n = 6 at 1 ms needs a faster loop
    (200-300 rad/s), a slower observer (0.2) and 100 times the modal weight, which in turn costs
    n = 2 torque (140 N m) and tracking: hence a list, not one rule, with the check as arbiter."""
    base = 100.0 * (1e-3 / period) ** 0.4
    bws = [float(bandwidth)] if bandwidth != "auto" else [base, 1.5 * base, 0.6 * base, 3.0 * base, 2.0 * base]
    gains = [float(observer_gain)] if observer_gain != "auto" else [1.0, 0.3, 0.2, 0.1]
    modals = [modal, 100.0 * modal] if bandwidth == "auto" or observer_gain == "auto" else [modal]
    return [(b, g, m) for m in modals for g in gains for b in bws]


def trajectory_range(scenario, samples: int = 2001) -> tuple[np.ndarray, np.ndarray]:
    """Min and max of th over the desired trajectory and the initial state."""
    from .specs import core_trajectory, initial_state

    traj = core_trajectory(scenario.trajectory)
    ts = np.linspace(0.0, scenario.simulation.duration, samples)
    th = traj.sample(ts)[0]
    q0 = initial_state(scenario)[0][:3]
    return np.minimum(th.min(axis=0), q0), np.maximum(th.max(axis=0), q0)


def design_for_scenario(
    scenario, check: bool = True, controller_config_for=None, workers: int | None = None
) -> FlightDesign:
    """Design the flight structure for the scenario's control period from its nominal model and,
    with `check`, keep the first candidate whose sampled closed loop on the nominal plant has a
    spectral radius below 1 at every checked point. Raises FlightDesignError naming the radii.

    ``workers`` (default flexspace.parallel.default_workers(): 1 in the library) check that many
    candidates at once, in order: the design, the candidates tried and the refusal are those of
    one after the other (the candidates checked past the one kept are dropped);
    ``controller_config_for`` must then pickle (flexspace.specs.FlightConfigFor does)."""
    from . import parallel

    candidates = candidate_settings(scenario.simulation.control_period, *_candidate_axes(scenario))
    tried: list[str] = []
    radii: list[float] = []  # per candidate tried: the check's largest radius (NaN: no design)
    if not check or controller_config_for is None:
        for candidate in candidates:  # the first candidate that can be designed
            line, radius, result = _candidate(scenario, False, None, candidate)
            if result is not None:
                result.tried = tried
                return result
            tried.append(line)
            radii.append(radius)
        candidates = []  # none could be designed: refused below
    workers = parallel.default_workers() if workers is None else parallel.worker_count(workers)
    goal = scenario.status.tracking_error / 10.0  # accept the first stable candidate this good
    best: FlightDesign | None = None
    evaluate = functools.partial(_candidate, scenario, True, controller_config_for)
    # The first candidate here: often the one kept, and it fills the linearization cache that
    # the workers then inherit.
    chunks = [candidates[:1]] + [candidates[i : i + workers] for i in range(1, len(candidates), workers)]
    chunks = [c for c in chunks if c]
    for chunk in chunks:
        for line, radius, result in parallel.run_ordered(evaluate, chunk, workers if len(chunk) > 1 else 1):
            tried.append(line)
            radii.append(radius)
            if result is None or result.check is None:
                continue
            result.tried = tried
            if best is None or result.check.late_error < best.check.late_error:
                best = result
            if result.check.late_error <= goal or math.isnan(result.check.late_error):  # NaN: nothing to rank by
                return result
    if best is not None:  # stable, though none reached the goal: the most accurate one
        best.tried = tried
        return best
    period = scenario.simulation.control_period
    raise FlightDesignError(
        f"no flight design for control_period = {period:g} s and the model's n_modes = {scenario.n_model} passed the "
        "sampled-data stability check (spectral radius < 1 along the run); tried: " + "; ".join(tried),
        tried,
        radii,
    )


def _candidate_axes(scenario) -> tuple:
    fl = scenario.flight
    return fl.bandwidth, fl.observer_gain, fl.modal


def _candidate(scenario, check: bool, controller_config_for, candidate) -> tuple[str, float, FlightDesign | None]:
    """(the line for `tried`, the check's largest radius or NaN, the design with its check when
    it passed, else None) of one (bandwidth, observer gain, modal weight) candidate."""
    from .specs import core_trajectory
    from .specs import model_initial_state as initial_state

    bandwidth, gain, modal = candidate
    sim, fl = scenario.simulation, scenario.flight
    period, dt = sim.control_period, sim.dt
    lo, hi = trajectory_range(scenario)
    t1, t2 = schedule_axes(lo, hi, nodes=fl.schedule_nodes)
    q0, qd0 = initial_state(scenario)
    head = f"bandwidth {bandwidth:.4g} rad/s, observer gain {gain:g}, modal {modal:g}"
    try:
        design = design_observer_lqr(
            scenario.nominal_params,
            period,
            dt,
            t1,
            t2,
            th0=float(q0[0]),
            weights=weights_for(bandwidth, fl, modal),
            model=fl.design_model,
            integrator=sim.integrator,
        )
    except ValueError as exc:
        return f"{head}: {exc}", math.nan, None
    result = FlightDesign(design, bandwidth, gain, fl.prediction, None, [], modal)
    if not check:
        return head, math.nan, result
    chk = stability_check(
        scenario.nominal_params,
        controller_config_for(result),
        q0,
        qd0,
        period,
        dt,
        sim.duration,
        integrator=sim.integrator,
        saturation=sim.torque_saturation,
        points=fl.check_points,
        stop_when_unstable=True,
        desired=core_trajectory(scenario.trajectory),
        t_settle=scenario.status.t_settle,
    )
    verdict = (
        f"max radius {chk.max_radius:.6f}, late error on the nominal plant "
        + (f"{chk.late_error:.3g} rad" if math.isfinite(chk.late_error) else "n/a (the run ends before t_settle)")
        if chk.stable
        else chk.summary().split(": ", 1)[1]
    )
    radius = chk.max_radius if chk.diverged_at is None else math.inf
    if chk.stable:
        result.check = chk
        return f"{head}: {verdict}", radius, result
    return f"{head}: {verdict}", radius, None


def check_scenario(scenario, controller_config, plant_params=None) -> StabilityCheck:
    """The stability check of a controller config on the scenario's sampled loop (the nominal
    plant by default), with the scenario's period, step, integrator, saturation and points."""
    from .specs import initial_state
    from .step_choice import resolve_step

    scenario = resolve_step(scenario)[0]
    s = scenario.simulation
    plant_params = plant_params or scenario.nominal_params
    nd = 3 + plant_params.n_modes  # the initial state as this plant has it (the model's: fewer modes)
    return stability_check(
        plant_params,
        controller_config,
        *(x[:nd] for x in initial_state(scenario)),
        s.control_period,
        s.dt,
        s.duration,
        integrator=s.integrator,
        saturation=s.torque_saturation,
        points=scenario.flight.check_points,
    )


# ---------------------------------------------------------------------------------------------
# `flexspace design`


DESIGNED_SCHEMES = ("observer_lqr", "hybrid_observer_lqr")


def design_scenario(scenario):
    """The scenario as a flight design target: a flight scheme in sampled mode. Another scheme
    is refused rather than replaced: a controller file of another structure than the one asked
    for would be silently wrong."""
    from .config import ConfigError

    if scenario.controller.scheme not in DESIGNED_SCHEMES:
        raise ConfigError(
            f"[controller].scheme = {scenario.controller.scheme!r}: flexspace design designs the sampled-data "
            f"flight structures only ({', '.join(DESIGNED_SCHEMES)}); set one, e.g. "
            '--set controller.scheme="observer_lqr"'
        )
    if scenario.simulation.mode != "sampled":
        scenario = scenario.replace("simulation", mode="sampled")
    return scenario


def write_design(scenario, document: dict, out, check_plant: bool = True) -> tuple[object, Path]:
    """Design the flight controller of `scenario`, write DIR/scenario.toml (the scenario as
    designed), DIR/controller.cfg (the flight controller file), DIR/design.json and
    DIR/stability.png. Returns (spec, controller file). Raises FlightDesignError on refusal."""
    import json

    from .flight_config import write_controller_config
    from .outputs import write_text_atomic
    from .overrides import dumps_toml
    from .specs import controller_spec, core_controller_config
    from .step_choice import resolve_step

    out = Path(out)
    spec = controller_spec(scenario)  # before the folder exists: a refusal leaves none behind
    out.mkdir(parents=True, exist_ok=True)
    f = spec.flight
    resolved, dt_rule = resolve_step(scenario)
    doc = dict(document)
    doc["controller"] = dict(doc.get("controller", {}), scheme=scenario.controller.scheme)
    doc["simulation"] = dict(
        doc.get("simulation", {}),
        mode="sampled",
        control_period=scenario.simulation.control_period,
        dt=scenario.simulation.dt,
    )
    doc["flight"] = dict(doc.get("flight", {}), bandwidth=f.bandwidth, observer_gain=f.observer_gain, modal=f.modal)
    doc["description"] = (
        f"The flight design for T = {f.design.period:g} s, n_modes = {scenario.plant.n_modes}, written by "
        f"`flexspace design` from scenario {scenario.name!r}."
    )
    header = (
        f"Scenario as designed by `flexspace design` for T = {f.design.period:g} s, n = {scenario.n_model}:\n"
        f"bandwidth {f.bandwidth:.4g} rad/s, observer gain {f.observer_gain:g}, modal weight {f.modal:g}, "
        f"stability check max spectral radius {f.check.max_radius:.6f}."
    )
    write_text_atomic(out / "scenario.toml", dumps_toml(doc, header))
    cfg_path = out / "controller.cfg"
    comment = (
        f"flight design for control period T = {f.design.period:g} s, n_modes = {scenario.n_model}, "
        f"scenario {scenario.name!r}\nsampled-data stability check: {f.check.summary()}"
    )
    write_controller_config(core_controller_config(spec), cfg_path, trajectory=spec.trajectory, comment=comment)
    record = f.to_dict() | {
        "plant_dt": resolved.simulation.dt,
        "plant_dt_rule": dt_rule,
        "radii_meaning": {
            "design_radius_max": "spectral radius of the design model's closed loop A - B K, the largest over the "
            "gain schedule's nodes (each node's linear design on its own)",
            "check_max_radius": "spectral radius of the linearized sampled closed loop along the run on the "
            "nominal plant (the stability check: scheduled gains, observer, held torque, nonlinear dynamics)",
        },
    }
    write_text_atomic(out / "design.json", json.dumps(record, indent=1))
    _radius_figure(f.check, out / "stability.png")
    return spec, cfg_path


def _radius_figure(check: StabilityCheck, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .outputs import save_figure

    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.plot(check.times, check.radius, "o-", ms=3, label="spectral radius of the one-period map")
    ax.axhline(1.0, color="r", lw=1, ls="--", label="1 (stability limit)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("spectral radius [-]")
    ax.set_title(f"Sampled closed loop linearized along the run, T = {check.period * 1e3:g} ms")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
