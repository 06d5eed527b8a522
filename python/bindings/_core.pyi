"""
flexspace C++ core (Eigen): dynamics, integrators, controllers, closed-loop simulation
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing
__all__: list[str] = ['ActuatorConfig', 'ClosedLoop', 'Controller', 'ControllerConfig', 'DesiredTrajectory', 'HybridConfig', 'MAX_MODES', 'MAX_STRAIN_GAUGES', 'Measurement', 'NominalModelConfig', 'ObserverLqrConfig', 'OutputFeedbackCheckRecord', 'OutputFeedbackConfig', 'PlantCore', 'PlantParamsCpp', 'RbfConfig', 'RbfNetwork', 'SafetyConfig', 'SensorConfig', 'Sensors', 'ShapeFamily', 'SimulationConfig', 'cantilever_root', 'eigen_source', 'eigen_version', 'load_controller_config', 'parse_controller_config', 'read_controller_config', 'run_batch', 'save_controller_config', 'shape_function', 'validation_error']
class ShapeFamily:
    """
    Assumed-mode shape family: cantilever eigenfunctions or polynomials (x/l2)^(i+1).
    
    Members:
    
      cantilever
    
      polynomial
    """
    __members__: typing.ClassVar[dict[str, ShapeFamily]]
    cantilever: typing.ClassVar[ShapeFamily]
    polynomial: typing.ClassVar[ShapeFamily]
    @typing.overload
    def __eq__(self, other: ShapeFamily) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: ShapeFamily) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class PlantParamsCpp:
    """
    C++ PlantParams (use flexspace.PlantParams).
    """
    def __init__(self) -> None:
        """
        The paper's parameter set.
        """
    @property
    def EI(self) -> float:
        """
        [N m^2] flexible link bending stiffness
        """
    @EI.setter
    def EI(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def J0(self) -> float:
        """
        [kg m^2] base inertia about its centroid
        """
    @J0.setter
    def J0(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def J1(self) -> float:
        """
        [kg m^2] rigid link inertia about its centroid
        """
    @J1.setter
    def J1(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def a1(self) -> float:
        """
        [m] joint 1 to the rigid link's centroid
        """
    @a1.setter
    def a1(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def damping_ratio(self) -> typing.Annotated[list[float], "FixedSize(12)"]:
        """
        modal damping ratio per mode (MAX_MODES entries, first n used)
        """
    @damping_ratio.setter
    def damping_ratio(self, arg0: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(12)"]) -> None:
        ...
    @property
    def gear_ratio(self) -> typing.Annotated[list[float], "FixedSize(2)"]:
        """
        [-] (2,) gear ratios of joints 1 and 2 (rotor rate / joint rate)
        """
    @gear_ratio.setter
    def gear_ratio(self, arg0: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(2)"]) -> None:
        ...
    @property
    def l0(self) -> float:
        """
        [m] base centroid to joint 1
        """
    @l0.setter
    def l0(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def l1(self) -> float:
        """
        [m] rigid link length
        """
    @l1.setter
    def l1(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def l2(self) -> float:
        """
        [m] flexible link length
        """
    @l2.setter
    def l2(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def m0(self) -> float:
        """
        [kg] base mass
        """
    @m0.setter
    def m0(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def m1(self) -> float:
        """
        [kg] rigid link mass
        """
    @m1.setter
    def m1(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def n_modes(self) -> int:
        """
        assumed modes n, 1..MAX_MODES
        """
    @n_modes.setter
    def n_modes(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def rho(self) -> float:
        """
        [kg/m] flexible link linear density
        """
    @rho.setter
    def rho(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def rotor_inertia(self) -> typing.Annotated[list[float], "FixedSize(2)"]:
        """
        [kg m^2] (2,) motor rotor inertia of joints 1 and 2 (0 = none)
        """
    @rotor_inertia.setter
    def rotor_inertia(self, arg0: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(2)"]) -> None:
        ...
    @property
    def shapes(self) -> ShapeFamily:
        """
        ShapeFamily of the assumed modes
        """
    @shapes.setter
    def shapes(self, arg0: ShapeFamily) -> None:
        ...
    @property
    def tip_inertia(self) -> float:
        """
        [kg m^2] payload inertia turning with the tip's tangent
        """
    @tip_inertia.setter
    def tip_inertia(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def tip_mass(self) -> float:
        """
        [kg] payload point mass at the flexible link's tip
        """
    @tip_mass.setter
    def tip_mass(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class PlantCore:
    """
    Model and workspaces of one plant (the base of flexspace.Plant); one per thread.
    """
    def __init__(self, params: PlantParamsCpp) -> None:
        """
        ValueError naming the field when params is invalid.
        """
    def _rollout(self, q0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], tau: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], steps: typing.SupportsInt | typing.SupportsIndex, dt: typing.SupportsFloat | typing.SupportsIndex, integrator: str = 'rk4', rho_inf: typing.SupportsFloat | typing.SupportsIndex = 1.0) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"], typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"], int, str]:
        """
        (q (N+1, n_dof), qd (N+1, n_dof), steps_completed, status) of `steps` steps of dt [s] from (q0, qd0);
        tau (3,) held or (steps, 3) per step [N m]; rho_inf for generalized_alpha. Use flexspace.Plant.rollout.
        """
    def angular_momentum(self, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> float:
        """
        Angular momentum about the system centre of mass [N m s] (conserved when tau0 = 0). q, qd: (n_dof,).
        """
    def bias_forces(self, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        Bias forces h(q, q') = C q' + [0; K eta + C_d eta'], (n_dof,) [N m, N].
        q: (n_dof,) = (th0, th1, th2, eta_1..eta_n) [rad, m]; qd: (n_dof,) = q'.
        """
    def body_positions(self, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> dict:
        """
        dict of (2,) points [m] (base, joint1, link1_centroid, joint2, tip), inertial axes, system centre of
        mass at the origin. q: (n_dof,).
        """
    def center_of_mass_offset(self, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[2, 1]"]:
        """
        (2,) system centre of mass relative to the base centroid [m], inertial axes. q: (n_dof,).
        """
    def energy(self, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> float:
        """
        Total energy T + U [J]. q, qd: (n_dof,).
        """
    def flexible_link_points(self, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], x: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        (len(x), 2) [m] points of the deformed flexible link at abscissae x [m] (0 <= x <= l2), same frame as
        body_positions. q: (n_dof,).
        """
    def forward_dynamics(self, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], tau: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> numpy.typing.NDArray[numpy.float64]:
        """
        q'' (n_dof,) [rad/s^2, m/s^2] from D q'' + h = [tau; 0].
        q: (n_dof,) = (th0, th1, th2, eta_1..eta_n) [rad, m]; qd: (n_dof,); tau: (3,) [N m].
        """
    def inverse_dynamics(self, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qdd: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        Generalized force D(q) q'' + h(q, q'), (n_dof,) [N m, N], without forming D: [tau; 0] when
        qdd is the free motion under tau. q, qd, qdd: (n_dof,).
        """
    def kinetic_energy(self, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> float:
        """
        Kinetic energy T [J] (exact, base translation eliminated). q, qd: (n_dof,).
        """
    def mass_matrix(self, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        Mass matrix D(q), (n_dof, n_dof), symmetric positive definite [kg m^2, kg m, kg].
        q: (n_dof,) = (th0, th1, th2, eta_1..eta_n) [rad, m].
        """
    def modal_analysis(self, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], joints: str = 'free') -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"], typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]]:
        """
        (frequencies (n,) [rad/s], mode shapes (n, n) in eta space as columns) of the linearisation about q at
        rest. joints: 'free', 'locked' (joints 1-2) or 'clamped' (base attitude too). q: (n_dof,).
        """
    def potential_energy(self, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> float:
        """
        Elastic energy U = eta^T K eta / 2 [J]. q: (n_dof,).
        """
    def reduced_dynamics(self, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 3]"], typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]]:
        """
        (D_req (3, 3) [kg m^2], C_req (3,) [N m]) with D_req th'' + C_req = tau exactly
        (the flexible rows eliminated). q, qd: (n_dof,).
        """
    def step(self, q: typing.Any, qd: typing.Any, tau: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], dt: typing.SupportsFloat | typing.SupportsIndex, integrator: str = 'rk4', rho_inf: typing.SupportsFloat | typing.SupportsIndex = 1.0) -> None:
        """
        Advance q, qd ((n_dof,) float64 arrays, modified in place) by dt [s] with tau (3,) [N m] held;
        integrator 'rk4', 'semi_implicit_euler' or 'generalized_alpha' (rho_inf: its spectral radius at
        infinite frequency in [0, 1], 1 = no numerical dissipation). RuntimeError with the status when the
        state would become non-finite or the implicit iteration does not converge (q, qd unchanged).
        """
    @property
    def damping(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        (n, n) [N m s] modal damping matrix
        """
    @property
    def n_dof(self) -> int:
        """
        3 + n
        """
    @property
    def n_modes(self) -> int:
        """
        assumed modes n
        """
    @property
    def shape_first_moment(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        (n,) [m^2] int x phi_i dx
        """
    @property
    def shape_gram(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        (n, n) [m] int phi_i phi_j dx
        """
    @property
    def shape_integral(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        (n,) [m] int phi_i dx
        """
    @property
    def stiffness(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        (n, n) [N m] K_ij = EI int phi_i'' phi_j'' dx
        """
    @property
    def total_mass(self) -> float:
        """
        [kg] m0 + m1 + rho l2 + tip_mass
        """
    @property
    def wavenumbers(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        (n,) [rad/m] cantilever wavenumbers b_i (NaN for other families)
        """
class DesiredTrajectory:
    """
    Desired joint-space trajectory th_d(t) = (th0d, th1d, th2d) with derivatives.
    """
    @staticmethod
    def constant(position: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> DesiredTrajectory:
        ...
    @staticmethod
    def paper() -> DesiredTrajectory:
        """
        th0d = 0, th1d = cos(pi t/3) + pi/3, th2d = sin(pi t/3) - pi/3.
        """
    @staticmethod
    def quintic(start: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], goal: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], t_start: typing.SupportsFloat | typing.SupportsIndex, duration: typing.SupportsFloat | typing.SupportsIndex) -> DesiredTrajectory:
        """
        Rest-to-rest quintic from start to goal over [t_start, t_start + duration], held outside.
        """
    @staticmethod
    def sinusoid(offset: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], amplitude: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], angular_frequency: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], phase: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> DesiredTrajectory:
        """
        th = offset + amplitude * sin(angular_frequency * t + phase), per axis (3-vectors).
        """
    @staticmethod
    def table(time: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], position: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], velocity: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], acceleration: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> DesiredTrajectory:
        """
        Knots time (N,), position/velocity/acceleration (N, 3); quintic Hermite per segment, the end knots' positions held outside [time[0], time[-1]].
        """
    def __init__(self) -> None:
        """
        The paper's trajectory (same as DesiredTrajectory.paper()).
        """
    def __repr__(self) -> str:
        ...
    def evaluate(self, t: typing.SupportsFloat | typing.SupportsIndex) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"], typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"], typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]]:
        """
        (position, velocity, acceleration) at time t, each of shape (3,).
        """
    def sample(self, t: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"], typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"], typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]]:
        """
        (position, velocity, acceleration), each (len(t), 3), at the times t.
        """
    @property
    def constant_position(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [rad] the held position (kind 'constant')
        """
    @property
    def kind(self) -> str:
        """
        'sinusoid', 'constant', 'quintic' or 'table' (the paper's is a sinusoid)
        """
    @property
    def quintic_spec(self) -> dict:
        """
        dict of (3,) start, goal [rad], t_start, duration [s] (kind 'quintic')
        """
    @property
    def sinusoid_spec(self) -> dict:
        """
        dict of (3,) offset [rad], amplitude [rad], angular_frequency [rad/s], phase [rad]
        """
    @property
    def table_spec(self) -> dict:
        """
        dict of time (N,) [s], position, velocity, acceleration (N, 3) [rad, rad/s, rad/s^2] (kind 'table')
        """
class NominalModelConfig:
    """
    Controller's model: D0 = mass_scale D_req(params), C0 = bias_scale C_req(params).
    """
    def __init__(self) -> None:
        """
        The paper's uncertainty: the plant's parameters, scales 0.9.
        """
    @property
    def bias_scale(self) -> float:
        """
        s_C in C0 = s_C C_req
        """
    @bias_scale.setter
    def bias_scale(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def mass_scale(self) -> float:
        """
        s_D in D0 = s_D D_req
        """
    @mass_scale.setter
    def mass_scale(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def params(self) -> PlantParamsCpp:
        """
        PlantParamsCpp the controller believes
        """
    @params.setter
    def params(self, arg0: PlantParamsCpp) -> None:
        ...
class RbfConfig:
    """
    Gaussian RBF network and its weight law (see rbf_network.hpp).
    """
    def __init__(self) -> None:
        """
        Defaults of rbf_network.hpp (no nodes until configured).
        """
    @property
    def P(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        6x6 solution of P A + A^T P = -Q, A = [[0, I], [-kp, -kv]].
        """
    @P.setter
    def P(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def bound(self) -> str:
        """
        'none', 'projection' or 'sigma'.
        """
    @bound.setter
    def bound(self, arg1: str) -> None:
        ...
    @property
    def centres(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        (n_nodes, n_inputs) centres in scaled input units.
        """
    @centres.setter
    def centres(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def gamma(self) -> float:
        """
        adaptation gain of W' = gamma alpha x^T P B
        """
    @gamma.setter
    def gamma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def initial_weights(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        (n_nodes, 3) or empty (zero).
        """
    @initial_weights.setter
    def initial_weights(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def input_indices(self) -> list[int]:
        """
        Indices into X = (th, th', th'', eta, eta', e_r, e_r') (length 15 + 2n), in order.
        """
    @input_indices.setter
    def input_indices(self, arg0: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex]) -> None:
        ...
    @property
    def input_offset(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        Per selected input (empty = 0): X_scaled = (X - input_offset) / input_scale.
        """
    @input_offset.setter
    def input_offset(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def input_scale(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        Per selected input, > 0 (empty = 1).
        """
    @input_scale.setter
    def input_scale(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def max_weight_norm(self) -> float:
        """
        ||W||_F bound of the projection (bound = 'projection')
        """
    @max_weight_norm.setter
    def max_weight_norm(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def n_nodes(self) -> int:
        """
        hidden nodes
        """
    @n_nodes.setter
    def n_nodes(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def normalized_update(self) -> bool:
        """
        step(): W += T W' / (1 + T gamma |alpha|^2 |P B|) instead of W += T W'
        """
    @normalized_update.setter
    def normalized_update(self, arg0: bool) -> None:
        ...
    @property
    def sigma(self) -> float:
        """
        sigma-modification gain (bound = 'sigma')
        """
    @sigma.setter
    def sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def widths(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        (n_nodes,) sigma_j > 0.
        """
    @widths.setter
    def widths(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
class RbfNetwork:
    """
    The RBF network on its own (for tests and analysis).
    """
    def __init__(self, config: RbfConfig, n_modes: typing.SupportsInt | typing.SupportsIndex) -> None:
        """
        ValueError naming the field when config does not fit n_modes.
        """
    def activations(self, X: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        alpha(X), (n_nodes,), for the full feature vector X (15 + 2n,).
        """
    def output(self, W: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], X: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        f_hat = W^T alpha(X), (3,) [rad/s^2]; W: (n_nodes, 3), X: (15 + 2n,).
        """
    def weight_derivative(self, x: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], W: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], X: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        W' (n_nodes, 3) [1/s] for x = (e_r, e_r') (6,) [rad, rad/s], W (n_nodes, 3), X (15 + 2n,).
        """
    @property
    def initial_weights(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        (n_nodes, 3) W at reset
        """
    @property
    def n_features(self) -> int:
        """
        length of X = 15 + 2n
        """
    @property
    def n_inputs(self) -> int:
        """
        selected inputs
        """
    @property
    def n_nodes(self) -> int:
        """
        hidden nodes
        """
class HybridConfig:
    """
    Hybrid trajectory: e_h'' + a e_h' + b e_h = F, F = -K_F z.
    """
    def __init__(self) -> None:
        """
        Disabled, a = 1, b = 50 (the paper's).
        """
    def set_gain_schedule(self, theta1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], theta2: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], gains: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        """
        K_F per grid node over (th1, th2), bilinearly interpolated at the measured joint angles.
        """
    @property
    def K_F(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        (3, 2n + 6) LQR gain, z = (eta, e, eta', e').
        """
    @K_F.setter
    def K_F(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def a(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [1/s] command-generator damping (diagonal)
        """
    @a.setter
    def a(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def b(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [1/s^2] command-generator stiffness (diagonal)
        """
    @b.setter
    def b(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def enabled(self) -> bool:
        """
        hybrid trajectory on/off
        """
    @enabled.setter
    def enabled(self, arg0: bool) -> None:
        ...
    @property
    def schedule_theta1(self) -> list[float]:
        """
        [rad] gain-schedule axis of th1 (empty: none)
        """
    @property
    def schedule_theta2(self) -> list[float]:
        """
        [rad] gain-schedule axis of th2 (empty: none)
        """
class SafetyConfig:
    """
    What Controller.step checks around every structure's law: sample time, plausibility bounds, torque clip, tracking monitor (inf = no bound).
    """
    def __init__(self) -> None:
        """
        No bounds; time tolerance 0.25 periods.
        """
    @property
    def angle_bound(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) per axis th0, th1, th2 (angle [rad], rate [rad/s], torque limit [N m])
        """
    @angle_bound.setter
    def angle_bound(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def diverged_error(self) -> float:
        """
        [rad] diverged above (any time)
        """
    @diverged_error.setter
    def diverged_error(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def diverged_torque(self) -> float:
        """
        [N m] diverged when the demand exceeds it
        """
    @diverged_torque.setter
    def diverged_torque(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def modal_bound(self) -> float:
        """
        [m] |eta_j| above: implausible measurement
        """
    @modal_bound.setter
    def modal_bound(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def modal_rate_bound(self) -> float:
        """
        [m/s] |eta_j'| above: implausible
        """
    @modal_rate_bound.setter
    def modal_rate_bound(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def rate_bound(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) per axis th0, th1, th2 (angle [rad], rate [rad/s], torque limit [N m])
        """
    @rate_bound.setter
    def rate_bound(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def t_settle(self) -> float:
        """
        [s] from the first sample
        """
    @t_settle.setter
    def t_settle(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def time_tolerance(self) -> float:
        """
        [periods] in (0, 0.5]
        """
    @time_tolerance.setter
    def time_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def torque_limit(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) per axis th0, th1, th2 (angle [rad], rate [rad/s], torque limit [N m])
        """
    @torque_limit.setter
    def torque_limit(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def tracking_error(self) -> float:
        """
        [rad] tracking lost above, after t_settle
        """
    @tracking_error.setter
    def tracking_error(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class ObserverLqrConfig:
    """
    Sampled-data flight structure: disturbance observer + discrete integral LQR at a fixed period (see observer_lqr.hpp).
    """
    def __init__(self) -> None:
        """
        T = 1 ms, no gains yet, L = 1, prediction nominal_now (fill K from flexspace design or a controller file).
        """
    def set_gain(self, K: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        """
        One (3, 2n + 9) gain used at every configuration.
        """
    def set_gain_schedule(self, theta1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], theta2: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], gains: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        """
        K per grid node over (th1, th2), bilinearly interpolated at the measured joint angles.
        """
    @property
    def K(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        every gain, flat: node-major, each 3 x (2n + 9) row-major
        """
    @property
    def observer_gain(self) -> float:
        """
        L in (0, 1]
        """
    @observer_gain.setter
    def observer_gain(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def period(self) -> float:
        """
        [s] the control period the gains were designed for
        """
    @period.setter
    def period(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def prediction(self) -> str:
        """
        what the observer compares the measured mean acceleration with
        """
    @prediction.setter
    def prediction(self, arg1: str) -> None:
        ...
    @property
    def schedule_theta1(self) -> list[float]:
        """
        [rad] gain-schedule axis of th1 (empty: none)
        """
    @property
    def schedule_theta2(self) -> list[float]:
        """
        [rad] gain-schedule axis of th2 (empty: none)
        """
class OutputFeedbackCheckRecord:
    """
    What an output-feedback design was checked against (recorded in the file).
    """
    def __init__(self) -> None:
        """
        Nothing checked yet (plant_n_modes = 0).
        """
    @property
    def cases(self) -> int:
        """
        plants checked (nominal + uncertainty corners)
        """
    @cases.setter
    def cases(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def delay(self) -> float:
        """
        [s] torque delay of the check
        """
    @delay.setter
    def delay(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def plant_n_modes(self) -> int:
        """
        modes of the truth model (0 = none)
        """
    @plant_n_modes.setter
    def plant_n_modes(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def relative_uncertainty(self) -> float:
        """
        m1, EI, rho each +- this fraction
        """
    @relative_uncertainty.setter
    def relative_uncertainty(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def tip_mass_max(self) -> float:
        """
        [kg]
        """
    @tip_mass_max.setter
    def tip_mass_max(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def tip_mass_min(self) -> float:
        """
        [kg]
        """
    @tip_mass_min.setter
    def tip_mass_min(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def worst_late_error(self) -> float:
        """
        [rad] of the nonlinear runs
        """
    @worst_late_error.setter
    def worst_late_error(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def worst_radius(self) -> float:
        """
        largest one-period spectral radius
        """
    @worst_radius.setter
    def worst_radius(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class OutputFeedbackConfig:
    """
    Output-feedback flight structure: Kalman filter + integral LQR on torque + inverse-dynamics feed-forward (see output_feedback.hpp).
    """
    def __init__(self) -> None:
        """
        T = 1 ms, no gauges, no design matrices yet (fill them from flexspace.output_feedback).
        """
    @property
    def Ad(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        design matrix (flat as one row when read; set from its 2-D array, row-major)
        """
    @Ad.setter
    def Ad(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def Bd(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        design matrix (flat as one row when read; set from its 2-D array, row-major)
        """
    @Bd.setter
    def Bd(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def Bf(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        design matrix (flat as one row when read; set from its 2-D array, row-major)
        """
    @Bf.setter
    def Bf(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def K(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        design matrix (flat as one row when read; set from its 2-D array, row-major)
        """
    @K.setter
    def K(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def L(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        design matrix (flat as one row when read; set from its 2-D array, row-major)
        """
    @L.setter
    def L(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def check(self) -> OutputFeedbackCheckRecord:
        """
        OutputFeedbackCheckRecord
        """
    @check.setter
    def check(self, arg0: OutputFeedbackCheckRecord) -> None:
        ...
    @property
    def design_point(self) -> tuple[float, float]:
        """
        (th1, th2) [rad] where Ad, Bd, Bf were linearized (nan = not recorded; the reader then cannot compare them with the nominal plant)
        """
    @design_point.setter
    def design_point(self, arg1: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(2)"]) -> None:
        ...
    @property
    def gauges(self) -> list[float]:
        """
        [m from joint 2] strain-gauge stations
        """
    @gauges.setter
    def gauges(self, arg0: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex]) -> None:
        ...
    @property
    def period(self) -> float:
        """
        [s] control period of the design
        """
    @period.setter
    def period(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def region(self) -> tuple[float, float, float, float]:
        """
        (th1_min, th1_max, th2_min, th2_max) [rad]: where the gains were checked
        """
    @region.setter
    def region(self, arg1: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(4)"]) -> None:
        ...
    @property
    def torque_limit(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [N m] the limits the step clips to (inf = none)
        """
    @torque_limit.setter
    def torque_limit(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def torque_rate_limit(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [N m/s] (inf = none)
        """
    @torque_rate_limit.setter
    def torque_rate_limit(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
class ControllerConfig:
    """
    Computed torque + optional RBF compensation + optional hybrid.
    """
    def __init__(self) -> None:
        """
        Computed torque on the paper's nominal model, kp = 1, kv = 3.
        """
    @property
    def hybrid(self) -> HybridConfig:
        """
        HybridConfig
        """
    @hybrid.setter
    def hybrid(self, arg0: HybridConfig) -> None:
        ...
    @property
    def kp(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [1/s^2] proportional gains of e'' + kv e' + kp e = 0
        """
    @kp.setter
    def kp(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def kv(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [1/s] derivative gains
        """
    @kv.setter
    def kv(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def nominal(self) -> NominalModelConfig:
        """
        NominalModelConfig
        """
    @nominal.setter
    def nominal(self, arg0: NominalModelConfig) -> None:
        ...
    @property
    def observer_lqr(self) -> ObserverLqrConfig:
        """
        ObserverLqrConfig (structure 'observer_lqr')
        """
    @observer_lqr.setter
    def observer_lqr(self, arg0: ObserverLqrConfig) -> None:
        ...
    @property
    def output_feedback(self) -> OutputFeedbackConfig:
        """
        OutputFeedbackConfig (structure 'output_feedback')
        """
    @output_feedback.setter
    def output_feedback(self, arg0: OutputFeedbackConfig) -> None:
        ...
    @property
    def rbf(self) -> RbfConfig:
        """
        RbfConfig
        """
    @rbf.setter
    def rbf(self, arg0: RbfConfig) -> None:
        ...
    @property
    def safety(self) -> SafetyConfig:
        """
        SafetyConfig: what step() checks around the law
        """
    @safety.setter
    def safety(self, arg0: SafetyConfig) -> None:
        ...
    @property
    def start_blend_time(self) -> float:
        """
        [s] smooth start (quintic blend from the first measured state to th_d); 0 = off; step() only
        """
    @start_blend_time.setter
    def start_blend_time(self, arg1: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def structure(self) -> str:
        """
        'paper' (computed torque [+ RBF] [+ hybrid]), 'observer_lqr' (sampled-data flight structure) or 'output_feedback' (Kalman filter on sensor outputs + integral LQR on torque)
        """
    @structure.setter
    def structure(self, arg1: str) -> None:
        ...
    @property
    def trajectory(self) -> DesiredTrajectory:
        """
        DesiredTrajectory
        """
    @trajectory.setter
    def trajectory(self, arg0: DesiredTrajectory) -> None:
        ...
    @property
    def use_rbf(self) -> bool:
        """
        RBF compensation on/off
        """
    @use_rbf.setter
    def use_rbf(self, arg0: bool) -> None:
        ...
class Controller:
    """
    The control law on measured (q, q'); holds W, e_h, e_h'.
    """
    def __init__(self, config: ControllerConfig, n_modes: typing.SupportsInt | typing.SupportsIndex) -> None:
        """
        Sizes every workspace (the only allocation); ValueError naming the field when config is invalid.
        """
    def evaluate(self, t: typing.SupportsFloat | typing.SupportsIndex, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qdd_estimate: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> dict:
        """
        Evaluate the law with the internal state (not advanced); a dict of every signal and the state derivatives dW, deh (= e_h'), dehd (= e_h'').
        """
    def reset(self) -> None:
        """
        W = initial weights, e_h = e_h' = 0.
        """
    def step(self, t: typing.SupportsFloat | typing.SupportsIndex, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qdd_estimate: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], dt: typing.SupportsFloat | typing.SupportsIndex) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        Evaluate, then advance W (explicit Euler) and e_h, e_h' (semi-implicit Euler) by dt; returns tau.
        """
    def step_into(self, tau_out: typing.Any, t: typing.SupportsFloat | typing.SupportsIndex, q: typing.Any, qd: typing.Any, qdd_estimate: typing.Any, dt: typing.SupportsFloat | typing.SupportsIndex) -> None:
        """
        As step, writing tau into tau_out (writable float64 (3,)) without allocating outputs.
        """
    def step_measurement(self, measurement: ..., dt: typing.SupportsFloat | typing.SupportsIndex) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        The flight entry on sensor outputs: q = (angle, eta), q' = (rate, eta') with the first n_modes entries of the measurement's modal oracle, zeros without it; th'' for the RBF by the backward difference of the measured rates. Returns tau.
        """
    def step_sensors(self, t: typing.SupportsFloat | typing.SupportsIndex, angle: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], rate: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], curvature: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], dt: typing.SupportsFloat | typing.SupportsIndex, reference: typing.Any = None) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        The flight step from sensor outputs (angles, rates, gauge curvatures at t); with reference = (r, r', r'') at t the caller's reference replaces the file's trajectory. Returns the torque to apply from the next sample on.
        """
    @property
    def eh(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [rad] command-generator state e_h (th_h = th_d + e_h)
        """
    @eh.setter
    def eh(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def ehd(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [rad/s] e_h'
        """
    @ehd.setter
    def ehd(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def last_output(self) -> dict:
        """
        Signals of the last step: tau, e, er, th_d, th_ref, f_hat.
        """
    @property
    def n_dof(self) -> int:
        """
        3 + n
        """
    @property
    def n_modes(self) -> int:
        """
        assumed modes n of the nominal model
        """
    @property
    def packed_state(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        Every internal state as one vector (W row-major, e_h, e_h', xi, d_hat, rate_prev, acc_prev, tau_prev, blend_e0, blend_ed0, samples, t_first, t_next, monitor; then output feedback's x_pred, p_flight, g_flight): for linearizing the sampled closed loop.
        """
    @packed_state.setter
    def packed_state(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def rbf_activations(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        alpha of the last evaluation (n_nodes,); empty without RBF
        """
    @property
    def weights(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        RBF weights (n_nodes, 3); (0, 3) without RBF.
        """
    @weights.setter
    def weights(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
class Measurement:
    """
    What a flight controller is given at one sample (measurement.hpp).
    """
    def __init__(self) -> None:
        """
        An empty sample: zero angles and rates, no gauge, no accelerometer, no modal oracle.
        """
    @property
    def angle(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [rad] th0, th1, th2
        """
    @angle.setter
    def angle(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def curvature(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        (gauges,) [1/m] u'' at the strain gauges
        """
    @curvature.setter
    def curvature(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def eta(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        [m] the modal oracle (empty: none)
        """
    @eta.setter
    def eta(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def eta_rate(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        [m/s] the modal oracle's rates (empty: none)
        """
    @eta_rate.setter
    def eta_rate(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def has_tip_acceleration(self) -> bool:
        """
        whether tip_acceleration was measured
        """
    @has_tip_acceleration.setter
    def has_tip_acceleration(self, arg0: bool) -> None:
        ...
    @property
    def rate(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [rad/s]
        """
    @rate.setter
    def rate(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def t(self) -> float:
        """
        [s] sample instant
        """
    @t.setter
    def t(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def tip_acceleration(self) -> float:
        """
        [m/s^2] along n(phi2)
        """
    @tip_acceleration.setter
    def tip_acceleration(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class SensorConfig:
    """
    The sensor model of the sampled closed loop (sensors.hpp).
    """
    def __init__(self) -> None:
        """
        Ideal sensors: the plant's state as it is, with the modal oracle.
        """
    def ideal(self) -> bool:
        """
        True when the controller gets the plant state as it is
        """
    @property
    def angle_noise_std(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [rad]
        """
    @angle_noise_std.setter
    def angle_noise_std(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def encoder_quantum(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [rad] encoder resolution per axis (0 = none)
        """
    @encoder_quantum.setter
    def encoder_quantum(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def modal_oracle(self) -> bool:
        """
        hand the plant's eta, eta' over (idealised)
        """
    @modal_oracle.setter
    def modal_oracle(self, arg0: bool) -> None:
        ...
    @property
    def rate_noise_std(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [rad/s] gyro noise
        """
    @rate_noise_std.setter
    def rate_noise_std(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def rate_source(self) -> str:
        """
        'gyro' (true rate + noise) or 'encoder_difference' (backward difference of the quantised angles)
        """
    @rate_source.setter
    def rate_source(self, arg1: str) -> None:
        ...
    @property
    def seed(self) -> int:
        """
        seed of the sensor noise
        """
    @seed.setter
    def seed(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def strain_gauges(self) -> list[float]:
        """
        [m from joint 2] gauge stations
        """
    @strain_gauges.setter
    def strain_gauges(self, arg0: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex]) -> None:
        ...
    @property
    def strain_noise_std(self) -> float:
        """
        [1/m]
        """
    @strain_noise_std.setter
    def strain_noise_std(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def tip_acceleration_noise_std(self) -> float:
        """
        [m/s^2]
        """
    @tip_acceleration_noise_std.setter
    def tip_acceleration_noise_std(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def tip_accelerometer(self) -> bool:
        """
        measure the tip's inertial acceleration along the link normal n(phi2)
        """
    @tip_accelerometer.setter
    def tip_accelerometer(self, arg0: bool) -> None:
        ...
class Sensors:
    """
    The sensor model on its own, for tests and studies (sensors.hpp).
    """
    def __init__(self, plant_params: PlantParamsCpp, config: SensorConfig, period: typing.SupportsFloat | typing.SupportsIndex) -> None:
        """
        ValueError naming the field when the config is invalid.
        """
    def reset(self) -> None:
        """
        Back to the seed, no previous sample.
        """
    def sample(self, t: typing.SupportsFloat | typing.SupportsIndex, q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qdd: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> Measurement:
        """
        One sample of the plant state: a Measurement.
        """
class ActuatorConfig:
    """
    The joint drives of the sampled closed loop (closed_loop.hpp).
    """
    def __init__(self) -> None:
        """
        Pass-through: no limit, no lag, no delay.
        """
    @property
    def bandwidth(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [rad/s] first-order lag (inf = none)
        """
    @bandwidth.setter
    def bandwidth(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def delay(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [s] from the sample to the torque acting, a multiple of dt
        """
    @delay.setter
    def delay(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def torque_limit(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [N m] (inf = none)
        """
    @torque_limit.setter
    def torque_limit(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
    @property
    def torque_rate_limit(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        (3,) [N m/s] (inf = none)
        """
    @torque_rate_limit.setter
    def torque_rate_limit(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
class SimulationConfig:
    """
    Closed-loop run settings (see closed_loop.hpp).
    """
    def __init__(self) -> None:
        """
        Defaults of closed_loop.hpp: 8 s at dt = 1 ms, RK4, continuous mode.
        """
    @property
    def acceleration_source(self) -> str:
        """
        th'' fed to the RBF: 'previous' or 'finite_difference' (docs/conventions.md, E7)
        """
    @acceleration_source.setter
    def acceleration_source(self, arg1: str) -> None:
        ...
    @property
    def actuators(self) -> ActuatorConfig:
        """
        ActuatorConfig (sampled mode)
        """
    @actuators.setter
    def actuators(self, arg0: ActuatorConfig) -> None:
        ...
    @property
    def control_period(self) -> float:
        """
        [s] controller period (sampled mode), a multiple of dt
        """
    @control_period.setter
    def control_period(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def dt(self) -> float:
        """
        [s] plant step
        """
    @dt.setter
    def dt(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def duration(self) -> float:
        """
        [s] simulated time
        """
    @duration.setter
    def duration(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def integrator(self) -> str:
        """
        'rk4', 'semi_implicit_euler' or 'generalized_alpha'
        """
    @integrator.setter
    def integrator(self, arg1: str) -> None:
        ...
    @property
    def max_abs_state(self) -> float:
        """
        divergence guard on max |q|, |q'|
        """
    @max_abs_state.setter
    def max_abs_state(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_abs_torque(self) -> float:
        """
        [N m] divergence guard on max |tau|
        """
    @max_abs_torque.setter
    def max_abs_torque(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_energy(self) -> float:
        """
        [J] divergence guard on T + U
        """
    @max_energy.setter
    def max_energy(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def mode(self) -> str:
        """
        'continuous' (the law at every integrator stage) or 'sampled' (torque held over control_period)
        """
    @mode.setter
    def mode(self, arg1: str) -> None:
        ...
    @property
    def noise_angle_std(self) -> float:
        """
        [rad] measured angle noise std
        """
    @noise_angle_std.setter
    def noise_angle_std(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def noise_modal_rate_std(self) -> float:
        """
        [m/s] measured eta' noise std
        """
    @noise_modal_rate_std.setter
    def noise_modal_rate_std(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def noise_modal_std(self) -> float:
        """
        [m] measured eta noise std
        """
    @noise_modal_std.setter
    def noise_modal_std(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def noise_rate_std(self) -> float:
        """
        [rad/s] measured rate noise std
        """
    @noise_rate_std.setter
    def noise_rate_std(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def noise_seed(self) -> int:
        """
        seed of the sensor noise
        """
    @noise_seed.setter
    def noise_seed(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def quantization_angle(self) -> float:
        """
        [rad] encoder resolution (0 = none)
        """
    @quantization_angle.setter
    def quantization_angle(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def quantization_rate(self) -> float:
        """
        [rad/s] rate resolution (0 = none)
        """
    @quantization_rate.setter
    def quantization_rate(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def record_every(self) -> int:
        """
        record one sample every N plant steps
        """
    @record_every.setter
    def record_every(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def rho_inf(self) -> float:
        """
        generalized_alpha: spectral radius at infinite frequency in [0, 1] (1: no dissipation)
        """
    @rho_inf.setter
    def rho_inf(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def sensors(self) -> SensorConfig:
        """
        SensorConfig (sampled mode)
        """
    @sensors.setter
    def sensors(self, arg0: SensorConfig) -> None:
        ...
    @property
    def torque_saturation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        [N m] per-axis limit (inf = none).
        """
    @torque_saturation.setter
    def torque_saturation(self, arg1: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        ...
class ClosedLoop:
    """
    Plant + controller stepped together (continuous or sampled-data).
    """
    def __init__(self, plant_params: PlantParamsCpp, controller_config: ControllerConfig, sim_config: SimulationConfig) -> None:
        """
        Plant, controller and settings; every workspace sized here. ValueError naming a bad field.
        """
    def record(self) -> dict:
        """
        The record so far, as run() returns it.
        """
    def reset(self, q0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        """
        Plant state (q0, qd0) ((n_dof,) each) at t = 0, controller reset, record cleared.
        """
    def run(self, q0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> dict:
        """
        Reset to (q0, qd0) at t = 0 and run the whole duration in C++ (GIL released). Returns a dict of arrays t (N,), q, qd (N, n_dof), tau, th_d, th_h, e, f_hat, F (N, 3), weight_norm (N,) and status ('' if ok), steps_completed, t_stop, wall_time_s (the C++ loop's time). On failure the rows up to it are kept.
        """
    def run_with(self, step: typing.Any, reset: typing.Any, name: str, q0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], qd0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> dict:
        """
        As run, sampled mode, with a Python controller in the built-in one's place: step(t, measurement) -> (3,) torques, called once per control period with the GIL taken for the call only (measurement: a copy of the Measurement), reset() (or None) first. The dict adds controller_error (why the controller stopped the run, '' if it did not) and controller_exception (what it raised, or None).
        """
    def step(self) -> None:
        """
        One plant step of dt; RuntimeError with the status text on failure.
        """
    @property
    def measurement(self) -> Measurement:
        """
        the last Measurement the controller was given (sampled mode)
        """
    @property
    def model_modes(self) -> int:
        """
        modal coordinates of the controller's model
        """
    @property
    def n_dof(self) -> int:
        """
        3 + n
        """
    @property
    def plant_modes(self) -> int:
        """
        modal coordinates of the plant
        """
    @property
    def q(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        (n_dof,) current state q
        """
    @property
    def qd(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        (n_dof,) current q'
        """
    @property
    def saturated_steps(self) -> int:
        """
        plant steps with a limit active
        """
    @property
    def status(self) -> str:
        """
        '' while ok, else why the run stopped
        """
    @property
    def steps(self) -> int:
        """
        plant steps done
        """
    @property
    def steps_per_control(self) -> int:
        """
        plant steps per control period
        """
    @property
    def t(self) -> float:
        """
        [s] current time
        """
    @property
    def tau(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        Last commanded torque (before saturation).
        """
    @property
    def total_steps(self) -> int:
        """
        plant steps of the whole duration
        """
def cantilever_root(i: typing.SupportsInt | typing.SupportsIndex) -> float:
    """
    z_i = b_i l2, the i-th root (i >= 1) of 1 + cos z cosh z = 0 (dimensionless).
    """
def load_controller_config(path: str) -> ControllerConfig:
    """
    Read a controller configuration file exactly as a flight build does (ValueError naming the key and line on any defect).
    """
def parse_controller_config(text: str, source: str = '<string>') -> ControllerConfig:
    """
    As load_controller_config, from the file's text.
    """
def read_controller_config(path: str) -> tuple[str, str, typing.Any]:
    """
    The no-exceptions entry point a flight build calls: (status, message, config or None); status is 'ok' or the C++ status text, message the reader's refusal.
    """
def run_batch(items: list, threads: typing.SupportsInt | typing.SupportsIndex = 1, t_settle: typing.SupportsFloat | typing.SupportsIndex = 4.0, t_late: typing.SupportsFloat | typing.SupportsIndex = 7.0) -> dict:
    """
    Run closed loops on C++ threads (GIL released). items: list of (PlantParamsCpp, ControllerConfig,
    SimulationConfig, q0 (n_dof,), qd0 (n_dof,)). Returns a dict of per-run arrays: status (list of str),
    t_stop (N,) [s], tracking_error_after (N, 3) [rad] (max |e| for t >= t_settle [s]), peak_torque (N, 3)
    [N m], peak_torque_command (N, 3) [N m] (commanded, before any limit), saturated_fraction (N,) (of the plant
    steps, with a torque or rate limit active), deflection_late (N, MAX_MODES) [m] (max |eta| for t >= t_late [s]),
    energy_used (N,) [J].
    """
def save_controller_config(config: ControllerConfig, path: str) -> None:
    """
    Write the file with the C++ writer (atomic: temporary file, then rename).
    """
def shape_function(family: ShapeFamily, i: typing.SupportsInt | typing.SupportsIndex, l2: typing.SupportsFloat | typing.SupportsIndex, x: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], derivative: typing.SupportsInt | typing.SupportsIndex = 0) -> numpy.typing.NDArray[numpy.float64]:
    """
    phi_i(x) or its derivative (0..4) for shape family `family` on a link of length l2 [m], at the
    abscissae x [m] (array of any shape; the result has that shape; phi is dimensionless, its k-th
    derivative in 1/m^k).
    """
def validation_error(arg0: PlantParamsCpp) -> str:
    """
    validation_error(params) -> str: empty if the PlantParamsCpp is valid, else a message naming the field.
    """
MAX_MODES: int = 12
MAX_STRAIN_GAUGES: int = 8
eigen_source: str = 'system /usr/include/eigen3'
eigen_version: str = '3.4.0'
