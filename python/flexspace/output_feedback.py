"""Output-feedback flight control: a steady-state Kalman filter on the sampled model, an integral
LQR on torque and the model's inverse dynamics as feed-forward (C++ ``output_feedback.hpp``).

What the controller is given per sample is a :class:`Measurement` (encoders, rates, strain-gauge
curvatures), never the plant's state. The design works on the controller's *model* (its own
number of modes and parameters), linearized at rest at one workspace point:

    M z'' + C z' + K z = S (u + d) + g,      z = q - (r, 0),  u = tau - tau_ff

and discretized exactly under the zero-order hold of one control period T
(``z_{k+1} = Ad z_k + Bd (p_k + d_k) + Bf g_k``, with z stacked with z'). The torque computed at
t_k acts on [t_{k+1}, t_{k+2}) (one period in flight): p_k is the torque deviation acting now, the
one the controller itself commanded one sample earlier after its own clipping. d is a random-walk
input disturbance (what the model gets wrong), g the flexible rows of the inverse dynamics of the
reference (known, fed to the prediction).

Per sample k the C++ step does (x = (z, d), the filter's state):

    x_k|k   = x_k|k-1 + L (y_k - Cy x_k|k-1)           y = (th - r, th' - r', u''(x_j))
    u_k     = -K (xi_k, z_k|k, p_k) - d_k|k              (the delay is in the LQR's model)
    tau_k   = clip(tau_ff(t_k + 3T/2) + u_k),  p_{k+1} = tau_k - tau_ff
    xi_{k+1} = xi_k + T (th_k - r_k)                     (frozen on a joint whose torque clipped)
    x_{k+1|k} = Af x_k|k + Bp p_k + Bg g_k

Nothing here inverts D_req: the feedback acts on torque, and the inverse dynamics of the model at
the reference only add the torque the reference needs.

:func:`check_closed_loop` puts the C++ step's own update rule (its Jacobian, by differences through
the binding) in one period of the sampled loop with the *plant* (all its modes, its parameters), the
sensors of all those modes and the torque in flight: its spectral radius says whether the unmodelled
modes stay bounded.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
import scipy.linalg

from .params import PlantParams
from .plant import Plant


@dataclasses.dataclass(frozen=True)
class OutputFeedbackWeights:
    """LQR and filter tuning. Per joint i the weights are (J_i w^k)^2 with J_i the model's joint
    inertia at the design point: a bandwidth w [rad/s] means the same on every joint whatever its
    inertia. The integral, angle and rate weights are w^3, w^2 and w^1 terms; modal weights are on
    eta [m] and eta' [m/s] per N m of torque."""

    bandwidth: float = 45.0  # [rad/s]
    integral: float = 10.0  # factor on (J w^3)^2
    rate: float = 1.0  # factor on (J w)^2
    modal: float = 1e6
    # 3e4 rather than 1e3, measured on the arm as built (model n = 2 with 0.25 kg, plant n = 6,
    # 1 ms): late eta_1 vibration 1.2-1.6e-5 m over noise seeds 0, 1, 2, 7 instead of 2.8-4.1e-5,
    # and a worst late error over the payload corners of 3.4e-4 rad instead of 4.6e-4.
    modal_rate: float = 3e4
    in_flight: float = 0.0  # on the torque in flight [1/(N m)^2]
    # On the change of the command from one sample to the next, (u_k - p_k)^2, relative to the
    # control weight: rolls the loop's gain off above the bandwidth, where the unmodelled modes are.
    torque_step: float = 0.0
    # Kalman process noise, per period: disturbance random walk [N m], model accelerations
    disturbance: float = 0.05  # [N m] per sqrt(period)
    acceleration: float = 0.1  # [rad/s^2 or m/s^2] white, on every coordinate's acceleration
    # Measurement noise the filter assumes, as factors on the sensors' own: above 1 the filter
    # trusts a channel less than its noise alone would say (the channel also carries the
    # unmodelled modes, which the model cannot predict).
    angle_trust: float = 1.0
    rate_trust: float = 1.0
    gauge_trust: float = 1.0


@dataclasses.dataclass(frozen=True)
class SensorSet:
    """What the filter is designed for: noise std of each channel (the encoder quantum q counts
    as q / sqrt(12)). Units: rad, rad/s, m from joint 2, 1/m."""

    encoder_quantum: float = 6e-6
    encoder_noise: float = 0.0
    rate_noise: float = 1e-4
    gauges: tuple[float, ...] = (0.05, 0.35, 0.65)
    gauge_noise: float = 2e-4

    def angle_std(self) -> float:
        return math.hypot(self.encoder_quantum / math.sqrt(12.0), self.encoder_noise)


def _params_rotors(params: PlantParams) -> tuple[tuple[float, float], tuple[float, float]]:
    return tuple(params.rotor_inertia), tuple(params.gear_ratio)


def linear_model(params: PlantParams, q0: np.ndarray):
    """(M, K, C) of the arm linearized at rest at q0 (eta = 0): mass, stiffness and damping over q."""
    plant = Plant(params)
    nd = plant.n_dof
    q0 = np.asarray(q0, float)
    M = plant.mass_matrix(q0)
    K = np.zeros((nd, nd))
    C = np.zeros((nd, nd))
    K[3:, 3:] = plant.stiffness
    C[3:, 3:] = plant.damping
    return M, K, C


def zoh(M: np.ndarray, K: np.ndarray, C: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold map of M z'' + C z' + K z = f over T: (Ad, Bgen), s = (z, z')."""
    nd = M.shape[0]
    Minv = np.linalg.inv(M)
    Ac = np.zeros((2 * nd, 2 * nd))
    Ac[:nd, nd:] = np.eye(nd)
    Ac[nd:, :nd] = -Minv @ K
    Ac[nd:, nd:] = -Minv @ C
    Bc = np.vstack([np.zeros((nd, nd)), Minv])
    E = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((nd, 3 * nd))]]) * T)
    return E[: 2 * nd, : 2 * nd], E[: 2 * nd, 2 * nd :]


def curvature_rows(params: PlantParams, gauges: Sequence[float]) -> np.ndarray:
    """(g, n) phi_i''(x_j): the curvature u''(x_j) = sum_i phi_i''(x_j) eta_i at each gauge."""
    from . import _core
    from .params import _SHAPES

    x = np.asarray(gauges, float)
    out = np.zeros((x.size, params.n_modes))
    for i in range(params.n_modes):
        out[:, i] = _core.shape_function(_SHAPES[params.shapes], i + 1, params.l2, x, 2)
    return out


def measurement_matrix(params: PlantParams, gauges: Sequence[float]) -> np.ndarray:
    """Cy of y = (th, th', u''(x_j)) over s = (q, q')."""
    n = params.n_modes
    nd = 3 + n
    G = len(gauges)
    Cy = np.zeros((6 + G, 2 * nd))
    Cy[:3, :3] = np.eye(3)
    Cy[3:6, nd : nd + 3] = np.eye(3)
    if G:
        Cy[6:, 3:nd] = curvature_rows(params, gauges)
    return Cy


@dataclasses.dataclass
class OutputFeedbackDesign:
    period: float
    n_modes: int
    q_design: np.ndarray  # the linearization point (th0, th1, th2) [rad]
    Ad: np.ndarray  # (2nd, 2nd)
    Bd: np.ndarray  # (2nd, 3): torque
    Bf: np.ndarray  # (2nd, n): flexible generalized force
    Cy: np.ndarray  # (6 + G, 2nd)
    L: np.ndarray  # (2nd + 3, 6 + G) Kalman gain (filter form) on x = (z, d)
    K: np.ndarray  # (3, 3 + 2nd + 3) LQR on (xi, z, p)
    gauges: tuple[float, ...]
    design_radius: float  # spectral radius of the design model's closed loop (model = plant)


def design_output_feedback(
    params: PlantParams,
    period: float,
    q_design: Sequence[float],
    sensors: SensorSet | None = None,
    weights: OutputFeedbackWeights | None = None,
) -> OutputFeedbackDesign:
    """The filter and the LQR on the model `params` linearized at rest at q_design."""
    sensors = sensors or SensorSet()
    w = weights or OutputFeedbackWeights()
    if not (period > 0 and math.isfinite(period)):
        raise ValueError(f"period = {period!r} must be positive and finite")
    n = params.n_modes
    nd = 3 + n
    q0 = np.zeros(nd)
    q0[:3] = q_design
    M, K, C = linear_model(params, q0)
    Ad, Bgen = zoh(M, K, C, period)
    Bd, Bf = Bgen[:, :3], Bgen[:, 3:]
    Cy = measurement_matrix(params, sensors.gauges)
    ny = Cy.shape[0]
    ns = 2 * nd

    # Kalman filter on x = (z, d); the torque in flight is known (the controller commanded it).
    Af = np.block([[Ad, Bd], [np.zeros((3, ns)), np.eye(3)]])
    Cf = np.hstack([Cy, np.zeros((ny, 3))])
    Qw = np.zeros((ns + 3, ns + 3))
    Ga = Bgen @ M  # an acceleration a held over T enters as Bgen M a
    Qw[:ns, :ns] = (w.acceleration**2) * Ga @ Ga.T
    Qw[ns:, ns:] = (w.disturbance**2) * np.eye(3)
    Rv = np.diag(
        np.concatenate(
            [
                np.full(3, (w.angle_trust * sensors.angle_std()) ** 2),
                np.full(3, (w.rate_trust * sensors.rate_noise) ** 2),
                np.full(len(sensors.gauges), (w.gauge_trust * sensors.gauge_noise) ** 2),
            ]
        )
    )
    P = scipy.linalg.solve_discrete_are(Af.T, Cf.T, Qw, Rv)
    L = P @ Cf.T @ np.linalg.inv(Cf @ P @ Cf.T + Rv)

    # Integral LQR with the torque in flight: s = (xi, z, p), u the torque deviation commanded now.
    m = 3 + ns + 3
    As = np.zeros((m, m))
    As[:3, :3] = np.eye(3)
    As[:3, 3:6] = period * np.eye(3)
    As[3 : 3 + ns, 3 : 3 + ns] = Ad
    As[3 : 3 + ns, 3 + ns :] = Bd
    Bs = np.zeros((m, 3))
    Bs[3 + ns :, :] = np.eye(3)
    J = np.diag(M)[:3]
    bw = w.bandwidth
    q = np.concatenate(
        [
            w.integral * (J * bw**3) ** 2,
            (J * bw**2) ** 2,
            np.full(n, w.modal),
            w.rate * (J * bw) ** 2,
            np.full(n, w.modal_rate),
            np.full(3, w.in_flight),
        ]
    )
    Q = np.diag(q) * period
    R = np.eye(3) * period
    if w.torque_step > 0.0:
        # (u - p)^T W (u - p): W on p p, on u u, and -W across them
        W = w.torque_step * period * np.eye(3)
        Q[3 + ns :, 3 + ns :] += W
        S = np.zeros((m, 3))
        S[3 + ns :, :] = -W
        R = R + W
        Ps = scipy.linalg.solve_discrete_are(As, Bs, Q, R, s=S)
        Kl = np.linalg.solve(R + Bs.T @ Ps @ Bs, Bs.T @ Ps @ As + S.T)
    else:
        Ps = scipy.linalg.solve_discrete_are(As, Bs, Q, R)
        Kl = np.linalg.solve(R + Bs.T @ Ps @ Bs, Bs.T @ Ps @ As)
    radius = float(np.max(np.abs(np.linalg.eigvals(As - Bs @ Kl))))
    return OutputFeedbackDesign(
        period, n, np.asarray(q_design, float), Ad, Bd, Bf, Cy, L, Kl, tuple(sensors.gauges), radius
    )


# ---------------------------------------------------------------------------------------------
# The linear closed loop of one period: plant (all its modes) + sensors + delay + controller


def controller_linear_map(d: OutputFeedbackDesign):
    """The controller's update as matrices (the Python twin of the C++ rule, for the design's own
    checks before a C++ controller exists): state c = (xi, x_pred (z, d), p); inputs y (deviation);
    output u (torque deviation commanded now). c+ = Ac c + By y, u = Cu c + Du y."""
    ns = d.Ad.shape[0]
    nx = ns + 3
    ny = d.Cy.shape[0]
    Cf = np.hstack([d.Cy, np.zeros((ny, 3))])
    Af = np.block([[d.Ad, d.Bd], [np.zeros((3, ns)), np.eye(3)]])
    Bp = np.vstack([d.Bd, np.zeros((3, 3))])
    nc = 3 + nx + 3
    # x_f = (I - L Cf) x_pred + L y
    Xf_c = np.zeros((nx, nc))
    Xf_c[:, 3 : 3 + nx] = np.eye(nx) - d.L @ Cf
    Xf_y = d.L
    Kxi, Kz, Kp = d.K[:, :3], d.K[:, 3 : 3 + ns], d.K[:, 3 + ns :]
    sel_z = np.hstack([np.eye(ns), np.zeros((ns, 3))])
    sel_d = np.hstack([np.zeros((3, ns)), np.eye(3)])
    Cu = -Kxi @ np.hstack([np.eye(3), np.zeros((3, nc - 3))]) - (Kz @ sel_z + sel_d) @ Xf_c
    Cu[:, 3 + nx :] -= Kp
    Du = -(Kz @ sel_z + sel_d) @ Xf_y
    Ac = np.zeros((nc, nc))
    By = np.zeros((nc, ny))
    Ac[:3, :3] = np.eye(3)
    By[:3, :3] = d.period * np.eye(3)  # xi += T (th - r), the measured angle error
    Ac[3 : 3 + nx] = Af @ Xf_c
    Ac[3 : 3 + nx, 3 + nx :] += Bp
    By[3 : 3 + nx] = Af @ Xf_y
    Ac[3 + nx :] = Cu
    By[3 + nx :] = Du
    return Ac, By, Cu, Du


def closed_loop_radius(
    plant_params: PlantParams,
    q0: Sequence[float],
    period: float,
    Ac: np.ndarray,
    By: np.ndarray,
    Cu: np.ndarray,
    Du: np.ndarray,
    gauges: Sequence[float],
    return_eigs: bool = False,
):
    """Spectral radius of one period of plant + sensors + torque in flight + controller, linearized
    at rest at q0 on the plant (its own modes and parameters). The controller's p is its own record
    of the torque in flight; the plant's is a separate state (equal when nothing clips)."""
    n = plant_params.n_modes
    nd = 3 + n
    qq = np.zeros(nd)
    qq[:3] = q0
    M, K, C = linear_model(plant_params, qq)
    Ad, Bgen = zoh(M, K, C, period)
    Bd = Bgen[:, :3]
    Cy = measurement_matrix(plant_params, gauges)
    ns = 2 * nd
    nc = Ac.shape[0]
    # state: (s plant, tau in flight, c controller)
    m = ns + 3 + nc
    A = np.zeros((m, m))
    A[:ns, :ns] = Ad
    A[:ns, ns : ns + 3] = Bd
    A[ns : ns + 3, :ns] = Du @ Cy
    A[ns : ns + 3, ns + 3 :] = Cu
    A[ns + 3 :, :ns] = By @ Cy
    A[ns + 3 :, ns + 3 :] = Ac
    eig = np.linalg.eigvals(A)
    r = float(np.max(np.abs(eig)))
    return (r, eig) if return_eigs else r


# ---------------------------------------------------------------------------------------------
# The nonlinear sampled loop: plant (all its modes), sensors, actuator, torque in flight


@dataclasses.dataclass(frozen=True)
class Actuators:
    torque_limit: tuple[float, float, float] = (30.0, 30.0, 30.0)  # [N m]
    torque_rate_limit: tuple[float, float, float] = (1e4, 1e4, 1e4)  # [N m/s]
    delay_periods: int = 1  # whole control periods from the sample to the torque acting


def bench_figures(rec: dict, t_settle: float = 4.0, t_late: float = 7.0) -> dict:
    """Late max |e| per joint, eta_1 vibration (max |eta_1 - its 0.1 s moving average| after t_late),
    peak |tau| and the fraction of samples at a limit."""
    from .simulation import compute_metrics

    m = compute_metrics(rec, t_settle=t_settle, t_late=t_late)
    tau = rec["tau"]
    at_limit = np.any(np.abs(tau) >= rec["limit"] * (1 - 1e-9), axis=1) if tau.size else np.zeros(0, bool)
    return {
        "late_error": m["tracking_error_after"],
        "vibration_eta1": float(m["vibration_late"][0]),
        "peak_torque": float(np.max(np.abs(tau))) if tau.size else math.nan,
        "saturated_fraction": float(np.mean(at_limit)) if tau.size else math.nan,
        "status": rec["status"],
        "t_end": m["t_end"],
    }


def controller_config(
    design: OutputFeedbackDesign,
    model_params: PlantParams,
    trajectory=None,
    actuators: Actuators | None = None,
    region: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
    start_blend: float = 0.0,
    check=None,
):
    """The C++ ControllerConfig (structure output_feedback) of a design on `model_params`."""
    from . import _core

    c = _core.ControllerConfig()
    nominal = _core.NominalModelConfig()
    nominal.params = model_params.to_cpp()
    nominal.mass_scale = 1.0
    nominal.bias_scale = 1.0
    c.nominal = nominal
    if trajectory is not None:
        c.trajectory = trajectory
    c.structure = "output_feedback"
    c.start_blend_time = float(start_blend)
    o = _core.OutputFeedbackConfig()
    o.period = design.period
    o.gauges = list(design.gauges)
    o.Ad = np.ascontiguousarray(design.Ad)
    o.Bd = np.ascontiguousarray(design.Bd)
    o.Bf = np.ascontiguousarray(design.Bf)
    o.L = np.ascontiguousarray(design.L)
    o.K = np.ascontiguousarray(design.K)
    if actuators is not None:
        o.torque_limit = np.asarray(actuators.torque_limit, float)
        o.torque_rate_limit = np.asarray(actuators.torque_rate_limit, float)
    o.region = tuple(float(x) for x in region)
    o.design_point = (float(design.q_design[1]), float(design.q_design[2]))
    if check is not None:
        o.check = check
    c.output_feedback = o
    return c


def cpp_linear_map(config):
    """The C++ step's own update rule as matrices, by differences through the binding about the
    rest state on a zero reference (there the feed-forward is zero and the step is linear):
    c = (xi, x_pred, p), c+ = Ac c + By y, u = Cu c + Du y, y = (th, th', curvatures)."""
    from . import _core

    n = config.nominal.params.n_modes
    G = len(config.output_feedback.gauges)
    T = config.output_feedback.period
    # The step is linear away from its limits: probe it without them, with unit steps.
    o = config.output_feedback
    limits = (o.torque_limit.copy(), o.torque_rate_limit.copy())
    o.torque_limit = np.full(3, np.inf)
    o.torque_rate_limit = np.full(3, np.inf)
    config.output_feedback = o
    try:
        probe = _core.Controller(config, n)
    finally:
        o.torque_limit, o.torque_rate_limit = limits
        config.output_feedback = o
    size = probe.packed_state.size
    ns = 2 * (3 + n)
    nx = ns + 3
    base = size - (nx + 3 + n)  # the output-feedback part follows the shared states
    xi = 6  # packed: e_h, e_h', then xi (this structure has no RBF weights)
    index = np.concatenate([np.arange(xi, xi + 3), np.arange(base, base + nx + 3)])
    samples_at = base - 4  # the counter, then the safety layer's t_first, t_next, monitor
    zero = np.zeros(3)
    ref = (zero, zero, zero)
    ny = 6 + G

    def step(c: np.ndarray, y: np.ndarray):
        s = np.zeros(size)
        s[samples_at] = 1.0
        s[index] = c
        probe.packed_state = s
        tau = probe.step_sensors(0.0, y[:3], y[3:6], y[6:], T, ref)
        return probe.packed_state[index], np.asarray(tau)

    nc = index.size
    h = 1.0
    c0, u0 = step(np.zeros(nc), np.zeros(ny))
    Ac, Cu = np.zeros((nc, nc)), np.zeros((3, nc))
    By, Du = np.zeros((nc, ny)), np.zeros((3, ny))
    for j in range(nc):
        e = np.zeros(nc)
        e[j] = h
        c1, u1 = step(e, np.zeros(ny))
        Ac[:, j], Cu[:, j] = (c1 - c0) / h, (u1 - u0) / h
    for j in range(ny):
        e = np.zeros(ny)
        e[j] = h
        c1, u1 = step(np.zeros(nc), e)
        By[:, j], Du[:, j] = (c1 - c0) / h, (u1 - u0) / h
    return Ac, By, Cu, Du


# ---------------------------------------------------------------------------------------------
# The design tool's check: the truth model, the uncertainty set, the workspace region


class OutputFeedbackRefused(ValueError):
    """The design does not hold on the plant it was checked against; the message names the cause."""


@dataclasses.dataclass(frozen=True)
class UncertaintySet:
    """The plants a design must hold on besides the nominal one: every corner of m1, EI, rho each
    scaled by 1 +- `relative`, crossed with the ends of the tip-mass range [kg]."""

    relative: float = 0.1
    # [kg] The payload the arm may carry. design_and_check designs on the middle of this range (a
    # design on the empty arm does not hold 0.5 kg: radius 1.005 at a corner, late error up to
    # 3e-2 rad) and checks both ends; (0, 0) is the empty arm alone.
    tip_mass: tuple[float, float] = (0.0, 0.5)

    def design_tip_mass(self) -> float:
        """[kg] The payload a design for this set is made on: the middle of the range."""
        return 0.5 * (float(self.tip_mass[0]) + float(self.tip_mass[1]))

    def corners(self, plant: PlantParams) -> list[tuple[str, PlantParams]]:
        import itertools

        masses = sorted(set(self.tip_mass))
        out = []
        for signs in itertools.product((-1, 1), repeat=3):
            f = [1.0 + s * self.relative for s in signs]
            for mt in masses:
                changes = {"m1": plant.m1 * f[0], "EI": plant.EI * f[1], "rho": plant.rho * f[2]}
                label = f"m1 x{f[0]:g}, EI x{f[1]:g}, rho x{f[2]:g}"
                changes["tip_mass"] = float(mt)
                label += f", tip mass {mt:g} kg"
                out.append((label, plant.replace(**changes)))
        return out


@dataclasses.dataclass
class OutputFeedbackCheck:
    plant_n_modes: int
    cases: int
    points: list[tuple[float, float, float]]
    worst_radius: float
    worst_case: str
    worst_point: tuple[float, float, float]
    worst_frequency: float  # [rad/s] of the eigenvalue of largest modulus
    radii: dict[str, float]  # per case, worst over the points
    late_errors: dict[str, float] = dataclasses.field(default_factory=dict)  # [rad] nonlinear runs

    @property
    def worst_late_error(self) -> float:
        return max(self.late_errors.values()) if self.late_errors else math.nan


def region_points(region: Sequence[float], th0: float = 0.0) -> list[tuple[float, float, float]]:
    """The corners and the centre of the region (th1_min, th1_max, th2_min, th2_max)."""
    a, b, c, d = region
    pts = [(0.5 * (a + b), 0.5 * (c + d))] + [(x, y) for x in (a, b) for y in (c, d)]
    return [(th0, x, y) for x, y in pts]


def check_closed_loop(
    config,
    plant: PlantParams,
    region: Sequence[float],
    uncertainty: UncertaintySet | None = None,
    th0: float = 0.0,
) -> OutputFeedbackCheck:
    """Spectral radius of the one-period loop with the C++ step's own update rule (its matrices
    by differences through the binding), the plant's modes and sensors and the torque in flight,
    at the region's corners and centre, on the nominal plant and every corner of the set."""
    Ac, By, Cu, Du = cpp_linear_map(config)
    gauges = list(config.output_feedback.gauges)
    T = config.output_feedback.period
    cases = [("nominal plant", plant)] + (uncertainty.corners(plant) if uncertainty else [])
    pts = region_points(region, th0)
    worst = (-1.0, "", pts[0], 0.0)
    radii = {}
    for label, p in cases:
        r_case = 0.0
        for q in pts:
            r, eig = closed_loop_radius(p, q, T, Ac, By, Cu, Du, gauges, return_eigs=True)
            r_case = max(r_case, r)
            if r > worst[0]:
                k = int(np.argmax(np.abs(eig)))
                worst = (r, label, q, float(abs(np.angle(eig[k])) / T))
        radii[label] = r_case
    return OutputFeedbackCheck(plant.n_modes, len(cases), pts, worst[0], worst[1], worst[2], worst[3], radii)


def refusal_cause(plant: PlantParams, chk: OutputFeedbackCheck) -> str:
    """One line naming why the loop does not hold: what of the plant as built makes it so."""
    J, N = _params_rotors(plant)
    where = f"radius {chk.worst_radius:.4g} at {chk.worst_frequency:.4g} rad/s ({chk.worst_case})"
    if J[1] * N[1] ** 2 == 0.0:
        return f"joint-2 rotor inertia 0 kg m^2: the unmodelled modes are unstable at {where}"
    zeta = tuple(plant.damping_ratio) or (0.0,)
    if min(zeta) == 0.0:
        return f"modal damping 0: the plant's modes are unstable at {where}"
    return f"the sampled closed loop on the plant is unstable at {where}"


def bench_simulation(
    sensors: SensorSet,
    actuators: Actuators,
    period: float,
    dt: float,
    duration: float,
    integrator: str = "rk4",
    seed: int = 0,
):
    """The C++ sampled closed loop's settings for these sensors and drives (one-period delay)."""
    from . import _core

    sim = _core.SimulationConfig()
    sim.duration, sim.dt, sim.integrator = duration, dt, integrator
    sim.mode = "sampled"
    sim.control_period = period
    sim.record_every = max(1, round(period / dt))
    s = _core.SensorConfig()
    s.encoder_quantum = np.full(3, sensors.encoder_quantum)
    s.angle_noise_std = np.full(3, sensors.encoder_noise)
    s.rate_source = "gyro"
    s.rate_noise_std = np.full(3, sensors.rate_noise)
    s.strain_gauges = list(sensors.gauges)
    s.strain_noise_std = sensors.gauge_noise
    s.modal_oracle = False
    s.seed = seed
    sim.sensors = s
    a = _core.ActuatorConfig()
    a.torque_limit = np.asarray(actuators.torque_limit, float)
    a.torque_rate_limit = np.asarray(actuators.torque_rate_limit, float)
    a.delay = np.full(3, actuators.delay_periods * period)
    sim.actuators = a
    return sim


def run_bench(plant_params: PlantParams, config, q0, qd0, sim) -> dict:
    """One nonlinear run of the C++ sampled loop (plant, sensors, drives, this controller)."""
    from . import _core

    loop = _core.ClosedLoop(plant_params.to_cpp(), config, sim)
    rec = loop.run(np.asarray(q0, float), np.asarray(qd0, float))
    rec["status"] = rec["status"] or "ok"
    rec["limit"] = np.asarray(sim.actuators.torque_limit, float)
    return rec


def workspace_region(trajectory, duration: float, q0, margin: float = 0.1, samples: int = 2001) -> tuple:
    """(th1_min, th1_max, th2_min, th2_max) covering the trajectory and the initial state, +- margin."""
    ts = np.linspace(0.0, duration, samples)
    th = trajectory.sample(ts)[0]
    q0 = np.asarray(q0, float)[:3]
    lo, hi = np.minimum(th.min(axis=0), q0) - margin, np.maximum(th.max(axis=0), q0) + margin
    return (float(lo[1]), float(hi[1]), float(lo[2]), float(hi[2]))


@dataclasses.dataclass
class FlightOutputFeedback:
    """What the design tool produces: the design, the controller config and what it was checked on."""

    design: OutputFeedbackDesign
    config: object  # _core.ControllerConfig
    check: OutputFeedbackCheck
    region: tuple
    runs: dict  # case label -> bench_figures of its nonlinear run


def design_and_check(
    model: PlantParams,
    plant: PlantParams,
    period: float,
    trajectory,
    q0,
    qd0,
    sensors: SensorSet | None = None,
    actuators: Actuators | None = None,
    uncertainty: UncertaintySet | None = UncertaintySet(),
    weights: OutputFeedbackWeights | None = None,
    duration: float = 8.0,
    dt: float | None = None,
    integrator: str = "rk4",
    start_blend: float = 2.0,
    late_error_limit: float = 1e-3,
    nonlinear: bool = True,
    seed: int = 0,
    design_tip_mass: float | None = None,
) -> FlightOutputFeedback:
    """Design on `model`, check on `plant` (all its modes) and on the corners of `uncertainty`:
    the one-period loop's spectral radius over the workspace region, then the nonlinear run on
    each. Raises OutputFeedbackRefused naming the cause when any of them does not hold.

    The design is made on `model` carrying `design_tip_mass` [kg] (default: the middle of the
    set's tip-mass range when it has one, else the model's own); the file's nominal model, and so
    the feed-forward, carry it too."""
    from . import _core

    sensors = sensors or SensorSet()
    actuators = actuators or Actuators()
    if design_tip_mass is None and uncertainty is not None and uncertainty.tip_mass[1] > uncertainty.tip_mass[0]:
        design_tip_mass = uncertainty.design_tip_mass()
    if design_tip_mass is not None:
        if not (math.isfinite(design_tip_mass) and design_tip_mass >= 0.0):
            raise ValueError(f"design_tip_mass = {design_tip_mass!r} must be a finite mass >= 0 kg")
        model = model.replace(tip_mass=float(design_tip_mass))
    region = workspace_region(trajectory, duration, q0)
    centre = (float(np.asarray(q0, float)[0]), 0.5 * (region[0] + region[1]), 0.5 * (region[2] + region[3]))
    try:
        design = design_output_feedback(model, period, centre, sensors, weights)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise OutputFeedbackRefused(f"the filter or the LQR of the model has no stabilizing solution ({exc})") from None
    cfg = controller_config(design, model, trajectory, actuators, region, start_blend)
    chk = check_closed_loop(cfg, plant, region, uncertainty, th0=centre[0])
    if not chk.worst_radius < 1.0:
        raise OutputFeedbackRefused(refusal_cause(plant, chk))
    runs = {}
    if nonlinear:
        if dt is None:
            dt = period / 4
        sim = bench_simulation(sensors, actuators, period, dt, duration, integrator, seed)
        cases = [("nominal plant", plant)] + (uncertainty.corners(plant) if uncertainty else [])
        for label, p in cases:
            q = np.zeros(3 + p.n_modes)
            qd = np.zeros(3 + p.n_modes)
            q[:3], qd[:3] = np.asarray(q0, float)[:3], np.asarray(qd0, float)[:3]
            fig = bench_figures(run_bench(p, cfg, q, qd, sim))
            runs[label] = fig
            chk.late_errors[label] = float(np.max(fig["late_error"]))
            if fig["status"] != "ok" or not chk.late_errors[label] <= late_error_limit:
                raise OutputFeedbackRefused(
                    f"the nonlinear run on the {label} ends {fig['status']} with a late error of "
                    f"{chk.late_errors[label]:.3g} rad (limit {late_error_limit:g} rad)"
                )
    rec = _core.OutputFeedbackCheckRecord()
    rec.plant_n_modes = plant.n_modes
    rec.cases = chk.cases
    rec.worst_radius = chk.worst_radius
    rec.worst_late_error = chk.worst_late_error if runs else math.nan
    rec.delay = actuators.delay_periods * period
    if uncertainty is not None:
        rec.relative_uncertainty = uncertainty.relative
        rec.tip_mass_min, rec.tip_mass_max = (float(x) for x in uncertainty.tip_mass)
    o = cfg.output_feedback
    o.check = rec
    cfg.output_feedback = o
    return FlightOutputFeedback(design, cfg, chk, region, runs)
