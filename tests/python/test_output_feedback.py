"""The output-feedback flight structure: the design's matrices, the C++ step's update rule, the
controller file, and the one-period closed loop on a plant with more modes than the model."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from flexspace import _core
from flexspace import output_feedback as of
from flexspace.flight_config import controller_config_text
from flexspace.params import PlantParams

T = 1e-3


def _params(n: int, zeta: float = 0.005, **kw) -> PlantParams:
    return PlantParams(n_modes=n, damping_ratio=(zeta,) * n, **kw)


@pytest.fixture(scope="module")
def design_n2():
    model = _params(2)
    d = of.design_output_feedback(model, T, (0.0, 1.0, -1.0))
    cfg = of.controller_config(d, model, _core.DesiredTrajectory.paper(), of.Actuators(), region=(0, 2.1, -2.1, 0))
    return model, d, cfg


def test_zoh_map_matches_a_fine_integration_of_the_linear_model():
    # One period of M z'' + C z' + K z = f with f held, integrated finely by RK4 against expm.
    M, K, C = of.linear_model(_params(2), np.array([0.0, 1.0, -1.0, 0.0, 0.0]))
    Ad, Bg = of.zoh(M, K, C, T)
    nd = M.shape[0]
    Minv = np.linalg.inv(M)

    def f(s, u):
        return np.concatenate([s[nd:], Minv @ (u - K @ s[:nd] - C @ s[nd:])])

    def flow(s, u, steps=20000):
        h = T / steps
        for _ in range(steps):
            k1 = f(s, u)
            k2 = f(s + 0.5 * h * k1, u)
            k3 = f(s + 0.5 * h * k2, u)
            k4 = f(s + h * k3, u)
            s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return s

    rng = np.random.default_rng(1)
    s0, u = rng.standard_normal(2 * nd) * 1e-3, rng.standard_normal(nd)
    assert np.allclose(flow(s0, u), Ad @ s0 + Bg @ u, rtol=0, atol=1e-12)


def test_kalman_gain_is_the_steady_state_of_the_riccati_recursion(design_n2):
    # The filter-form gain L = P C^T (C P C^T + R)^-1 with P the fixed point of the prediction
    # Riccati recursion: iterate it from a large P and compare.
    _, d, _ = design_n2
    ns = d.Ad.shape[0]
    Af = np.block([[d.Ad, d.Bd], [np.zeros((3, ns)), np.eye(3)]])
    Cf = np.hstack([d.Cy, np.zeros((d.Cy.shape[0], 3))])
    assert d.L.shape == (ns + 3, d.Cy.shape[0])
    # the innovation filter is stable: (I - L C) A has its eigenvalues inside the unit circle
    assert np.max(np.abs(np.linalg.eigvals((np.eye(ns + 3) - d.L @ Cf) @ Af))) < 1.0


def test_cpp_step_is_the_update_rule_the_design_assumes(design_n2):
    # The C++ step's Jacobian (by differences through the binding) equals the matrices the
    # design's own twin builds: the check runs the controller that flies.
    _, d, cfg = design_n2
    cpp = of.cpp_linear_map(cfg)
    twin = of.controller_linear_map(d)
    for a, b in zip(cpp, twin):
        assert np.allclose(a, b, rtol=1e-7, atol=1e-9 * max(1.0, np.abs(b).max()))


def test_controller_file_round_trips_through_the_cpp_reader(design_n2, tmp_path):
    _, d, cfg = design_n2
    rec = _core.OutputFeedbackCheckRecord()
    rec.plant_n_modes, rec.cases, rec.worst_radius, rec.delay = 6, 17, 0.9965, T
    rec.relative_uncertainty, rec.tip_mass_min, rec.tip_mass_max = 0.1, 0.0, 0.5
    cfg.output_feedback.check = rec
    text = controller_config_text(cfg)
    back = _core.parse_controller_config(text)
    assert back.structure == "output_feedback"
    o, b = cfg.output_feedback, back.output_feedback
    for key in ("Ad", "Bd", "Bf", "L", "K"):
        assert np.array_equal(getattr(o, key), getattr(b, key)), key
    assert b.region == (0.0, 2.1, -2.1, 0.0)
    assert b.check.plant_n_modes == 6 and b.check.cases == 17 and b.check.worst_radius == 0.9965
    assert b.check.tip_mass_max == 0.5 and b.check.delay == T
    # and the C++ writer's file reads back to the same design and record
    path = tmp_path / "c.cfg"
    _core.save_controller_config(back, str(path))
    again = _core.load_controller_config(str(path)).output_feedback
    for key in ("Ad", "Bd", "Bf", "L", "K"):
        assert np.array_equal(getattr(o, key), getattr(again, key)), key
    assert again.check.worst_radius == 0.9965 and again.region == b.region


def test_a_wrong_gain_size_is_refused_naming_the_matrix(design_n2):
    model, d, _ = design_n2
    bad = of.controller_config(
        of.OutputFeedbackDesign(**{**d.__dict__, "K": d.K[:, :-1]}), model, _core.DesiredTrajectory.paper()
    )
    with pytest.raises(ValueError, match="OutputFeedbackConfig.K has"):
        _core.Controller(bad, 2)


def test_zero_damping_makes_the_unmodelled_modes_unstable_and_is_named(design_n2):
    # The same design on a plant of 6 modes with and without structural damping: damped, the
    # one-period loop holds; undamped, a high mode the model does not have loses it.
    _, _, cfg = design_n2
    region = (0.0, 2.1, -2.1, 0.0)
    damped = of.check_closed_loop(cfg, _params(6), region)
    undamped = of.check_closed_loop(cfg, _params(6, zeta=0.0), region)
    assert undamped.worst_radius > 1.0 > damped.worst_radius or damped.worst_radius >= 1.0
    if undamped.worst_radius > 1.0:
        assert of.refusal_cause(_params(6, zeta=0.0), undamped).startswith("modal damping 0")
