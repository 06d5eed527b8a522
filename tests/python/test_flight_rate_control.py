"""Flight-rate control: the sampled-data observer-LQR held to its targets at the rate it runs,
the stability check against runs, the design tool, overrides, the smooth start and statuses.

Every run here is sampled-data: the C++ controller's own step() once per control period, its
torque held over the period, the plant integrated with RK4 at the scenario's plant step."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from flexspace import _core, flight, specs
from flexspace.cli import main
from flexspace.config import ConfigError
from flexspace.flight_config import write_controller_config
from flexspace.overrides import apply_overrides, load_with_overrides, parse_override
from flexspace.simulation import run
from flexspace.status import ControlLimits, control_status
from flexspace.step_choice import resolve_step


def flight_run(*sets: str):
    scenario, _ = load_with_overrides("bundled:flight", list(sets))
    return run(scenario)


@pytest.fixture(scope="module")
def at_1ms():
    return flight_run()


@pytest.mark.parametrize("period", [1e-3, 2e-3])
def test_n2_holds_the_trajectory_to_1e4_rad_at_1_and_2_ms(period, at_1ms):
    r = at_1ms if period == 1e-3 else flight_run(f"simulation.control_period={period}")
    m = r.metrics()
    assert r.ok, r.status
    assert np.all(m["tracking_error_after"] <= 1e-4), m["tracking_error_after"]
    assert m["vibration_late"][0] <= 5e-5, m["vibration_late"]
    assert np.all(m["peak_torque"] <= 50.0), m["peak_torque"]
    # the design was verified where it runs: sampled closed loop, spectral radius below 1
    assert r.design["flight"]["check_max_radius"] < 1.0


def test_n2_at_4_ms_within_2e3_rad():
    r = flight_run("simulation.control_period=0.004", "status.tracking_error=0.002")
    assert r.ok, r.status
    assert np.all(r.metrics()["tracking_error_after"] <= 2e-3)


def test_the_record_holds_the_torque_applied_at_every_plant_step(at_1ms):
    # at_1ms.scenario is the scenario as run: its dt = "auto" resolved
    s = at_1ms.scenario.simulation
    steps_per_period = round(s.control_period / s.dt)
    tau = at_1ms["tau"]
    assert at_1ms["t"].size == round(s.duration / s.dt) + 1
    if steps_per_period > 1:  # held: constant within each control period
        blocks = tau[: (tau.shape[0] - 1) // steps_per_period * steps_per_period].reshape(-1, steps_per_period, 3)
        assert np.all(blocks == blocks[:, :1, :])


def test_smooth_start_begins_at_the_measured_state_and_metrics_use_the_true_trajectory(at_1ms):
    th_h, th_d, q = at_1ms["th_h"], at_1ms["th_d"], at_1ms["q"]
    np.testing.assert_allclose(th_h[0], q[0, :3], atol=1e-12)  # the reference starts where the arm is
    np.testing.assert_allclose(at_1ms["e"][0], q[0, :3] - th_d[0], atol=1e-12)  # e is against th_d
    t = at_1ms["t"]
    after = t >= at_1ms.scenario.controller.start_blend
    np.testing.assert_allclose(th_h[after], th_d[after], atol=1e-12)


def test_without_the_smooth_start_the_first_sample_asks_for_a_large_torque(at_1ms):
    scenario, _ = load_with_overrides("bundled:flight", ["controller.start_blend=0.0"])
    abrupt = run(scenario, spec=specs.controller_spec(scenario, check=False))
    assert np.abs(abrupt["tau"][0]).max() > 10 * np.abs(at_1ms["tau"][0]).max()


@pytest.mark.parametrize(
    "sets",
    [
        (),  # the recommended design: predicted stable
        ("simulation.control_period=0.004", "flight.bandwidth=150", "flight.observer_gain=1"),  # too fast for 4 ms
        ("plant.n_modes=4", 'flight.design_model="acceleration"', "flight.bandwidth=100", "flight.observer_gain=1"),
    ],
)
def test_the_stability_check_predicts_the_run(sets):
    scenario = resolve_step(load_with_overrides("bundled:flight", list(sets))[0])[0]
    spec = specs.controller_spec(scenario, check=False)
    s = scenario.simulation
    chk = flight.stability_check(
        scenario.nominal_params,
        specs.core_controller_config(spec),
        *specs.initial_state(scenario),
        s.control_period,
        s.dt,
        s.duration,
        points=24,
    )
    r = run(scenario, spec=spec)
    lost = not r.ok
    assert chk.stable != lost, (chk.summary(), r.status)
    if lost:  # predicted from the linearization, not only observed as a divergence
        assert chk.max_radius >= 1.0, chk.summary()


def test_robust_to_plus_minus_10_percent_m1_and_EI_at_1_ms():
    scenario, _ = load_with_overrides("bundled:flight", [])
    spec = specs.controller_spec(scenario)  # designed once, on the nominal model
    rng = np.random.default_rng(7)
    worst = 0.0
    corners = [(a, b) for a in (0.9, 1.1) for b in (0.9, 1.1)]
    draws = corners + [tuple(x) for x in rng.uniform(0.9, 1.1, size=(8, 2))]
    for f_m1, f_ei in draws:
        plant = scenario.plant.replace(m1=scenario.plant.m1 * f_m1, EI=scenario.plant.EI * f_ei)
        r = run(dataclasses.replace(scenario, plant=plant), spec=spec)
        assert r.ok, (f_m1, f_ei, r.status)
        worst = max(worst, float(np.max(r.metrics()["tracking_error_after"])))
    assert worst <= 1e-3


def test_design_writes_a_controller_file_that_cpp_reads_and_that_runs_the_same(tmp_path):
    out = tmp_path / "d"
    assert main(["design", "bundled:flight", "--out", str(out)]) == 0
    design = json.loads((out / "design.json").read_text())
    assert design["check_max_radius"] < 1.0 and design["period"] == 1e-3
    assert design["plant_dt"] == 1e-3 and design["plant_dt_rule"].startswith("auto: omega_max dt <= 0.5")
    assert set(design["radii_meaning"]) == {"design_radius_max", "check_max_radius"}
    cfg = _core.load_controller_config(str(out / "controller.cfg"))
    assert cfg.structure == "observer_lqr" and cfg.observer_lqr.period == 1e-3
    # the written scenario, run again, gives the design's behaviour
    assert main(["run", str(out / "scenario.toml"), "--out", str(tmp_path / "r")]) == 0
    # the file's controller and the designed one give the same torque at the same state
    scenario, _ = load_with_overrides(out / "scenario.toml", [])
    # the written scenario describes the design it holds, not the scenario it came from
    assert "flight design for T = 0.001 s, n_modes = 2" in scenario.description
    spec = specs.controller_spec(scenario)
    a = _core.Controller(specs.core_controller_config(spec), 2)
    b = _core.Controller(cfg, 2)
    q, qd = np.array([0.1, 1.5, -0.5, 1e-3, -1e-4]), np.array([0.01, -0.02, 0.03, 0.1, 0.2])
    for k in range(5):
        np.testing.assert_array_equal(
            a.step(k * 1e-3, q, qd, np.zeros(3), 1e-3), b.step(k * 1e-3, q, qd, np.zeros(3), 1e-3)
        )


def test_design_refuses_when_no_candidate_passes_the_check(tmp_path, capsys):
    code = main(
        [
            "design",
            "bundled:flight",
            "--out",
            str(tmp_path / "x"),
            "--period",
            "0.004",
            "--set",
            "flight.bandwidth=150",
            "--set",
            "flight.observer_gain=1",
        ]
    )
    assert code == 4
    err = capsys.readouterr().err
    assert "refused" in err and "spectral radius" in err and "bandwidth 150" in err
    assert "1 candidates tried" in err and "closest to stable" in err
    # the summary on stderr; every candidate's verdict in the folder, its only file
    assert [p.name for p in (tmp_path / "x").iterdir()] == ["refusal.txt"]
    assert "bandwidth 150 rad/s, observer gain 1" in (tmp_path / "x" / "refusal.txt").read_text()


def test_a_refusal_summary_names_the_closest_candidates_and_stays_short():
    from flexspace.flight import FlightDesignError

    tried = [f"bandwidth {b} rad/s: max {r}" for b, r in ((10, 1.5), (20, 1.01), (30, float("nan")), (40, 1.2))]
    exc = FlightDesignError(
        "no flight design for ... passed; tried: " + "; ".join(tried * 50), tried, [1.5, 1.01, float("nan"), 1.2]
    )
    text = exc.summary(best=2)
    assert text.splitlines()[0] == "no flight design for ... passed: 4 candidates tried"
    assert text.splitlines()[2:4] == ["  bandwidth 20 rad/s: max 1.01", "  bandwidth 40 rad/s: max 1.2"]
    assert "1 candidates could not be designed at all" in text and len(text) < 400


def test_the_controller_refuses_a_period_it_was_not_designed_for(at_1ms):
    spec = specs.controller_spec(at_1ms.scenario)
    ctl = _core.Controller(specs.core_controller_config(spec), 2)
    with pytest.raises(RuntimeError, match="period"):
        ctl.step(0.0, np.zeros(5), np.zeros(5), np.zeros(3), 2e-3)


def test_flight_schemes_need_sampled_mode():
    with pytest.raises(ConfigError, match="sampled"):
        load_with_overrides("bundled:flight", ['simulation.mode="continuous"'])


def test_overrides_parse_toml_values_and_name_bad_ones():
    assert parse_override("simulation.control_period=0.002") == (["simulation", "control_period"], 0.002)
    assert parse_override("controller.scheme=hybrid") == (["controller", "scheme"], "hybrid")
    assert parse_override("initial.theta=[0.1, 1.5, -0.5]")[1] == [0.1, 1.5, -0.5]
    doc = apply_overrides({"plant": {"n_modes": 2}}, ["plant.n_modes=4"])
    assert doc["plant"]["n_modes"] == 4
    with pytest.raises(ConfigError, match="SECTION.KEY=VALUE"):
        parse_override("no_equals_sign")
    with pytest.raises(ConfigError, match="n_modes"):
        load_with_overrides("bundled:flight", ["plant.n_modes=99"])


def test_overriding_n_modes_resizes_the_design_and_the_plant_step():
    s2 = resolve_step(load_with_overrides("bundled:flight", [])[0])[0]
    s6 = resolve_step(load_with_overrides("bundled:flight", ["plant.n_modes=6"])[0])[0]
    assert s6.plant.n_modes == 6 and s6.simulation.dt < s2.simulation.dt
    ratio = s6.simulation.control_period / s6.simulation.dt
    assert abs(ratio - round(ratio)) < 1e-9  # the plant step divides the control period
    omega = float(max(flight.Plant(s6.plant).natural_frequencies(np.r_[0.1, 1.5, -0.5, np.zeros(6)], "free")))
    assert omega * s6.simulation.dt <= 0.5


def test_control_status_names_what_failed():
    limits = ControlLimits(tracking_error=1e-3, torque=100.0, tip_deflection=0.5)
    good = {
        "tracking_error_after": np.array([1e-5, 2e-5, 3e-5]),
        "peak_torque": np.array([1, 2, 3]),
        "tip_deflection_max": 0.01,
    }
    assert control_status("", good, limits) == "ok"
    lost = dict(good, tracking_error_after=np.array([1e-5, 2.9, 3e-5]))
    assert control_status("", lost, limits).startswith("tracking_lost:") and "joint 1" in control_status(
        "", lost, limits
    )
    assert control_status("", dict(good, peak_torque=np.array([4.3e6, 0, 0])), limits).startswith("torque_absurd:")
    assert control_status("", dict(good, tip_deflection_max=134.0), limits).startswith("deflection_absurd:")
    assert control_status("diverged (a configured limit was exceeded)", good, limits).startswith("diverged:")
    assert control_status("the integrated state became NaN or inf", good, limits).startswith("non_finite:")
    assert control_status("interrupted", good, limits) == "interrupted"


def test_paper_rbf_design_at_1_khz_is_reported_lost_not_ok():
    from flexspace.cli import bundled_scenario
    from flexspace.config import load_scenario

    s = load_scenario(bundled_scenario("paper"))
    s = s.replace("simulation", mode="sampled", control_period=1e-3)
    r = run(s)
    assert r.completed is False or not r.ok, r.status
    assert r.status != "ok"


def test_written_file_round_trips_through_python_and_cpp(tmp_path, at_1ms):
    spec = specs.controller_spec(at_1ms.scenario)
    cfg = specs.core_controller_config(spec)
    path = write_controller_config(cfg, tmp_path / "a.cfg", trajectory=spec.trajectory)
    back = _core.load_controller_config(str(path))  # Python writer -> C++ reader
    _core.save_controller_config(back, str(tmp_path / "b.cfg"))  # C++ writer -> C++ reader
    again = _core.load_controller_config(str(tmp_path / "b.cfg"))
    for c in (back, again):
        assert c.structure == "observer_lqr" and c.start_blend_time == cfg.start_blend_time
        np.testing.assert_array_equal(c.observer_lqr.K, cfg.observer_lqr.K)
        np.testing.assert_array_equal(c.observer_lqr.schedule_theta1, cfg.observer_lqr.schedule_theta1)
        assert c.observer_lqr.period == cfg.observer_lqr.period
        assert c.observer_lqr.observer_gain == cfg.observer_lqr.observer_gain
    # and a truncated file is refused, not read as another controller
    text = path.read_text()
    with pytest.raises(ValueError):
        _core.parse_controller_config(text[: text.index("observer_lqr.K")], "cut")


def test_normalized_rbf_update_is_the_paper_law_scaled_per_sample():
    # no smooth start here: the first step then sees the same error as evaluate()
    scenario, _ = load_with_overrides(
        "bundled:flight", ['controller.scheme="rbf_normalized"', "controller.start_blend=0.0"]
    )
    spec = specs.controller_spec(scenario, check=False)
    cfg = specs.core_controller_config(spec)
    assert cfg.rbf.normalized_update and cfg.kp[0] == pytest.approx((2 * np.pi / 1e-3 / 10) ** 2)
    ctl = _core.Controller(cfg, 2)
    q, qd = np.array([0.1, 1.5, -0.5, 1e-3, 0.0]), np.array([0.0, 0.01, -0.02, 0.0, 0.1])
    T = 1e-3
    d = ctl.evaluate(0.0, q, qd, np.zeros(3))  # W' of the paper's law at this state (W = 0)
    ctl.step(0.0, q, qd, np.zeros(3), T)
    alpha = ctl.rbf_activations
    P = np.asarray(cfg.rbf.P).reshape(6, 6)
    pb = np.linalg.norm(P[:, 3:], 2)
    expected = T * d["dW"] / (1 + T * cfg.rbf.gamma * alpha @ alpha * pb)
    np.testing.assert_allclose(ctl.weights, expected, rtol=1e-12, atol=1e-300)


def test_normalized_rbf_holds_joint_2_at_1_ms_where_the_paper_rbf_does_not():
    r = flight_run('controller.scheme="rbf_normalized"')
    assert r.ok, r.status
    assert np.max(r.metrics()["tracking_error_after"]) <= 1e-3


@pytest.mark.parametrize("n", [4, 6])
def test_more_modes_hold_1e4_rad_at_1_ms_with_a_checked_design(n):
    r = flight_run(f"plant.n_modes={n}")
    m = r.metrics()
    assert r.ok, r.status
    assert r.design["flight"]["check_max_radius"] < 1.0
    assert np.all(m["tracking_error_after"] <= 1e-4), m["tracking_error_after"]
    assert np.all(m["peak_torque"] <= 200.0), m["peak_torque"]


def test_run_warns_when_the_sampled_check_reaches_1(tmp_path, capsys):
    # the normalized RBF at 2 ms: its check's radius is above 1 and the run loses joint 2
    code = main(
        [
            "run",
            "bundled:flight",
            "--out",
            str(tmp_path / "r"),
            "--set",
            'controller.scheme="rbf_normalized"',
            "--set",
            "simulation.control_period=0.002",
        ]
    )
    captured = capsys.readouterr()
    assert code == 3 and "tracking_lost" in captured.out
    assert "predicted to lose the trajectory" in captured.err


def test_the_cpp_monitor_verdict_keeps_its_meaning():
    from flexspace.status import ControlLimits, control_status

    # The C++ step's kTrackingLost (a file with a [safety] monitor) is tracking_lost, not diverged.
    status = control_status("tracking lost (error above the configured limit after settling)", {}, ControlLimits())
    assert status.startswith("tracking_lost: ")
    assert control_status("diverged (a configured limit was exceeded)", {}, ControlLimits()).startswith("diverged: ")
