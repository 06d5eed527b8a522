"""The output-feedback flight structure: the design's matrices, the C++ step's update rule, the
controller file, and the one-period closed loop on a plant with more modes than the model."""

from __future__ import annotations

import json

import numpy as np
import pytest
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


def test_filter_error_dynamics_are_stable_and_see_the_disturbance(design_n2):
    # The estimation error of the filter form evolves by (I - L C) A: stable, and the disturbance
    # rows of L are non-zero (the random-walk input is observable through the encoders).
    _, d, _ = design_n2
    ns = d.Ad.shape[0]
    Af = np.block([[d.Ad, d.Bd], [np.zeros((3, ns)), np.eye(3)]])
    Cf = np.hstack([d.Cy, np.zeros((d.Cy.shape[0], 3))])
    assert d.L.shape == (ns + 3, d.Cy.shape[0])
    # the innovation filter is stable: (I - L C) A has its eigenvalues inside the unit circle
    assert np.max(np.abs(np.linalg.eigvals((np.eye(ns + 3) - d.L @ Cf) @ Af))) < 1.0
    assert np.all(np.abs(d.L[ns:, :3]).max(axis=1) > 0)


def test_a_command_step_weight_slows_the_command_and_distrust_lowers_a_channels_gain():
    # (u - p)^T W (u - p) in the LQR: the command's change per sample, u - p = -(K s + p), has a
    # smaller gain the larger W; a channel assumed noisier gets a smaller filter gain.
    model = _params(2)

    def design(**kw):
        return of.design_output_feedback(model, T, (0.0, 1.0, -1.0), weights=of.OutputFeedbackWeights(**kw))

    def step_gain(d):
        K = d.K.copy()
        K[:, -3:] += np.eye(3)
        return np.linalg.norm(K)

    gains = [step_gain(design(torque_step=w)) for w in (0.0, 10.0, 100.0)]
    assert gains[0] > gains[1] > gains[2], gains
    for channel, cols in (("rate_trust", slice(3, 6)), ("gauge_trust", slice(6, 9)), ("angle_trust", slice(0, 3))):
        base, distrusted = design().L[:, cols], design(**{channel: 10.0}).L[:, cols]
        assert np.linalg.norm(distrusted) < 0.5 * np.linalg.norm(base), channel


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


# ---------------------------------------------------------------------------------------------
# The arm as built: rotors, 0.5 % damping, a plant with more modes than the model, the bench's
# sensors and drives (encoders 6e-6 rad, gyro 1e-4 rad/s, three gauges, |tau| <= 30 N m,
# 1e4 N m/s, one period in flight)

Q0 = np.array([0.1, 1.5, -0.5])


def _realistic(n: int, zeta: float = 0.005, rotor: tuple = (1e-5, 2e-6), **kw) -> PlantParams:
    return PlantParams(n_modes=n, damping_ratio=(zeta,) * n, rotor_inertia=rotor, gear_ratio=(100.0, 100.0), **kw)


def _design(model: PlantParams, plant: PlantParams, period: float = T, **kw):
    kw.setdefault("uncertainty", None)
    return of.design_and_check(
        model, plant, period, _core.DesiredTrajectory.paper(), Q0, np.zeros(3), nonlinear=False, **kw
    )


def _bench(cfg, plant: PlantParams, period: float = T, seed: int = 0, duration: float = 8.0) -> dict:
    sim = of.bench_simulation(of.SensorSet(), of.Actuators(), period, period / 4, duration, seed=seed)
    q = np.zeros(3 + plant.n_modes)
    q[:3] = Q0
    return of.bench_figures(of.run_bench(plant, cfg, q, np.zeros_like(q), sim))


@pytest.fixture(scope="module")
def realistic_design():
    # The design tool's default: designed on the middle of the payload range, checked on the
    # plant and on the 16 corners of m1, EI, rho +-10 % x tip mass 0 / 0.5 kg.
    return _design(_realistic(2), _realistic(6), uncertainty=of.UncertaintySet())


def _assert_targets(fig: dict, error: float = 1e-4) -> None:
    assert fig["status"] == "ok", fig
    assert np.all(fig["late_error"] <= error), fig["late_error"]
    assert fig["vibration_eta1"] <= 5e-5, fig["vibration_eta1"]
    assert fig["peak_torque"] <= 30.0 + 1e-9 and fig["saturated_fraction"] < 0.01, fig


def test_design_on_two_modes_holds_a_six_mode_plant(realistic_design):
    assert realistic_design.check.worst_radius < 1.0
    assert realistic_design.check.cases == 17
    assert realistic_design.config.nominal.params.tip_mass == 0.25  # the middle of 0-0.5 kg
    _assert_targets(_bench(realistic_design.config, _realistic(6)))


def test_the_check_refuses_a_design_that_fails_a_payload_corner():
    # The empty-arm design (no payload range) holds the empty arm, but the same design asked to
    # hold 0-0.5 kg while made on the empty arm fails a corner of that set: the check names it.
    with pytest.raises(of.OutputFeedbackRefused, match="tip mass 0.5 kg"):
        _design(
            _realistic(2),
            _realistic(6),
            uncertainty=of.UncertaintySet(),
            design_tip_mass=0.0,
            weights=of.OutputFeedbackWeights(modal_rate=1e3),
        )


def test_a_bad_design_tip_mass_is_refused_naming_it():
    with pytest.raises(ValueError, match="design_tip_mass = -0.1"):
        _design(_realistic(2), _realistic(6), design_tip_mass=-0.1)


def test_no_joint_rotor_is_refused_naming_it():
    with pytest.raises(of.OutputFeedbackRefused, match="joint-2 rotor inertia 0 kg m\\^2: the unmodelled modes"):
        _design(_realistic(2, rotor=(1e-5, 0.0)), _realistic(6, rotor=(1e-5, 0.0)))


def test_no_structural_damping_is_refused_naming_it():
    with pytest.raises(of.OutputFeedbackRefused, match="modal damping 0"):
        _design(_realistic(2, zeta=0.0), _realistic(6, zeta=0.0))


@pytest.mark.slow
def test_the_same_design_holds_a_ten_mode_plant(realistic_design):
    _assert_targets(_bench(realistic_design.config, _realistic(10)))


@pytest.mark.slow
def test_a_four_mode_model_on_a_six_mode_plant():
    d = _design(_realistic(4), _realistic(6))
    _assert_targets(_bench(d.config, _realistic(6)))


@pytest.mark.slow
def test_a_four_mode_model_on_a_ten_mode_plant():
    d = _design(_realistic(4), _realistic(10))
    _assert_targets(_bench(d.config, _realistic(10)))


# At 2 ms: a penalty on the command's change per sample (roll-off above the bandwidth, where mode
# 5 sits at omega T ~ 2.5) and a slower disturbance estimate (the 1 ms one destabilizes mode 1).
WEIGHTS_2MS = of.OutputFeedbackWeights(torque_step=100.0, disturbance=0.01)


@pytest.mark.slow
def test_two_millisecond_period():
    d = _design(_realistic(2), _realistic(6), period=2e-3, weights=WEIGHTS_2MS)
    _assert_targets(_bench(d.config, _realistic(6), period=2e-3), error=2e-4)


@pytest.mark.slow
def test_two_millisecond_period_with_the_one_millisecond_weights_is_refused():
    with pytest.raises(of.OutputFeedbackRefused, match="unstable at radius 1.00"):
        _design(_realistic(2), _realistic(6), period=2e-3)


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="not met: at 2 ms the m1, EI, rho corners are refused (radius 1.001 at 870 rad/s, mode 4 with EI x1.1, "
    "rho x0.9); a tuning that passes the 17 plants (torque_step 400) ends at 2.5-3.0e-4 rad on the nominal plant",
)
def test_two_millisecond_period_over_the_uncertainty_set():
    d = _design(_realistic(2), _realistic(6), period=2e-3, weights=WEIGHTS_2MS, uncertainty=of.UncertaintySet())
    _assert_targets(_bench(d.config, _realistic(6), period=2e-3), error=2e-4)


@pytest.mark.slow
def test_a_sensor_noise_seed_moves_the_late_error_by_less_than_two(realistic_design):
    a = np.max(_bench(realistic_design.config, _realistic(6), seed=0)["late_error"])
    b = np.max(_bench(realistic_design.config, _realistic(6), seed=12345)["late_error"])
    assert 0.5 < a / b < 2.0, (a, b)


@pytest.mark.slow
def test_late_vibration_and_error_hold_over_noise_seeds(realistic_design):
    # Every seed meets the targets, and the spread over seeds stays within 2x.
    figs = [_bench(realistic_design.config, _realistic(6), seed=s) for s in (0, 1, 2, 7)]
    for fig in figs:
        _assert_targets(fig)
    late = [float(np.max(f["late_error"])) for f in figs]
    vib = [f["vibration_eta1"] for f in figs]
    assert max(late) < 2.0 * min(late), late
    assert max(vib) < 2.0 * min(vib), vib


@pytest.mark.slow
def test_one_hundred_plants_drawn_once_all_hold(realistic_design):
    # m1, EI, rho each uniform in +-10 %, tip mass uniform in 0-0.5 kg; designed once, on nominal.
    rng = np.random.default_rng(2026)
    worst = 0.0
    for _ in range(100):
        f = rng.uniform(0.9, 1.1, 3)
        plant = _realistic(6, m1=2.0 * f[0], EI=40.0 * f[1], rho=1.0 * f[2], tip_mass=rng.uniform(0.0, 0.5))
        fig = _bench(realistic_design.config, plant)
        assert fig["status"] == "ok", (plant, fig)
        worst = max(worst, float(np.max(fig["late_error"])))
    assert worst <= 1e-3
    print(f"worst late error over 100 plants: {worst:.3g} rad")


# ---------------------------------------------------------------------------------------------
# A file edited by hand and resealed: the reader compares the design with the file's own plant


def _resealed(text: str, old: str, new: str) -> str:
    from flexspace.flight_config import seal

    assert text.count(old) == 1, old
    return seal(text.replace(old, new))


def test_a_resealed_file_with_an_absurd_plant_is_refused(realistic_design):
    text = controller_config_text(realistic_design.config)
    assert _core.parse_controller_config(text).structure == "output_feedback"  # the intact file reads
    edited = _resealed(text, "nominal.m1 = 2.0\n", "nominal.m1 = 2300.0\n")
    with pytest.raises(ValueError, match="not the one-period map of the file's nominal plant \\(m1 = 2300 kg"):
        _core.parse_controller_config(edited)
    # a 1 % edit is caught as well: the residual of an exact design is ~1e-15
    with pytest.raises(ValueError, match="not the one-period map"):
        _core.parse_controller_config(_resealed(text, "nominal.m1 = 2.0\n", "nominal.m1 = 2.02\n"))


def test_a_resealed_file_with_negated_gains_is_refused(realistic_design):
    def copy():  # through the file: the binding's objects do not deep-copy
        return _core.parse_controller_config(controller_config_text(realistic_design.config))

    cfg = copy()
    o = cfg.output_feedback
    K = np.asarray(o.K).reshape(3, -1)
    o.K = np.ascontiguousarray(-K)
    cfg.output_feedback = o
    with pytest.raises(ValueError, match="output_feedback.K: the LQR loop .* spectral radius"):
        _core.parse_controller_config(controller_config_text(cfg))
    cfg = copy()
    o = cfg.output_feedback
    o.L = np.ascontiguousarray(-np.asarray(o.L).reshape(-1, 6 + len(o.gauges)))
    cfg.output_feedback = o
    with pytest.raises(ValueError, match="output_feedback.L: the filter's error map"):
        _core.parse_controller_config(controller_config_text(cfg))


def test_the_no_exceptions_reader_returns_an_error_code_for_the_absurd_plant(realistic_design, tmp_path):
    text = controller_config_text(realistic_design.config)
    path = tmp_path / "edited.cfg"
    path.write_text(_resealed(text, "nominal.m1 = 2.0\n", "nominal.m1 = 2300.0\n"))
    status, message, back = _core.read_controller_config(str(path))
    assert status == "controller configuration refused" and back is None
    assert "not the one-period map of the file's nominal plant" in message
    path.write_text(text)
    status, message, back = _core.read_controller_config(str(path))
    assert status == "ok" and message == "", message
    assert back.output_feedback.design_point == realistic_design.config.output_feedback.design_point


def test_design_tool_model_modes_overrides_the_scenarios_model(tmp_path, capsys):
    """`--model-modes` sets the controller's model even where the scenario has a [model] section
    (bundled:flight_realistic designs on 2 modes), and a model larger than the plant is refused
    naming both numbers."""
    from flexspace import cli

    base = ["design", "bundled:flight_realistic", "--structure", "output_feedback", "--no-runs", "--no-cache"]
    assert cli.main([*base, "--model-modes", "3", "--out", str(tmp_path / "three"), "--quiet"]) == 0
    doc = json.loads((tmp_path / "three" / "design.json").read_text())
    assert (doc["model_n_modes"], doc["plant_n_modes"]) == (3, 6)
    assert _core.load_controller_config(str(tmp_path / "three" / "controller.cfg")).nominal.params.n_modes == 3
    capsys.readouterr()
    assert cli.main([*base, "--model-modes", "7", "--out", str(tmp_path / "seven"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--model-modes = 7" in err and "the plant has 6" in err
    assert not (tmp_path / "seven").exists()
