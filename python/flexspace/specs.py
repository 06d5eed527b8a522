"""From a validated Scenario to the numbers a controller needs: the RBF layout, P, the LQR gain.

``controller_spec(scenario)`` returns a plain ``ControllerSpec`` (NumPy arrays only). Both the C++
closed loop (``to_core``) and the NumPy reference (``reference_control``) consume it, so they
run exactly the same design.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _core
from .config import RBF_INPUT_GROUPS, SENSOR_FIELDS, Scenario, TrajectoryConfig
from .design import HybridDesign, hybrid_lqr, lyapunov_matrix
from .params import PlantParams
from .plant import Plant


def feature_slices(n_modes: int) -> dict[str, slice]:
    """Where each input group sits in the RBF feature vector X = (th, th', th'', eta, eta', e_r, e_r')
    (e_r = th - reference, the tracking error the weight law drives to zero)."""
    n = n_modes
    return {
        "theta": slice(0, 3),
        "theta_rate": slice(3, 6),
        "theta_acc": slice(6, 9),
        "eta": slice(9, 9 + n),
        "eta_rate": slice(9 + n, 9 + 2 * n),
        "error": slice(9 + 2 * n, 12 + 2 * n),
        "error_rate": slice(12 + 2 * n, 15 + 2 * n),
    }


@dataclasses.dataclass
class RbfSpec:
    input_indices: np.ndarray  # (m_in,) indices into X
    input_offset: np.ndarray  # (m_in,)
    input_scale: np.ndarray  # (m_in,)
    centres: np.ndarray  # (nodes, m_in) scaled units
    widths: np.ndarray  # (nodes,)
    gamma: float
    P: np.ndarray  # (6, 6)
    bound: str = "none"
    max_weight_norm: float = 0.0
    sigma: float = 0.0

    @property
    def n_nodes(self) -> int:
        return self.centres.shape[0]


@dataclasses.dataclass
class ControllerSpec:
    n_modes: int
    nominal_params: PlantParams
    mass_scale: float
    bias_scale: float
    trajectory: TrajectoryConfig
    kp: np.ndarray
    kv: np.ndarray
    use_rbf: bool
    rbf: RbfSpec
    hybrid_enabled: bool
    a: np.ndarray
    b: np.ndarray
    K_F: np.ndarray  # (3, 2n+6); zeros when hybrid is off
    hybrid_design: HybridDesign | None
    # gain schedule: axes and (len(theta1), len(theta2), 3, 2n+6) gains; empty when off
    schedule_theta1: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    schedule_theta2: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    schedule_gains: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0, 3, 0)))
    # Flight structures (observer_lqr): the design, or None for the paper's structure.
    flight: object | None = None  # flexspace.flight.FlightDesign
    start_blend: float = 0.0  # [s]
    rbf_normalized: bool = False  # the normalized weight update of the flight RBF scheme
    sampled_check: object | None = None  # flexspace.flight.StabilityCheck of a sampled RBF design

    @property
    def structure(self) -> str:
        return "paper" if self.flight is None else "observer_lqr"


def rbf_spec(scenario: Scenario) -> RbfSpec:
    s = scenario.rbf
    slices = feature_slices(scenario.n_model)
    idx, scale = [], []
    for group in s.inputs:
        sl = slices[group]
        idx.extend(range(sl.start, sl.stop))
        scale.extend([float(s.scale.get(group, 1.0))] * (sl.stop - sl.start))
    m_in = len(idx)
    lo, hi = s.centre_range
    if s.centres == "line":
        centres = np.repeat(np.linspace(lo, hi, s.nodes)[:, None], m_in, axis=1)
    elif s.centres == "random":
        centres = np.random.default_rng(s.seed).uniform(lo, hi, size=(s.nodes, m_in))
    else:
        centres = np.asarray(s.explicit_centres, dtype=float)
        if centres.shape != (s.nodes, m_in):
            raise ValueError(
                f"[rbf].centre_values must be {s.nodes} rows of {m_in} numbers (one per selected input), got {centres.shape}"
            )
    kp, kv = scenario.controller.kp, scenario.controller.kv
    Q = np.diag(s.Q) if isinstance(s.Q, tuple) else s.Q * np.eye(6)
    return RbfSpec(
        input_indices=np.asarray(idx, dtype=int),
        input_offset=np.zeros(m_in),
        input_scale=np.asarray(scale),
        centres=centres,
        widths=np.full(s.nodes, s.width),
        gamma=s.gamma,
        P=lyapunov_matrix(kp, kv, Q),
        bound=s.bound,
        max_weight_norm=s.max_weight_norm,
        sigma=s.sigma,
    )


def initial_state(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    i = scenario.initial
    n = scenario.plant.n_modes
    q0 = np.concatenate([i.theta, i.eta or np.zeros(n)])
    qd0 = np.concatenate([i.theta_rate, i.eta_rate or np.zeros(n)])
    return q0.astype(float), qd0.astype(float)


def model_initial_state(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The initial state as the controller's model has it: the rigid part and its first modes."""
    q0, qd0 = initial_state(scenario)
    nd = 3 + scenario.n_model
    return q0[:nd], qd0[:nd]


def design_plant_params(scenario: Scenario, params: PlantParams | None = None) -> PlantParams:
    """`params` (default: the plant) cut to the controller's model's modes: what a design that
    reads the plant's own flexible blocks ([lqr].flexible_blocks = "plant") can know of them."""
    params = params or scenario.plant
    n = scenario.n_model
    if params.n_modes == n:
        return params
    return params.replace(n_modes=n, damping_ratio=tuple(params.damping_ratio[:n]))


def gain_schedule(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One LQR per (th1, th2) node of [lqr].schedule_theta1/2, at th0(0) and eta = 0, at rest."""
    lqr = scenario.lqr
    t1, t2 = np.asarray(lqr.schedule_theta1, float), np.asarray(lqr.schedule_theta2, float)
    q0 = model_initial_state(scenario)[0]
    gains = []
    for a in t1:
        row = []
        for b in t2:
            q = np.zeros_like(q0)
            q[0], q[1], q[2] = q0[0], a, b
            row.append(
                hybrid_design(dataclasses.replace(scenario, lqr=dataclasses.replace(lqr, design_point=tuple(q)))).K_F
            )
        gains.append(row)
    return t1, t2, np.asarray(gains)


def hybrid_design(scenario: Scenario) -> HybridDesign:
    """The LQR of the hybrid trajectory at the scenario's design point (docs/conventions.md, E5)."""
    lqr = scenario.lqr
    params = design_plant_params(scenario) if lqr.flexible_blocks == "plant" else scenario.nominal_params
    plant = Plant(params)
    q_design = (
        model_initial_state(scenario)[0] if lqr.design_point == "initial" else np.asarray(lqr.design_point, float)
    )
    D = plant.mass_matrix(q_design)
    nz = 2 * plant.n_dof
    q_w = np.diag(lqr.q) if isinstance(lqr.q, tuple) else lqr.q * np.eye(nz)
    r_w = np.diag(lqr.r) if isinstance(lqr.r, tuple) else lqr.r * np.eye(3)
    # At rest C_ff = 0 (velocity products vanish); structural damping, if any, stays.
    return hybrid_lqr(D, plant.stiffness, plant.damping, lqr.a, lqr.b, q_w, r_w, q_design=q_design)


def controller_spec(scenario: Scenario, check: bool = True) -> ControllerSpec:
    """The design of the scenario's scheme. For the flight schemes this designs the observer-LQR
    for [simulation].control_period and, with `check`, verifies it by the sampled-data stability
    check (flexspace.flight.FlightDesignError when no candidate passes). Taken from the design
    cache (flexspace.design_cache) when it is switched on and holds this scenario's design."""
    if scenario.simulation.dt == "auto":  # a design needs the plant step it will be run with
        from .step_choice import resolve_step

        scenario = resolve_step(scenario)[0]
    from . import design_cache
    from .flight import FlightDesignError

    # The whole resolved scenario is the key (its name and description cannot reach a design).
    inputs = {"scenario": dataclasses.replace(scenario, name="", description=""), "check": check}
    return design_cache.cached(
        "flexspace.specs.controller_spec",
        inputs,
        lambda: _design(scenario, check),
        keep_errors=(FlightDesignError,),
    )


def _design(scenario: Scenario, check: bool) -> ControllerSpec:
    scheme = scenario.controller.scheme
    use_rbf = scheme in ("rbf", "hybrid", "rbf_normalized")
    hybrid = scheme in ("hybrid", "hybrid_without_rbf", "hybrid_observer_lqr")
    n = scenario.n_model
    if scheme == "rbf_normalized":
        # PD gains from the rate: wn a tenth of the sampling frequency, critically damped.
        wn = 2.0 * math.pi / scenario.simulation.control_period / 10.0
        scenario = scenario.replace("controller", kp=(wn**2,) * 3, kv=(2.0 * wn,) * 3)
    design = hybrid_design(scenario) if hybrid else None
    spec = _paper_spec(scenario, use_rbf, hybrid, n, design)
    spec.rbf_normalized = scheme == "rbf_normalized"
    if spec.rbf_normalized and check:
        from .flight import check_scenario

        spec.sampled_check = check_scenario(scenario, core_controller_config(spec), scenario.nominal_params)
    if scheme in ("observer_lqr", "hybrid_observer_lqr"):
        from .flight import design_for_scenario

        spec.flight = design_for_scenario(scenario, check=check, controller_config_for=FlightConfigFor(spec))
    return spec


@dataclasses.dataclass
class FlightConfigFor:
    """The C++ controller config of ``spec`` with a flight design in it: what the flight design's
    check runs (a class, not a closure, so that candidates can be checked in worker processes)."""

    spec: ControllerSpec

    def __call__(self, flight_design):
        return core_controller_config(dataclasses.replace(self.spec, flight=flight_design))


def _paper_spec(scenario: Scenario, use_rbf: bool, hybrid: bool, n: int, design) -> ControllerSpec:
    return ControllerSpec(
        n_modes=n,
        nominal_params=scenario.nominal_params,
        mass_scale=scenario.nominal.mass_scale,
        bias_scale=scenario.nominal.bias_scale,
        trajectory=scenario.trajectory,
        kp=np.asarray(scenario.controller.kp),
        kv=np.asarray(scenario.controller.kv),
        use_rbf=use_rbf,
        rbf=rbf_spec(scenario),
        hybrid_enabled=hybrid,
        a=np.asarray(scenario.lqr.a),
        b=np.asarray(scenario.lqr.b),
        K_F=design.K_F if design is not None else np.zeros((3, 2 * (3 + n))),
        hybrid_design=design,
        **(
            dict(zip(("schedule_theta1", "schedule_theta2", "schedule_gains"), gain_schedule(scenario)))
            if hybrid and scenario.lqr.schedule_theta1
            else {}
        ),
        start_blend=scenario.controller.start_blend,
    )


# ---------------------------------------------------------------------------------------------
# To the C++ core


def core_trajectory(t: TrajectoryConfig):
    T = _core.DesiredTrajectory
    if t.kind == "paper":
        return T.paper()
    if t.kind == "sinusoid":
        return T.sinusoid(np.array(t.offset), np.array(t.amplitude), np.array(t.angular_frequency), np.array(t.phase))
    if t.kind == "constant":
        return T.constant(np.array(t.position))
    if t.kind == "quintic":
        return T.quintic(np.array(t.start), np.array(t.goal), float(t.t_start), float(t.duration))
    return T.table(
        np.array(t.time), np.array(t.table_position), np.array(t.table_velocity), np.array(t.table_acceleration)
    )


def core_controller_config(spec: ControllerSpec):
    c = _core.ControllerConfig()
    nominal = _core.NominalModelConfig()
    nominal.params = spec.nominal_params.to_cpp()
    nominal.mass_scale = spec.mass_scale
    nominal.bias_scale = spec.bias_scale
    c.nominal = nominal
    c.trajectory = core_trajectory(spec.trajectory)
    c.kp = spec.kp
    c.kv = spec.kv
    c.use_rbf = spec.use_rbf
    r = _core.RbfConfig()
    r.n_nodes = spec.rbf.n_nodes
    r.input_indices = [int(i) for i in spec.rbf.input_indices]
    r.input_offset = spec.rbf.input_offset
    r.input_scale = spec.rbf.input_scale
    r.centres = spec.rbf.centres
    r.widths = spec.rbf.widths
    r.gamma = spec.rbf.gamma
    r.P = spec.rbf.P
    r.bound = spec.rbf.bound
    r.max_weight_norm = spec.rbf.max_weight_norm
    r.sigma = spec.rbf.sigma
    r.normalized_update = spec.rbf_normalized
    c.rbf = r
    h = _core.HybridConfig()
    h.enabled = spec.hybrid_enabled
    h.a = spec.a
    h.b = spec.b
    h.K_F = spec.K_F
    if spec.schedule_gains.size:
        h.set_gain_schedule(spec.schedule_theta1, spec.schedule_theta2, np.ascontiguousarray(spec.schedule_gains))
    c.hybrid = h
    c.start_blend_time = float(spec.start_blend)
    if spec.flight is not None:
        f = spec.flight
        c.structure = "observer_lqr"
        o = _core.ObserverLqrConfig()
        o.period = f.design.period
        o.observer_gain = f.observer_gain
        o.prediction = f.prediction
        d = f.design
        if d.schedule_theta1.size > 1 or d.schedule_theta2.size > 1:
            o.set_gain_schedule(d.schedule_theta1, d.schedule_theta2, np.ascontiguousarray(d.gains))
        else:
            o.set_gain(np.ascontiguousarray(d.gains[0, 0]))
        c.observer_lqr = o
    return c


def core_simulation_config(scenario: Scenario):
    if scenario.simulation.dt == "auto":
        from .step_choice import resolve_step  # imports Plant; only needed for an "auto" step

        scenario = resolve_step(scenario)[0]
    s = scenario.simulation
    c = _core.SimulationConfig()
    c.duration = s.duration
    c.dt = s.dt
    c.integrator = s.integrator
    c.rho_inf = s.rho_inf
    c.mode = s.mode
    c.control_period = s.control_period
    c.acceleration_source = s.acceleration_source
    c.record_every = s.record_every
    c.torque_saturation = np.array(s.torque_saturation)
    c.max_abs_state = s.max_abs_state
    c.max_abs_torque = s.max_abs_torque if math.isfinite(s.max_abs_torque) else float("inf")
    c.max_energy = s.max_energy
    for k in SENSOR_FIELDS:
        setattr(c, k, getattr(s, k))
    c.noise_seed = s.noise_seed
    c.sensors = core_sensor_config(scenario.sensors)
    a = scenario.actuators
    actuators = _core.ActuatorConfig()
    for k in ("torque_limit", "torque_rate_limit", "bandwidth", "delay"):
        setattr(actuators, k, np.array(getattr(a, k), dtype=float))
    c.actuators = actuators
    return c


def core_sensor_config(sensors) -> _core.SensorConfig:
    """The C++ SensorConfig of a [sensors] section (flexspace.config.SensorSettings)."""
    c = _core.SensorConfig()
    for k in ("encoder_quantum", "angle_noise_std", "rate_noise_std"):
        setattr(c, k, np.array(getattr(sensors, k), dtype=float))
    c.rate_source = sensors.rate_source
    c.strain_gauges = [float(x) for x in sensors.strain_gauges]
    c.strain_noise_std = sensors.strain_noise_std
    c.tip_accelerometer = sensors.tip_accelerometer
    c.tip_acceleration_noise_std = sensors.tip_acceleration_noise_std
    c.modal_oracle = sensors.modal == "oracle"
    c.seed = sensors.seed
    return c


__all__ = [
    "RBF_INPUT_GROUPS",
    "ControllerSpec",
    "RbfSpec",
    "controller_spec",
    "core_controller_config",
    "core_sensor_config",
    "core_simulation_config",
    "core_trajectory",
    "feature_slices",
    "hybrid_design",
    "initial_state",
    "model_initial_state",
    "rbf_spec",
]


def with_modes_and_step(scenario: Scenario, n: int) -> Scenario:
    """``scenario.with_modes(n)`` with the plant step (and, in continuous mode, the control period)
    chosen for the new modes by the rule of ``dt = "auto"`` (flexspace.step_choice); the LQR is
    redesigned for the larger z by the run."""
    from .step_choice import resolve_step

    return resolve_step(scenario.with_modes(n).replace("simulation", dt="auto"))[0]
