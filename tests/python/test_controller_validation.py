"""Every controller / simulation configuration error names the field (and the value)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from flexspace import _core


def P_paper():
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.eye(3), -3.0 * np.eye(3)]])
    return scipy.linalg.solve_continuous_lyapunov(A.T, -50.0 * np.eye(6))


def rbf_config():
    cfg = _core.ControllerConfig()
    cfg.use_rbf = True
    r = cfg.rbf  # reference into cfg: edits below change cfg.rbf
    r.n_nodes = 5
    r.input_indices = [0, 1, 2]
    r.centres = np.zeros((5, 3))
    r.widths = np.ones(5)
    r.P = P_paper()
    return cfg


def hybrid_config():
    cfg = _core.ControllerConfig()
    cfg.hybrid.enabled = True
    cfg.hybrid.K_F = np.zeros((3, 10))
    return cfg


def test_valid_configs_construct():
    for cfg in (_core.ControllerConfig(), rbf_config(), hybrid_config()):
        _core.Controller(cfg, 2)
    assert rbf_config().rbf.n_nodes == 5  # nested configs are edited in place


def edit(factory, path, value):
    cfg = factory()
    obj = cfg
    *parents, last = path.split(".")
    for p in parents:
        obj = getattr(obj, p)
    setattr(obj, last, value)
    return cfg


CASES = [
    # (factory, attribute path, value, expected message)
    (_core.ControllerConfig, "kp", np.array([1.0, -1.0, 1.0]), r"ControllerConfig.kp\[1\] = -1 must be positive"),
    (_core.ControllerConfig, "kv", np.array([0.0, 1.0, 1.0]), r"ControllerConfig.kv\[0\] = 0 must be positive"),
    (_core.ControllerConfig, "nominal.mass_scale", 0.0, r"NominalModelConfig.mass_scale = 0 must be positive"),
    (_core.ControllerConfig, "nominal.bias_scale", float("nan"), r"NominalModelConfig.bias_scale = nan"),
    (_core.ControllerConfig, "nominal.params.m1", -2.0, r"ControllerConfig.nominal: .*PlantParams.m1 = -2"),
    (_core.ControllerConfig, "nominal.params.n_modes", 3, r"ControllerConfig.nominal.params.n_modes = 3 must equal"),
    (rbf_config, "rbf.n_nodes", 0, r"ControllerConfig.rbf: RbfConfig.n_nodes = 0"),
    (rbf_config, "rbf.n_nodes", 513, r"RbfConfig.n_nodes = 513 must be in 1..512"),
    (rbf_config, "rbf.input_indices", [], r"RbfConfig.input_indices is empty"),
    (rbf_config, "rbf.input_indices", [0, 1, 19], r"RbfConfig.input_indices\[2\] = 19 is out of range 0..18"),
    (
        rbf_config,
        "rbf.input_offset",
        np.zeros(2),
        r"RbfConfig.input_offset has 2 entries, expected len\(input_indices\) = 3",
    ),
    (rbf_config, "rbf.input_scale", np.array([1.0, -1.0, 1.0]), r"RbfConfig.input_scale\[1\] = -1 must be positive"),
    (rbf_config, "rbf.centres", np.zeros((4, 3)), r"RbfConfig.centres has 12 entries, expected n_nodes\*n_inputs = 15"),
    (rbf_config, "rbf.widths", np.ones(4), r"RbfConfig.widths has 4 entries, expected n_nodes = 5"),
    (rbf_config, "rbf.widths", np.array([1.0, 1.0, 0.0, 1.0, 1.0]), r"RbfConfig.widths\[2\] = 0 must be positive"),
    (rbf_config, "rbf.gamma", -0.5, r"RbfConfig.gamma = -0.5 must be non-negative"),
    (rbf_config, "rbf.P", np.eye(6) - 2 * np.eye(6), r"RbfConfig.P is not positive definite"),
    (rbf_config, "rbf.P", np.eye(6) + np.eye(6, k=1), r"RbfConfig.P is not symmetric: P\[0\]\[1\]"),
    (
        rbf_config,
        "rbf.initial_weights",
        np.zeros((4, 3)),
        r"RbfConfig.initial_weights has 12 entries, expected n_nodes\*3",
    ),
    (rbf_config, "rbf.bound", "projection", r"RbfConfig.max_weight_norm = 0 must be positive"),
    (rbf_config, "rbf.bound", "sigma", r"RbfConfig.sigma = 0 must be positive"),
    (hybrid_config, "hybrid.K_F", np.zeros((3, 5)), r"HybridConfig.K_F has 15 entries, expected 3\*\(2n\+6\) = 30"),
    (hybrid_config, "hybrid.a", np.array([1.0, 1.0, -1.0]), r"HybridConfig.a\[2\] = -1 must be positive"),
    (hybrid_config, "hybrid.b", np.array([0.0, 1.0, 1.0]), r"HybridConfig.b\[0\] = 0 must be positive"),
]


@pytest.mark.parametrize("factory, path, value, message", CASES, ids=[f"{c[1]}={c[2]!r}"[:40] for c in CASES])
def test_controller_config_errors_name_the_field(factory, path, value, message):
    cfg = edit(factory, path, value)
    with pytest.raises(ValueError, match=message):
        _core.Controller(cfg, 2)
    # the closed loop reports the same error (a model larger than the plant: in its own words)
    if path == "nominal.params.n_modes":
        message = r"the controller's model has n_modes = 3 but the plant only n_modes = 2"
    with pytest.raises(ValueError, match=message):
        _core.ClosedLoop(_core.PlantParamsCpp(), cfg, _core.SimulationConfig())


def test_disabled_parts_are_not_validated():
    cfg = _core.ControllerConfig()
    cfg.rbf.n_nodes = -3  # use_rbf is off
    cfg.hybrid.K_F = np.zeros((3, 1))  # hybrid is off
    _core.Controller(cfg, 2)


def test_nonfinite_K_F_entry_named():
    cfg = hybrid_config()
    K = np.zeros((3, 10))
    cfg.hybrid.K_F = K
    # the binding refuses non-finite arrays on assignment, naming the field
    K[1, 4] = np.inf
    with pytest.raises(ValueError, match=r"HybridConfig.K_F contains inf at flat index 14"):
        cfg.hybrid.K_F = K


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("kp", np.zeros(2), r"ControllerConfig.kp must have shape \(3,\)"),
        ("kv", np.array([1.0, np.nan, 1.0]), r"ControllerConfig.kv\[1\] = nan is not finite"),
    ],
)
def test_binding_checks_arrays_on_assignment(field, value, message):
    cfg = _core.ControllerConfig()
    with pytest.raises(ValueError, match=message):
        setattr(cfg, field, value)


def test_rbf_config_array_assignment_errors():
    r = _core.RbfConfig()
    with pytest.raises(ValueError, match=r"RbfConfig.P must have shape \(6, 6\), got \(5, 5\)"):
        r.P = np.eye(5)
    with pytest.raises(ValueError, match=r"RbfConfig.centres contains nan"):
        r.centres = np.array([[0.0, np.nan]])
    with pytest.raises(ValueError, match=r"RbfConfig.widths must be 1-D"):
        r.widths = np.ones((2, 2))
    with pytest.raises(ValueError, match=r"RbfConfig.initial_weights must have shape \(N, 3\)"):
        r.initial_weights = np.ones((2, 2))
    with pytest.raises(ValueError, match=r"RbfConfig.bound = 'clip' is unknown"):
        r.bound = "clip"
    # round trips
    r.centres = np.arange(6.0).reshape(2, 3)
    r.input_indices = [0, 1, 2]
    np.testing.assert_array_equal(r.centres, np.arange(6.0).reshape(2, 3))
    r.bound = "sigma"
    assert r.bound == "sigma"
    assert r.initial_weights.shape == (0, 3)


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("integrator", "rk5", r"SimulationConfig.integrator = 'rk5' is unknown"),
        ("mode", "discrete", r"SimulationConfig.mode = 'discrete' is unknown"),
        ("acceleration_source", "sensor", r"SimulationConfig.acceleration_source = 'sensor' is unknown"),
        ("torque_saturation", np.ones(2), r"SimulationConfig.torque_saturation must have shape \(3,\)"),
    ],
)
def test_simulation_config_string_and_array_fields(field, value, message):
    s = _core.SimulationConfig()
    with pytest.raises(ValueError, match=message):
        setattr(s, field, value)


@pytest.mark.parametrize(
    "edits, message",
    [
        ({"duration": 0.0}, r"SimulationConfig.duration = 0 must be positive"),
        ({"dt": -1e-3}, r"SimulationConfig.dt = -0.001 must be positive"),
        ({"dt": float("nan")}, r"SimulationConfig.dt = nan"),
        (
            {"mode": "sampled", "control_period": 1.5e-3},
            r"SimulationConfig.control_period = 0.0015 must be an integer multiple",
        ),
        (
            {"mode": "sampled", "control_period": 5e-4},
            r"SimulationConfig.control_period = 0.0005 must be an integer multiple",
        ),
        ({"record_every": 0}, r"SimulationConfig.record_every = 0 must be >= 1"),
        (
            {"torque_saturation": np.array([1.0, 0.0, 1.0])},
            r"SimulationConfig.torque_saturation\[1\] = 0 must be positive",
        ),
        ({"max_abs_state": 0.0}, r"SimulationConfig.max_abs_state = 0 must be positive"),
        ({"max_abs_torque": -1.0}, r"SimulationConfig.max_abs_torque = -1 must be positive"),
    ],
)
def test_simulation_config_errors_name_the_field(edits, message):
    s = _core.SimulationConfig()
    for k, v in edits.items():
        setattr(s, k, v)
    with pytest.raises(ValueError, match=message):
        _core.ClosedLoop(_core.PlantParamsCpp(), _core.ControllerConfig(), s)


def test_the_controllers_model_may_have_fewer_modes_than_the_plant_never_more():
    p = _core.PlantParamsCpp()
    p.n_modes = 3
    loop = _core.ClosedLoop(p, _core.ControllerConfig(), _core.SimulationConfig())  # a 2-mode model
    assert (loop.plant_modes, loop.model_modes) == (3, 2)
    cfg = _core.ControllerConfig()
    cfg.nominal.params.n_modes = 4
    with pytest.raises(ValueError, match=r"model has n_modes = 4 but the plant only n_modes = 3"):
        _core.ClosedLoop(p, cfg, _core.SimulationConfig())
    with pytest.raises(ValueError, match=r"n_modes = 0 must be in 1..12"):
        _core.Controller(_core.ControllerConfig(), 0)
    bad = _core.PlantParamsCpp()
    bad.EI = -1.0
    with pytest.raises(ValueError, match=r"PlantParams.EI = -1"):
        _core.ClosedLoop(bad, _core.ControllerConfig(), _core.SimulationConfig())


def test_defaults_round_trip():
    s = _core.SimulationConfig()
    assert (s.integrator, s.mode, s.acceleration_source) == ("rk4", "continuous", "previous")
    assert s.duration == 8.0 and s.dt == 1e-3 and s.record_every == 1
    assert np.all(np.isinf(s.torque_saturation))
    s.integrator, s.mode, s.acceleration_source = "semi_implicit_euler", "sampled", "finite_difference"
    assert (s.integrator, s.mode, s.acceleration_source) == ("semi_implicit_euler", "sampled", "finite_difference")
    c = _core.ControllerConfig()
    np.testing.assert_array_equal(c.kp, 1.0)
    np.testing.assert_array_equal(c.kv, 3.0)
    assert c.nominal.mass_scale == 0.9 and c.nominal.bias_scale == 0.9
    assert c.trajectory.kind == "sinusoid" and not c.use_rbf and not c.hybrid.enabled
    np.testing.assert_array_equal(c.hybrid.a, 1.0)
    np.testing.assert_array_equal(c.hybrid.b, 50.0)
    assert c.hybrid.K_F.shape == (3, 0)
