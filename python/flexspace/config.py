"""Scenario configuration: TOML files -> validated dataclasses.

A scenario names the plant, the controller's nominal model, the desired trajectory, the initial
state, the controller and its gains, the RBF network, the LQR design of the hybrid trajectory and
the simulation settings. Unknown keys, wrong types and bad values raise ``ConfigError`` naming
the key (``[rbf].width = -1 ...``). See ``docs/controllers.md`` for every key.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

from . import _core
from .params import PlantParams

PAPER_SCHEMES = ("computed_torque", "rbf", "hybrid", "hybrid_without_rbf")
# Sampled-data flight structures (docs/flight.md): disturbance observer + discrete integral LQR,
# alone or under the paper's hybrid trajectory; the paper's RBF with a normalized weight update at
# the sampling instants and PD gains set from the rate.
FLIGHT_SCHEMES = ("observer_lqr", "hybrid_observer_lqr", "rbf_normalized")
SCHEMES = PAPER_SCHEMES + FLIGHT_SCHEMES
INTEGRATORS = ("rk4", "semi_implicit_euler", "generalized_alpha")
# The RBF network's inputs: the states (the default set, the paper's) and the tracking errors
# e_r = th - reference and their rates (the x of the weight law), the error-driven input set.
RBF_STATE_INPUTS = ("theta", "theta_rate", "theta_acc", "eta", "eta_rate")
RBF_ERROR_INPUTS = ("error", "error_rate")
RBF_INPUT_GROUPS = RBF_STATE_INPUTS + RBF_ERROR_INPUTS
# [simulation] keys of the sensor model (all >= 0, 0 = off)
SENSOR_FIELDS = (
    "noise_angle_std",
    "noise_rate_std",
    "noise_modal_std",
    "noise_modal_rate_std",
    "quantization_angle",
    "quantization_rate",
)


SECTIONS = (
    "plant",
    "nominal",
    "trajectory",
    "initial",
    "controller",
    "rbf",
    "lqr",
    "simulation",
    "flight",
    "status",
    "model",
    "sensors",
    "actuators",
)


class ConfigError(ValueError):
    """A scenario file or mapping is invalid; the message names the key and the value."""


def _check_keys(table: Mapping[str, Any], allowed: set[str], where: str) -> None:
    if not isinstance(table, Mapping):
        raise ConfigError(f"[{where}] must be a table, got {type(table).__name__}")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(f"unknown key(s) in [{where}]: {', '.join(unknown)} (allowed: {', '.join(sorted(allowed))})")


def _table(where: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"[{where}] must be a table, got {value!r}")
    return dict(value)


def _number(
    where: str, key: str, value: Any, *, positive: bool = False, nonneg: bool = False, allow_inf: bool = False
) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"[{where}].{key} = {value!r} must be a number")
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise ConfigError(f"[{where}].{key} = {value!r} must be finite")
    if positive and not v > 0:
        raise ConfigError(f"[{where}].{key} = {value!r} must be positive")
    if nonneg and v < 0:
        raise ConfigError(f"[{where}].{key} = {value!r} must be >= 0")
    return v


def _vector(
    where: str, key: str, value: Any, size: int | None = 3, *, positive: bool = False, allow_inf: bool = False
) -> tuple[float, ...]:
    if isinstance(value, (int, float)) and not isinstance(value, bool) and size is not None:
        value = [value] * size
    if not isinstance(value, (list, tuple)):
        raise ConfigError(f"[{where}].{key} = {value!r} must be a number or a list")
    if size is not None and len(value) != size:
        raise ConfigError(f"[{where}].{key} = {value!r} must have {size} entries, got {len(value)}")
    return tuple(_number(where, f"{key}[{i}]", v, positive=positive, allow_inf=allow_inf) for i, v in enumerate(value))


def _choice(where: str, key: str, value: Any, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ConfigError(f"[{where}].{key} = {value!r} is not one of {', '.join(choices)}")
    return value


@dataclasses.dataclass(frozen=True)
class NominalConfig:
    """The controller's model: D0 = mass_scale * D_req(params), C0 = bias_scale * C_req(params)."""

    mass_scale: float = 0.9
    bias_scale: float = 0.9
    params: Mapping[str, Any] = dataclasses.field(default_factory=dict)  # overrides of the plant's


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """What the controller is designed on and knows: the plant's fields with these replaced
    (``n_modes`` too: the plant may have more modes than the model, never fewer). The paper
    schemes' [nominal] scales and params apply on top of it."""

    params: Mapping[str, Any] = dataclasses.field(default_factory=dict)  # overrides of the plant's


RATE_SOURCES = ("gyro", "encoder_difference")
MODAL_SENSING = ("oracle", "none")


@dataclasses.dataclass(frozen=True)
class SensorSettings:
    """What the controller is given at its samples (sampled mode; docs/flight.md, "The test
    bench"). Per axis (th0, th1, th2) where three numbers are given; every noise is seeded."""

    encoder_quantum: tuple[float, ...] = (0.0, 0.0, 0.0)  # [rad] angle resolution, 0 = exact
    angle_noise_std: tuple[float, ...] = (0.0, 0.0, 0.0)  # [rad] added before the quantisation
    rate_source: str = "gyro"  # gyro | encoder_difference
    rate_noise_std: tuple[float, ...] = (0.0, 0.0, 0.0)  # [rad/s] gyro noise
    strain_gauges: tuple[float, ...] = ()  # [m from joint 2] stations on the flexible link
    strain_noise_std: float = 0.0  # [1/m] on the measured curvature
    tip_accelerometer: bool = False
    tip_acceleration_noise_std: float = 0.0  # [m/s^2]
    modal: str = "oracle"  # oracle: the plant's eta, eta' handed over (idealised); none: not measured
    seed: int = 1

    @property
    def ideal(self) -> bool:
        """The controller gets the plant's state as it is (what runs did before sensors existed)."""
        return self == SensorSettings()


@dataclasses.dataclass(frozen=True)
class ActuatorSettings:
    """The joint drives between the command and the plant (sampled mode), per axis."""

    torque_limit: tuple[float, ...] = (math.inf, math.inf, math.inf)  # [N m]
    torque_rate_limit: tuple[float, ...] = (math.inf, math.inf, math.inf)  # [N m/s]
    bandwidth: tuple[float, ...] = (math.inf, math.inf, math.inf)  # [rad/s] first-order lag, inf = none
    delay: tuple[float, ...] = (0.0, 0.0, 0.0)  # [s] sample to torque, a multiple of the plant step

    @property
    def pass_through(self) -> bool:
        return self == ActuatorSettings()


@dataclasses.dataclass(frozen=True)
class TrajectoryConfig:
    kind: str = "paper"  # paper | sinusoid | constant | quintic | table
    offset: tuple[float, ...] = (0.0, 0.0, 0.0)
    amplitude: tuple[float, ...] = (0.0, 0.0, 0.0)
    angular_frequency: tuple[float, ...] = (0.0, 0.0, 0.0)
    phase: tuple[float, ...] = (0.0, 0.0, 0.0)
    position: tuple[float, ...] = (0.0, 0.0, 0.0)
    start: tuple[float, ...] = (0.0, 0.0, 0.0)
    goal: tuple[float, ...] = (0.0, 0.0, 0.0)
    t_start: float = 0.0
    duration: float = 1.0
    time: tuple[float, ...] = ()
    table_position: tuple[tuple[float, ...], ...] = ()
    table_velocity: tuple[tuple[float, ...], ...] = ()
    table_acceleration: tuple[tuple[float, ...], ...] = ()


@dataclasses.dataclass(frozen=True)
class InitialConfig:
    theta: tuple[float, ...] = (0.1, 1.5, -0.5)
    theta_rate: tuple[float, ...] = (0.0, 0.0, 0.0)
    eta: tuple[float, ...] = ()  # empty = zeros
    eta_rate: tuple[float, ...] = ()


@dataclasses.dataclass(frozen=True)
class ControllerSettings:
    scheme: str = "hybrid"
    kp: tuple[float, ...] = (1.0, 1.0, 1.0)
    kv: tuple[float, ...] = (3.0, 3.0, 3.0)
    # Smooth start [s]: in sampled mode the reference begins at the first measured state and
    # blends into th_d over this time (quintic); 0 = off. The metrics still use the true th_d.
    start_blend: float = 0.0


@dataclasses.dataclass(frozen=True)
class FlightSettings:
    """Design of the flight structures (schemes observer_lqr, hybrid_observer_lqr) for
    [simulation].control_period. LQR weights per unit time on x = (xi, e, eta, e', eta') and u:
    integral bandwidth^6, error error_factor bandwidth^4, rate rate_factor bandwidth^2, modal,
    modal_rate, all relative to the weight 1 on the commanded acceleration u."""

    bandwidth: float | str = "auto"  # [rad/s]; auto: chosen for the period and checked
    error_factor: float = 50.0
    rate_factor: float = 50.0
    modal: float = 1e8  # on eta [1/m^2 relative]
    modal_rate: float = 1e4  # on eta' [s^2/m^2 relative]
    observer_gain: float | str = "auto"  # L in (0, 1]; auto: 1, or smaller where the check needs it
    prediction: str = "commanded"  # what the observer compares the measured acceleration with
    design_model: str = "exact"  # exact held-torque one-step map, or "acceleration" (th'' = u)
    schedule_nodes: int = 7  # grid nodes per joint axis over the trajectory's range
    check_points: int = 24  # points of the run where the stability check linearizes


@dataclasses.dataclass(frozen=True)
class StatusLimits:
    """What counts as a run that did what it was for (see flexspace.status)."""

    tracking_error: float = 0.05  # [rad] max |e| after t_settle on any joint
    t_settle: float = 4.0  # [s]
    torque: float = 1e3  # [N m] peak |tau| on any axis
    tip_deflection: float = 0.5  # [m] peak |u(l2)| of the flexible link


@dataclasses.dataclass(frozen=True)
class RbfSettings:
    """Gaussian RBF network. Centres: "line" puts c_j = linspace(centre_range) in every scaled
    input (the usual choice in RBF-compensation papers); "random" draws them uniformly in
    centre_range with `seed`; "explicit" takes `centres` (nodes x inputs, scaled units)."""

    nodes: int = 7
    inputs: tuple[str, ...] = RBF_STATE_INPUTS
    scale: Mapping[str, float] = dataclasses.field(default_factory=dict)  # per group, default 1
    centres: str = "line"
    centre_range: tuple[float, float] = (-1.0, 1.0)
    explicit_centres: tuple[tuple[float, ...], ...] = ()
    seed: int = 0
    width: float = 3.0
    gamma: float = 20.0
    Q: float | tuple[float, ...] = 50.0
    bound: str = "none"
    max_weight_norm: float = 0.0
    sigma: float = 0.0


@dataclasses.dataclass(frozen=True)
class LqrSettings:
    a: tuple[float, ...] = (1.0, 1.0, 1.0)
    b: tuple[float, ...] = (50.0, 50.0, 50.0)
    q: float | tuple[float, ...] = 1.0  # scalar -> q I, list -> diagonal of length 2n+6
    r: float | tuple[float, ...] = 1.0
    design_point: str | tuple[float, ...] = "initial"  # "initial" (q(0) at rest) or explicit q
    flexible_blocks: str = "plant"  # nominal flexible blocks: "plant" or "nominal" parameters
    # Gain schedule over the joint angles (both empty: one design at design_point). Each grid
    # node (th1_i, th2_j) gets its own LQR at (th0(0), th1_i, th2_j, eta = 0) at rest.
    schedule_theta1: tuple[float, ...] = ()
    schedule_theta2: tuple[float, ...] = ()


@dataclasses.dataclass(frozen=True)
class SimulationSettings:
    duration: float = 8.0
    # [s] or "auto" (the default): chosen for the plant by step_choice.choose_step (docs/model.md,
    # section 9), so that it follows the number of modes and the stiffness
    dt: float | str = "auto"
    integrator: str = "rk4"
    rho_inf: float = 1.0  # generalized_alpha only: spectral radius at infinite frequency, in [0, 1]
    mode: str = "continuous"
    control_period: float = 1e-3
    acceleration_source: str = "previous"
    record_every: int = 1
    torque_saturation: tuple[float, ...] = (math.inf, math.inf, math.inf)
    max_abs_state: float = 1e6
    max_abs_torque: float = math.inf
    max_energy: float = math.inf  # [J] divergence guard on the plant's T + U
    # Sensor model (off by default): noise std per measured group and encoder resolution.
    noise_angle_std: float = 0.0  # [rad]
    noise_rate_std: float = 0.0  # [rad/s]
    noise_modal_std: float = 0.0  # [m]
    noise_modal_rate_std: float = 0.0  # [m/s]
    quantization_angle: float = 0.0  # [rad]
    quantization_rate: float = 0.0  # [rad/s]
    noise_seed: int = 1


@dataclasses.dataclass(frozen=True)
class Scenario:
    name: str = "scenario"
    description: str = ""
    plant: PlantParams = dataclasses.field(default_factory=PlantParams.paper)
    model: ModelConfig = dataclasses.field(default_factory=ModelConfig)
    nominal: NominalConfig = dataclasses.field(default_factory=NominalConfig)
    trajectory: TrajectoryConfig = dataclasses.field(default_factory=TrajectoryConfig)
    initial: InitialConfig = dataclasses.field(default_factory=InitialConfig)
    controller: ControllerSettings = dataclasses.field(default_factory=ControllerSettings)
    rbf: RbfSettings = dataclasses.field(default_factory=RbfSettings)
    lqr: LqrSettings = dataclasses.field(default_factory=LqrSettings)
    simulation: SimulationSettings = dataclasses.field(default_factory=SimulationSettings)
    flight: FlightSettings = dataclasses.field(default_factory=FlightSettings)
    status: StatusLimits = dataclasses.field(default_factory=StatusLimits)
    sensors: SensorSettings = dataclasses.field(default_factory=SensorSettings)
    actuators: ActuatorSettings = dataclasses.field(default_factory=ActuatorSettings)

    def __post_init__(self) -> None:
        # The sections sized by n_modes must agree with the plant (the initial state) or with the
        # controller's model (the LQR); dataclasses.replace(plant=...) alone would otherwise fail
        # deep in the LQR design.
        n, n_model = self.plant.n_modes, self.model_params.n_modes
        if n_model > n:
            raise ConfigError(
                f"the controller's model has n_modes = {n_model} but the plant only n_modes = {n}: the model may "
                "have fewer modes than the plant ([model].n_modes <= [plant].n_modes), not more"
            )
        checks = [
            ("[initial].eta", len(self.initial.eta), (0, n), "[plant].n_modes", n),
            ("[initial].eta_rate", len(self.initial.eta_rate), (0, n), "[plant].n_modes", n),
        ]
        if not isinstance(self.lqr.q, (int, float)):
            checks.append(("[lqr].q", len(self.lqr.q), (2 * (3 + n_model),), "the model's n_modes", n_model))
        if not isinstance(self.lqr.design_point, str):
            checks.append(
                ("[lqr].design_point", len(self.lqr.design_point), (3 + n_model,), "the model's n_modes", n_model)
            )
        for key, size, allowed, whose, modes in checks:
            if size not in allowed:
                raise ConfigError(
                    f"{key} has {size} entries but {whose} = {modes} needs {allowed[-1]}: change the number "
                    "of modes with scenario.with_modes(n), which resizes every section that depends on it, instead "
                    "of replacing the plant alone"
                )

    def __repr__(self) -> str:
        sim = self.simulation
        return (
            f"<Scenario {self.name!r}: {self.controller.scheme}, {self.plant.n_modes} modes, "
            f"{sim.duration:g} s at dt = {sim.dt if isinstance(sim.dt, str) else format(sim.dt, 'g') + ' s'} "
            f"({sim.mode}, {sim.integrator})>"
        )

    def with_modes(self, n: int) -> Scenario:
        """The same scenario with ``n`` assumed modes, validated.

        Resizes what depends on n: [initial].eta and eta_rate (kept for the first modes, zero for
        added ones), [plant].damping_ratio (likewise), an explicit [lqr].design_point (eta part
        kept or zero-padded) and [nominal.params].n_modes. Refused with a ``ConfigError`` saying
        what to set when a choice cannot be resized without guessing: a per-entry [lqr].q list
        and explicit RBF centres that include modal inputs. A step of ``dt = "auto"`` (the
        default) is chosen again for the new modes when the scenario runs; an explicit dt is kept,
        and ``run`` warns (``StepBoundWarning``) when it breaks the integrator's accuracy bound.
        """
        try:
            self.plant.replace(n_modes=n, damping_ratio=())
        except ValueError as exc:
            raise ConfigError(f"with_modes({n!r}): {exc}") from None

        def fit(values: tuple[float, ...]) -> tuple[float, ...]:
            return tuple(values[:n]) + (0.0,) * max(0, n - len(values)) if values else ()

        if not isinstance(self.lqr.q, (int, float)):
            raise ConfigError(
                f"with_modes({n}): [lqr].q is a list of {len(self.lqr.q)} weights for {self.plant.n_modes} modes; "
                f"set a scalar q or give {2 * (3 + n)} weights, e.g. scenario.replace('lqr', q=1.0).with_modes({n})"
            )
        if self.rbf.centres == "explicit" and {"eta", "eta_rate"} & set(self.rbf.inputs):
            raise ConfigError(
                f"with_modes({n}): [rbf].centre_values are explicit and include the modal inputs; "
                "give centres for the new input size or use centres = 'line' or 'random'"
            )
        plant = self.plant.replace(n_modes=n, damping_ratio=fit(self.plant.damping_ratio))
        initial = dataclasses.replace(self.initial, eta=fit(self.initial.eta), eta_rate=fit(self.initial.eta_rate))
        lqr = self.lqr
        if not isinstance(lqr.design_point, str):
            lqr = dataclasses.replace(lqr, design_point=tuple(lqr.design_point[:3]) + fit(lqr.design_point[3:]))
        nominal, model = self.nominal, self.model
        if "n_modes" in nominal.params:
            nominal = dataclasses.replace(nominal, params={**nominal.params, "n_modes": n})
        if "n_modes" in model.params:
            model = dataclasses.replace(model, params={**model.params, "n_modes": n})
        return dataclasses.replace(self, plant=plant, initial=initial, lqr=lqr, nominal=nominal, model=model)

    def with_scheme(self, scheme: str) -> Scenario:
        _choice("controller", "scheme", scheme, SCHEMES)
        return dataclasses.replace(self, controller=dataclasses.replace(self.controller, scheme=scheme))

    def replace(self, section: str | None = None, **changes: Any) -> Scenario:
        """Copy with top-level fields, or fields of one section, replaced and validated again as a
        scenario file's would be (``ConfigError`` naming the field and the value; an unknown section
        or field lists the valid names)."""
        if section is None:
            _check_keys(changes, {f.name for f in dataclasses.fields(Scenario)}, "Scenario.replace")
            return _check_scenario(dataclasses.replace(self, **changes))
        if section not in SECTIONS:
            raise ConfigError(f"no section {section!r} in a scenario (sections: {', '.join(SECTIONS)})")
        current = getattr(self, section)
        _check_keys(changes, {f.name for f in dataclasses.fields(current)}, section)
        if isinstance(current, PlantParams):
            try:
                updated = current.replace(**changes)
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"[plant]: {exc}") from None
        else:
            updated = _reparse(self, section, dataclasses.replace(current, **changes), set(changes))
        return _check_scenario(dataclasses.replace(self, **{section: updated}))

    @property
    def model_params(self) -> PlantParams:
        """The plant as the controller's model has it: [plant] with [model] (then [nominal.params],
        the older spelling of the same overrides) replaced; damping ratios follow its n_modes."""
        return _model_params(self.plant, {**self.model.params, **self.nominal.params}, "model")

    @property
    def nominal_params(self) -> PlantParams:
        """The parameters the controller's nominal model is evaluated with (= model_params)."""
        return self.model_params

    @property
    def n_model(self) -> int:
        """Modal coordinates of the controller's model (<= the plant's)."""
        return self.model_params.n_modes

    @property
    def uses_modal_oracle(self) -> bool:
        """The controller is handed the plant's modal coordinates (continuous mode always does)."""
        return self.simulation.mode == "continuous" or self.sensors.modal == "oracle"


# ---------------------------------------------------------------------------------------------
# Parsing


def _model_params(plant: PlantParams, changes: Mapping[str, Any], where: str) -> PlantParams:
    """`plant` with `changes`; a model with fewer modes keeps the plant's first damping ratios."""
    changes = dict(changes)
    n = changes.get("n_modes", plant.n_modes)
    if "damping_ratio" not in changes and isinstance(n, int) and 1 <= n < len(plant.damping_ratio):
        changes["damping_ratio"] = tuple(plant.damping_ratio[:n])
    try:
        return plant.replace(**changes)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"[{where}]: {exc}") from exc


def _parse_model(t: Mapping[str, Any], plant: PlantParams) -> ModelConfig:
    _check_keys(t, {f.name for f in dataclasses.fields(PlantParams)}, "model")
    _model_params(plant, t, "model")
    return ModelConfig(params=dict(t))


def _parse_sensors(t: Mapping[str, Any]) -> SensorSettings:
    _check_keys(t, {f.name for f in dataclasses.fields(SensorSettings)}, "sensors")
    w, d = "sensors", SensorSettings()
    gauges = t.get("strain_gauges", [])
    if not isinstance(gauges, list):
        raise ConfigError(f"[sensors].strain_gauges = {gauges!r} must be a list of stations [m from joint 2]")
    if len(gauges) > _core.MAX_STRAIN_GAUGES:
        raise ConfigError(f"[sensors].strain_gauges has {len(gauges)} stations, at most {_core.MAX_STRAIN_GAUGES}")
    accel = t.get("tip_accelerometer", False)
    if not isinstance(accel, bool):
        raise ConfigError(f"[sensors].tip_accelerometer = {accel!r} must be true or false")
    seed = t.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ConfigError(f"[sensors].seed = {seed!r} must be an integer from 0 to 2**63 - 1")

    def nonneg3(key: str) -> tuple[float, ...]:
        v = _vector(w, key, t.get(key, list(getattr(d, key))))
        for i, x in enumerate(v):
            if x < 0:
                raise ConfigError(f"[sensors].{key}[{i}] = {x!r} must be >= 0")
        return v

    return SensorSettings(
        encoder_quantum=nonneg3("encoder_quantum"),
        angle_noise_std=nonneg3("angle_noise_std"),
        rate_source=_choice(w, "rate_source", t.get("rate_source", d.rate_source), RATE_SOURCES),
        rate_noise_std=nonneg3("rate_noise_std"),
        strain_gauges=_vector(w, "strain_gauges", gauges, None),
        strain_noise_std=_number(w, "strain_noise_std", t.get("strain_noise_std", 0.0), nonneg=True),
        tip_accelerometer=accel,
        tip_acceleration_noise_std=_number(
            w, "tip_acceleration_noise_std", t.get("tip_acceleration_noise_std", 0.0), nonneg=True
        ),
        modal=_choice(w, "modal", t.get("modal", d.modal), MODAL_SENSING),
        seed=seed,
    )


def _parse_actuators(t: Mapping[str, Any]) -> ActuatorSettings:
    _check_keys(t, {f.name for f in dataclasses.fields(ActuatorSettings)}, "actuators")
    w = "actuators"
    delay = _vector(w, "delay", t.get("delay", 0.0))
    for i, x in enumerate(delay):
        if x < 0:
            raise ConfigError(f"[actuators].delay[{i}] = {x!r} must be >= 0 [s]")
    return ActuatorSettings(
        torque_limit=_vector(w, "torque_limit", t.get("torque_limit", math.inf), positive=True, allow_inf=True),
        torque_rate_limit=_vector(
            w, "torque_rate_limit", t.get("torque_rate_limit", math.inf), positive=True, allow_inf=True
        ),
        bandwidth=_vector(w, "bandwidth", t.get("bandwidth", math.inf), positive=True, allow_inf=True),
        delay=delay,
    )


def _parse_nominal(t: Mapping[str, Any], plant: PlantParams) -> NominalConfig:
    _check_keys(t, {"mass_scale", "bias_scale", "params"}, "nominal")
    params = _table("nominal.params", t.get("params", {}))
    _check_keys(params, {f.name for f in dataclasses.fields(PlantParams)}, "nominal.params")
    _model_params(plant, params, "nominal.params")
    return NominalConfig(
        mass_scale=_number("nominal", "mass_scale", t.get("mass_scale", 0.9), positive=True),
        bias_scale=_number("nominal", "bias_scale", t.get("bias_scale", 0.9), positive=True),
        params=params,
    )


def _parse_trajectory(t: Mapping[str, Any]) -> TrajectoryConfig:
    kind = _choice("trajectory", "kind", t.get("kind", "paper"), ("paper", "sinusoid", "constant", "quintic", "table"))
    allowed = {
        "paper": set(),
        "sinusoid": {"offset", "amplitude", "angular_frequency", "phase"},
        "constant": {"position"},
        "quintic": {"start", "goal", "t_start", "duration"},
        "table": {"time", "position", "velocity", "acceleration"},
    }[kind] | {"kind"}
    _check_keys(t, allowed, "trajectory")
    w = "trajectory"
    if kind == "table":
        time = _vector(w, "time", t.get("time", []), None)
        if len(time) < 2:
            raise ConfigError("[trajectory].time must have at least 2 knots")
        if any(b <= a for a, b in zip(time, time[1:])):
            raise ConfigError(f"[trajectory].time = {list(time)} must be strictly increasing")

        def rows(key: str, required: bool) -> tuple[tuple[float, ...], ...]:
            value = t.get(key)
            if value is None:
                if required:
                    raise ConfigError(f"[trajectory].{key} is required for kind = 'table'")
                return tuple((0.0, 0.0, 0.0) for _ in time)
            if not isinstance(value, list) or len(value) != len(time):
                raise ConfigError(f"[trajectory].{key} must be a list of {len(time)} rows of 3 numbers")
            return tuple(_vector(w, f"{key}[{i}]", row) for i, row in enumerate(value))

        return TrajectoryConfig(
            kind=kind,
            time=time,
            table_position=rows("position", True),
            table_velocity=rows("velocity", False),
            table_acceleration=rows("acceleration", False),
        )
    kwargs: dict[str, Any] = {"kind": kind}
    for key in ("offset", "amplitude", "angular_frequency", "phase", "position", "start", "goal"):
        if key in t:
            kwargs[key] = _vector(w, key, t[key])
    if "t_start" in t:
        kwargs["t_start"] = _number(w, "t_start", t["t_start"])
    if "duration" in t:
        kwargs["duration"] = _number(w, "duration", t["duration"], positive=True)
    return TrajectoryConfig(**kwargs)


def _parse_initial(t: Mapping[str, Any], n_modes: int) -> InitialConfig:
    _check_keys(t, {"theta", "theta_rate", "eta", "eta_rate"}, "initial")
    d = InitialConfig()
    return InitialConfig(
        theta=_vector("initial", "theta", t.get("theta", list(d.theta))),
        theta_rate=_vector("initial", "theta_rate", t.get("theta_rate", [0.0] * 3)),
        eta=_vector("initial", "eta", t.get("eta", [0.0] * n_modes), n_modes),
        eta_rate=_vector("initial", "eta_rate", t.get("eta_rate", [0.0] * n_modes), n_modes),
    )


def _parse_controller(t: Mapping[str, Any]) -> ControllerSettings:
    _check_keys(t, {"scheme", "kp", "kv", "start_blend"}, "controller")
    return ControllerSettings(
        scheme=_choice("controller", "scheme", t.get("scheme", "hybrid"), SCHEMES),
        kp=_vector("controller", "kp", t.get("kp", 1.0), positive=True),
        kv=_vector("controller", "kv", t.get("kv", 3.0), positive=True),
        start_blend=_number("controller", "start_blend", t.get("start_blend", 0.0), nonneg=True),
    )


def _auto_or_number(where: str, key: str, value: Any, **checks: bool) -> float | str:
    if value == "auto":
        return "auto"
    if isinstance(value, str):
        raise ConfigError(f'[{where}].{key} = {value!r} must be a number or "auto"')
    return _number(where, key, value, **checks)


def _parse_flight(t: Mapping[str, Any]) -> FlightSettings:
    _check_keys(t, {f.name for f in dataclasses.fields(FlightSettings)}, "flight")
    w, d = "flight", FlightSettings()
    gain = _auto_or_number(w, "observer_gain", t.get("observer_gain", d.observer_gain), positive=True)
    if gain != "auto" and gain > 1.0:
        raise ConfigError(f"[flight].observer_gain = {gain!r} must be in (0, 1]")

    def count(key: str, default: int, lo: int, hi: int) -> int:
        v = t.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ConfigError(f"[flight].{key} = {v!r} must be an integer from {lo} to {hi}")
        return v

    return FlightSettings(
        bandwidth=_auto_or_number(w, "bandwidth", t.get("bandwidth", d.bandwidth), positive=True),
        error_factor=_number(w, "error_factor", t.get("error_factor", d.error_factor), positive=True),
        rate_factor=_number(w, "rate_factor", t.get("rate_factor", d.rate_factor), positive=True),
        modal=_number(w, "modal", t.get("modal", d.modal), nonneg=True),
        modal_rate=_number(w, "modal_rate", t.get("modal_rate", d.modal_rate), nonneg=True),
        observer_gain=gain,
        prediction=_choice(w, "prediction", t.get("prediction", d.prediction), ("commanded", "nominal_now")),
        design_model=_choice(w, "design_model", t.get("design_model", d.design_model), ("exact", "acceleration")),
        schedule_nodes=count("schedule_nodes", d.schedule_nodes, 1, 41),
        check_points=count("check_points", d.check_points, 1, 1000),
    )


def _parse_status(t: Mapping[str, Any]) -> StatusLimits:
    _check_keys(t, {f.name for f in dataclasses.fields(StatusLimits)}, "status")
    d = StatusLimits()
    return StatusLimits(
        **{
            f.name: _number("status", f.name, t.get(f.name, getattr(d, f.name)), positive=True)
            for f in dataclasses.fields(StatusLimits)
        }
    )


def _parse_rbf(t: Mapping[str, Any]) -> RbfSettings:
    allowed = {f.name for f in dataclasses.fields(RbfSettings)} - {"explicit_centres"} | {"centre_values"}
    _check_keys(t, allowed, "rbf")
    w = "rbf"
    nodes = t.get("nodes", 7)
    if isinstance(nodes, bool) or not isinstance(nodes, int) or not 1 <= nodes <= 512:
        raise ConfigError(f"[rbf].nodes = {nodes!r} must be an integer from 1 to 512")
    inputs = t.get("inputs", list(RBF_STATE_INPUTS))
    if not isinstance(inputs, list) or not inputs:
        raise ConfigError(f"[rbf].inputs = {inputs!r} must be a non-empty list of {list(RBF_INPUT_GROUPS)}")
    for name in inputs:
        _choice(w, "inputs", name, RBF_INPUT_GROUPS)
    if len(set(inputs)) != len(inputs):
        raise ConfigError(f"[rbf].inputs = {inputs!r} has duplicates")
    scale = _table("rbf.scale", t.get("scale", {}))
    _check_keys(scale, set(RBF_INPUT_GROUPS), "rbf.scale")
    for k, v in scale.items():
        _number("rbf.scale", k, v, positive=True)
    centres = _choice(w, "centres", t.get("centres", "line"), ("line", "random", "explicit"))
    explicit = ()
    if centres == "explicit":
        vals = t.get("centre_values")
        if not isinstance(vals, list) or len(vals) != nodes:
            raise ConfigError(f"[rbf].centre_values must be a list of {nodes} rows when centres = 'explicit'")
        explicit = tuple(_vector(w, f"centre_values[{i}]", row, None) for i, row in enumerate(vals))
    elif "centre_values" in t:
        raise ConfigError("[rbf].centre_values is only used with centres = 'explicit'")
    cr = _vector(w, "centre_range", t.get("centre_range", [-1.0, 1.0]), 2)
    if not cr[0] < cr[1]:
        raise ConfigError(f"[rbf].centre_range = {list(cr)} must be increasing")
    seed = t.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ConfigError(f"[rbf].seed = {seed!r} must be an integer")
    Q = t.get("Q", 50.0)
    Q = _number(w, "Q", Q, positive=True) if not isinstance(Q, list) else _vector(w, "Q", Q, 6, positive=True)
    bound = _choice(w, "bound", t.get("bound", "none"), ("none", "projection", "sigma"))
    mwn = _number(w, "max_weight_norm", t.get("max_weight_norm", 0.0), nonneg=True)
    if bound == "projection" and mwn <= 0:
        raise ConfigError("[rbf].max_weight_norm must be positive when bound = 'projection'")
    return RbfSettings(
        nodes=nodes,
        inputs=tuple(inputs),
        scale=scale,
        centres=centres,
        centre_range=(cr[0], cr[1]),
        explicit_centres=explicit,
        seed=seed,
        width=_number(w, "width", t.get("width", 3.0), positive=True),
        gamma=_number(w, "gamma", t.get("gamma", 20.0), positive=True),
        Q=Q,
        bound=bound,
        max_weight_norm=mwn,
        sigma=_number(w, "sigma", t.get("sigma", 0.0), nonneg=True),
    )


def _parse_lqr(t: Mapping[str, Any], n_modes: int) -> LqrSettings:
    _check_keys(t, {f.name for f in dataclasses.fields(LqrSettings)}, "lqr")
    w = "lqr"
    nz = 2 * (3 + n_modes)

    def weight(key: str, default: float, size: int):
        v = t.get(key, default)
        return _number(w, key, v, positive=True) if not isinstance(v, list) else _vector(w, key, v, size, positive=True)

    dp = t.get("design_point", "initial")
    if isinstance(dp, str):
        _choice(w, "design_point", dp, ("initial",))
    else:
        dp = _vector(w, "design_point", dp, 3 + n_modes)
    return LqrSettings(
        a=_vector(w, "a", t.get("a", 1.0), positive=True),
        b=_vector(w, "b", t.get("b", 50.0), positive=True),
        q=weight("q", 1.0, nz),
        r=weight("r", 1.0, 3),
        design_point=dp,
        flexible_blocks=_choice(w, "flexible_blocks", t.get("flexible_blocks", "plant"), ("plant", "nominal")),
        **_schedule(t),
    )


def _schedule(t: Mapping[str, Any]) -> dict[str, tuple[float, ...]]:
    axes = {k: _vector("lqr", k, t[k], None) for k in ("schedule_theta1", "schedule_theta2") if k in t}
    if len(axes) == 1:
        raise ConfigError("[lqr].schedule_theta1 and schedule_theta2 must be given together")
    for k, v in axes.items():
        if not v or any(b <= a for a, b in zip(v, v[1:])):
            raise ConfigError(f"[lqr].{k} = {list(v)} must be a non-empty, strictly increasing list of angles")
    return axes


def _parse_simulation(t: Mapping[str, Any]) -> SimulationSettings:
    _check_keys(t, {f.name for f in dataclasses.fields(SimulationSettings)}, "simulation")
    w = "simulation"
    d = SimulationSettings()
    raw_dt = t.get("dt", d.dt)  # not given: "auto", the step follows the plant
    if raw_dt == "auto":  # the step is chosen per plant at run time as control_period / k
        dt: float | str = "auto"
        period = _number(w, "control_period", t.get("control_period", 1e-3), positive=True)
    else:
        if isinstance(raw_dt, str):
            raise ConfigError(f'[simulation].dt = {raw_dt!r} must be a number [s] or "auto"')
        dt = _number(w, "dt", raw_dt, positive=True)
        period = _number(w, "control_period", t.get("control_period", dt), positive=True)
        _check_step_sizes(t, dt, period)
        ratio = period / dt
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise ConfigError(f"[simulation].control_period = {period} must be an integer multiple of dt = {dt}")
    _check_step_sizes(t, dt, period)  # (again for dt = "auto")
    rec = t.get("record_every", 1)
    if isinstance(rec, bool) or not isinstance(rec, int) or rec < 1:
        raise ConfigError(f"[simulation].record_every = {rec!r} must be a positive integer")
    sat = t.get("torque_saturation", math.inf)
    duration = _number(w, "duration", t.get("duration", d.duration), positive=True)
    for key, value in (("dt", dt), ("control_period", period)):
        if value != "auto" and value > duration:
            raise ConfigError(f"[simulation].{key} = {value:g} s is longer than duration = {duration:g} s")
    if dt != "auto":  # an automatic step is checked once it is chosen (simulation.run)
        check_record_interval(rec, dt, duration)
    sensors = {k: _number(w, k, t.get(k, 0.0), nonneg=True) for k in SENSOR_FIELDS}
    max_abs_state = _number(w, "max_abs_state", t.get("max_abs_state", d.max_abs_state), positive=True)
    _check_sensor_scales(sensors, max_abs_state)
    return SimulationSettings(
        duration=duration,
        dt=dt,
        integrator=_choice(w, "integrator", t.get("integrator", "rk4"), INTEGRATORS),
        rho_inf=_rho_inf(t.get("rho_inf", d.rho_inf)),
        mode=_choice(w, "mode", t.get("mode", "continuous"), ("continuous", "sampled")),
        control_period=period,
        acceleration_source=_choice(
            w, "acceleration_source", t.get("acceleration_source", "previous"), ("previous", "finite_difference")
        ),
        record_every=rec,
        torque_saturation=_vector(w, "torque_saturation", sat, positive=True, allow_inf=True),
        max_abs_state=max_abs_state,
        max_abs_torque=_number(w, "max_abs_torque", t.get("max_abs_torque", math.inf), positive=True, allow_inf=True),
        max_energy=_number(w, "max_energy", t.get("max_energy", math.inf), positive=True, allow_inf=True),
        **sensors,
        noise_seed=_seed(w, t.get("noise_seed", 1)),
    )


# Below these a step or a period means nothing physical here and the arithmetic on it does not
# hold: no flight computer samples a controller faster than 1 MHz, and the design linearizes
# one-period maps whose changes vanish in rounding; a plant step below 1 ns of a stiff mode of a few
# thousand rad/s is 1e-5 of its period (and 8 s would be 8e9 steps).
MIN_CONTROL_PERIOD = 1e-6  # [s]
MIN_STEP = 1e-9  # [s]


def _check_step_sizes(t: Mapping[str, Any], dt: float | str, period: float) -> None:
    if dt != "auto" and dt < MIN_STEP:
        raise ConfigError(f"[simulation].dt = {t.get('dt')!r} s is below {MIN_STEP:g} s: not a usable plant step")
    if period < MIN_CONTROL_PERIOD and (t.get("mode") == "sampled" or "control_period" in t):
        raise ConfigError(
            f"[simulation].control_period = {t.get('control_period', period)!r} s is below {MIN_CONTROL_PERIOD:g} s: "
            "not a usable control period (no controller is sampled that fast; the design's one-period maps "
            "would be rounding noise)"
        )


def _check_sensor_scales(sensors: Mapping[str, float], max_abs_state: float) -> None:
    """A sensor whose noise or resolution exceeds what it measures gives readings that are no
    measurement at all (a resolution of half a turn rounds every angle to 0 or pi)."""
    for key in ("noise_angle_std", "quantization_angle"):
        if not sensors[key] < math.pi:
            raise ConfigError(f"[simulation].{key} = {sensors[key]!r} rad must be below pi: no angle would be measured")
    for key in ("noise_rate_std", "noise_modal_std", "noise_modal_rate_std", "quantization_rate"):
        if not sensors[key] < max_abs_state:
            raise ConfigError(
                f"[simulation].{key} = {sensors[key]!r} must be below max_abs_state = {max_abs_state:g}: a reading "
                "that coarse measures nothing"
            )


def check_record_interval(record_every: int, dt: float, duration: float) -> None:
    """ConfigError when the run would record fewer than 10 intervals: the metrics and figures
    need a signal, not a few points."""
    if record_every * dt > duration / 10:
        raise ConfigError(
            f"[simulation].record_every = {record_every} records every {record_every * dt:g} s of a {duration:g} s "
            f"run: at most {max(1, int(duration / (10 * dt)))} (10 recorded intervals)"
        )


def _rho_inf(value: Any) -> float:
    rho = _number("simulation", "rho_inf", value, nonneg=True)
    if rho > 1.0:
        raise ConfigError(f"[simulation].rho_inf = {value!r} must be in [0, 1] (1: no numerical dissipation)")
    return rho


def _seed(where: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2**63:
        raise ConfigError(f"[{where}].noise_seed = {value!r} must be an integer from 0 to 2**63 - 1")
    return value


def scenario_from_mapping(data: Mapping[str, Any]) -> Scenario:
    """Validate a parsed TOML document (or any mapping of the same shape)."""
    _check_keys(data, set(SECTIONS) | {"name", "description"}, "top level")
    try:
        plant = PlantParams.from_mapping(_table("plant", data.get("plant", {})))
    except ValueError as exc:
        raise ConfigError(f"[plant]: {exc}") from exc
    name = data.get("name", "scenario")
    if not isinstance(name, str):
        raise ConfigError(f"name = {name!r} must be a string")
    model = _parse_model(_table("model", data.get("model", {})), plant)
    nominal = _parse_nominal(data.get("nominal", {}), plant)
    n_model = Scenario(plant=plant, model=model, nominal=nominal).n_model  # checks the pairing
    scenario = Scenario(
        name=name,
        description=str(data.get("description", "")),
        plant=plant,
        model=model,
        nominal=nominal,
        trajectory=_parse_trajectory(data.get("trajectory", {})),
        initial=_parse_initial(data.get("initial", {}), plant.n_modes),
        controller=_parse_controller(data.get("controller", {})),
        rbf=_parse_rbf(data.get("rbf", {})),
        lqr=_parse_lqr(data.get("lqr", {}), n_model),
        simulation=_parse_simulation(data.get("simulation", {})),
        flight=_parse_flight(data.get("flight", {})),
        status=_parse_status(data.get("status", {})),
        sensors=_parse_sensors(_table("sensors", data.get("sensors", {}))),
        actuators=_parse_actuators(_table("actuators", data.get("actuators", {}))),
    )
    return _check_scenario(scenario)


def _check_scenario(scenario: Scenario) -> Scenario:
    """What no single section can check."""
    bandwidth, period = scenario.flight.bandwidth, scenario.simulation.control_period
    if scenario.controller.scheme in FLIGHT_SCHEMES and bandwidth != "auto" and not bandwidth < math.pi / period:
        raise ConfigError(
            f"[flight].bandwidth = {bandwidth:g} rad/s is not below the Nyquist rate pi / control_period = "
            f"{math.pi / period:.4g} rad/s: a loop sampled every {period:g} s cannot have that bandwidth"
        )
    if scenario.controller.scheme in FLIGHT_SCHEMES and scenario.simulation.mode != "sampled":
        raise ConfigError(
            f"[controller].scheme = {scenario.controller.scheme!r} is a sampled-data design: "
            f'it needs [simulation].mode = "sampled" (got {scenario.simulation.mode!r})'
        )
    sim = scenario.simulation
    if sim.mode != "sampled":
        for section, default in (("sensors", scenario.sensors.ideal), ("actuators", scenario.actuators.pass_through)):
            if not default:
                raise ConfigError(
                    f"[{section}] models flight hardware at the controller's samples: it needs [simulation].mode = "
                    f'"sampled" (got {sim.mode!r})'
                )
    if not scenario.sensors.ideal and any(getattr(sim, k) > 0 for k in SENSOR_FIELDS):
        raise ConfigError(
            "[sensors] and the [simulation] noise_* / quantization_* sensor model cannot both be set: use [sensors]"
        )
    if sim.dt != "auto":
        for i, d in enumerate(scenario.actuators.delay):
            k = round(d / sim.dt)
            if abs(d / sim.dt - k) > 1e-9 * max(1.0, k):
                raise ConfigError(
                    f"[actuators].delay[{i}] = {d:g} s is not a multiple of the plant step [simulation].dt = "
                    f"{sim.dt:g} s (the delay acts on the plant-step grid)"
                )
    for j, x in enumerate(scenario.sensors.strain_gauges):
        if not 0.0 <= x <= scenario.plant.l2:
            raise ConfigError(
                f"[sensors].strain_gauges[{j}] = {x:g} m must lie on the flexible link, in [0, l2 = {scenario.plant.l2:g} m]"
            )
    return scenario


def _plain(value: Any) -> Any:
    """A section's value as a TOML reader gives it (lists, not tuples; dicts, not mappings)."""
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return value


_TRAJECTORY_KEYS = {
    "paper": (),
    "sinusoid": ("offset", "amplitude", "angular_frequency", "phase"),
    "constant": ("position",),
    "quintic": ("start", "goal", "t_start", "duration"),
}


def _section_mapping(section: str, value: Any, changed: set[str]) -> dict[str, Any]:
    """The TOML table that parses back to the section ``value`` (the inverse of its parser)."""
    table = {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if section == "rbf":
        centres = table.pop("explicit_centres")
        if value.centres == "explicit":
            table["centre_values"] = centres
        elif "explicit_centres" in changed:
            raise ConfigError("[rbf].explicit_centres is only used with centres = 'explicit'")
    elif section == "trajectory":
        _choice("trajectory", "kind", value.kind, (*_TRAJECTORY_KEYS, "table"))
        if value.kind == "table":
            table = {
                "kind": "table",
                "time": table["time"],
                "position": table["table_position"],
                "velocity": table["table_velocity"],
                "acceleration": table["table_acceleration"],
            }
        else:
            table = {"kind": value.kind, **{k: table[k] for k in _TRAJECTORY_KEYS[value.kind]}}
        used = set(table) | (
            {"table_position", "table_velocity", "table_acceleration"} if value.kind == "table" else set()
        )
        unused = sorted(changed - used)
        if unused:
            raise ConfigError(
                f"[trajectory].{unused[0]} is not used by kind = {value.kind!r} (its keys: {', '.join(sorted(used))})"
            )
    elif section == "initial":
        table = {k: v for k, v in table.items() if v != []}  # () = zeros
    elif section == "lqr":
        table = {k: v for k, v in table.items() if not (k.startswith("schedule_") and v == [])}
    elif section == "simulation" and "dt" in changed and "control_period" not in changed and value.mode == "continuous":
        del table["control_period"]  # as in a file: continuous mode's period follows dt
    return table


def _reparse(scenario: Scenario, section: str, value: Any, changed: set[str]) -> Any:
    table = _section_mapping(section, value, changed)
    n = scenario.plant.n_modes
    parsers = {
        "nominal": lambda t: _parse_nominal(t, scenario.plant),
        "trajectory": _parse_trajectory,
        "initial": lambda t: _parse_initial(t, n),
        "controller": _parse_controller,
        "rbf": _parse_rbf,
        "lqr": lambda t: _parse_lqr(t, n),
        "simulation": _parse_simulation,
        "flight": _parse_flight,
        "status": _parse_status,
        "sensors": _parse_sensors,
        "actuators": _parse_actuators,
    }
    return parsers[section](table)


def read_toml(path: Path, what: str) -> tuple[str, dict[str, Any]]:
    """(text, parsed document) of a TOML file; ConfigError naming the file otherwise (missing,
    unreadable, not UTF-8, not TOML, nested too deeply)."""
    from .guards import read_regular_bytes

    try:
        raw = read_regular_bytes(path, f"{what} file")
    except FileNotFoundError:
        raise ConfigError(f"{what} file not found: {path}") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the {what} file: {exc.strerror or exc}") from None
    except ValueError as exc:  # a FIFO, a device, a folder or a file too large to be one
        raise ConfigError(str(exc)) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{path}: not a UTF-8 text file (byte 0x{raw[exc.start]:02x} at offset {exc.start}): a {what} file is TOML"
        ) from None
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc
    except RecursionError:
        raise ConfigError(f"{path}: not a {what} file: arrays or tables nested too deeply") from None


BUNDLED_PREFIX = "bundled:"


def bundled_names() -> list[str]:
    """Names of the scenarios shipped with the package (``flexspace/scenarios/NAME.toml``; the
    sweep files beside them, which have ``[parameters.*]`` tables, are not scenarios)."""
    folder = resources.files("flexspace") / "scenarios"
    return sorted(
        f.name[: -len(".toml")]
        for f in folder.iterdir()
        if f.name.endswith(".toml") and "\n[parameters." not in "\n" + f.read_text()
    )


def bundled_scenario(name: str) -> Path:
    """Path of a scenario shipped with the package; ``ConfigError`` listing the bundled names
    when there is none called ``name``."""
    name = name[len(BUNDLED_PREFIX) :] if name.startswith(BUNDLED_PREFIX) else name
    names = bundled_names()
    if name not in names:
        raise ConfigError(f"no bundled scenario {name!r}; bundled: {', '.join(names)}")
    return Path(str(resources.files("flexspace") / "scenarios" / f"{name}.toml"))


def scenario_path(ref: str | Path, base_dir: Path | None = None) -> Path:
    """Where a scenario reference points: ``bundled:NAME``, a bare bundled name (``paper``) when
    no such file exists, or a path (relative ones from ``base_dir`` when given)."""
    text = str(ref)
    if text.startswith(BUNDLED_PREFIX):
        return bundled_scenario(text)
    path = Path(text)
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if not path.exists() and path.suffix == "" and path.parent == Path(".") and text in bundled_names():
        return bundled_scenario(text)
    return path


def load_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Read and validate a scenario: a TOML file path, ``bundled:NAME`` or a bundled name
    (``load_scenario("paper")``; ``bundled_names()`` lists them). `overrides` are
    ``SECTION.KEY=VALUE`` strings applied to the document before validation (``--set``)."""
    return scenario_and_document(path, overrides)[0]


def scenario_and_document(path: str | Path, overrides: Sequence[str] = ()) -> tuple[Scenario, dict[str, Any]]:
    """(validated scenario, the TOML document it came from, with the overrides applied)."""
    from .overrides import apply_overrides

    path = scenario_path(path)
    _, data = read_toml(path, "scenario")
    data = apply_overrides(data, overrides)
    where = f"{path} (with --set {', '.join(overrides)})" if overrides else str(path)
    try:
        scenario = scenario_from_mapping(data)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from exc
    except RecursionError:
        raise ConfigError(f"{where}: values nested too deeply") from None
    missing = [what for key, what in (("name", "name = ..."), ("plant", "a [plant] table")) if key not in data]
    if missing:
        raise ConfigError(
            f"{where}: {'is empty (or only comments)' if not data else 'lacks ' + ' and '.join(missing)}: a scenario "
            "file must at least name itself (name = ...) and its plant ([plant]); every other section may be left "
            "to its defaults"
        )
    return scenario, data
