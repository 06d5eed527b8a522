"""The test bench: a plant with more modes than the controller's model, sensors, drives, the
bundled flight_realistic scenario and what the status says about them."""

import math

import numpy as np
import pytest
from flexspace import _core
from flexspace.config import ConfigError, load_scenario
from flexspace.simulation import run
from flexspace.specs import (
    controller_spec,
    core_controller_config,
    core_sensor_config,
    core_simulation_config,
    initial_state,
)
from flexspace.status import ControlLimits, control_status, is_ok
from flexspace.step_choice import resolve_step


def _flight(*sets: str):
    return load_scenario("bundled:flight", ["simulation.duration=1.0", *sets])


def test_a_model_with_fewer_modes_than_the_plant_designs_and_runs():
    # The pairing that used to end in "diverged at t = 0" (a size mismatch) before any run.
    for key in ("model.n_modes=2", "nominal.params.n_modes=2"):
        sc = _flight("plant.n_modes=4", key)
        assert (sc.plant.n_modes, sc.n_model) == (4, 2)
        spec = controller_spec(sc)
        assert spec.n_modes == 2 and spec.flight.design.gains.shape[-1] == 2 * 2 + 9
        result = run(sc, spec=spec)
        assert result.completed, result.status
        assert result["q"].shape[1] == 3 + 4  # the record is the plant's


def test_a_model_with_more_modes_than_the_plant_is_one_line_naming_both():
    with pytest.raises(ConfigError) as err:
        _flight("plant.n_modes=2", "model.n_modes=4")
    text = str(err.value)
    assert "n_modes = 4" in text and "n_modes = 2" in text and "\n" not in text


def test_python_sensor_config_reaches_the_cpp_sensors_with_hand_computed_samples():
    sc = load_scenario("bundled:flight_realistic", ['sensors.modal="oracle"'])
    sensors = _core.Sensors(
        sc.plant.to_cpp(),
        core_sensor_config(sc.sensors.__class__(encoder_quantum=(6e-6,) * 3, strain_gauges=(0.05, 0.35, 0.65))),
        1e-3,
    )
    n = sc.plant.n_modes
    q = np.concatenate([[0.1, 1.5 + 3.1e-6, -0.5], 1e-3 * np.arange(1, n + 1)])
    m = sensors.sample(0.0, q, np.zeros(3 + n), np.zeros(3 + n))
    assert m.angle[1] == pytest.approx(250001 * 6e-6, abs=1e-15)  # 250000.52 quanta rounded up
    # u''(x) = sum_i phi_i''(x) eta_i over all six plant modes, the curvature in textbook form
    expected = []
    for x in (0.05, 0.35, 0.65):
        total = 0.0
        for i in range(1, n + 1):
            bl = _core.cantilever_root(i)
            s = (math.cosh(bl) + math.cos(bl)) / (math.sinh(bl) + math.sin(bl))
            total += (
                bl**2 * (math.cosh(bl * x) + math.cos(bl * x) - s * (math.sinh(bl * x) + math.sin(bl * x))) * q[2 + i]
            )
        expected.append(total)
    np.testing.assert_allclose(m.curvature, expected, rtol=1e-9)
    np.testing.assert_array_equal(m.eta, q[3:])


def test_status_notes_saturation_and_judges_commands_against_the_drive_limit():
    m = {"tracking_error_after": np.zeros(3), "peak_torque": np.full(3, 30.0), "tip_deflection_max": 0.0}
    limits = ControlLimits(actuator_torque_limit=(30.0, 30.0, 30.0))
    assert control_status("", {**m, "saturated_fraction": 0.032, "peak_torque_command": np.full(3, 40.0)}, limits) == (
        "ok (saturated 3.2 %)"
    )
    assert (
        control_status("", {**m, "saturated_fraction": 0.005, "peak_torque_command": np.full(3, 40.0)}, limits) == "ok"
    )
    absurd = control_status("", {**m, "peak_torque_command": np.array([0.0, 301.0, 0.0])}, limits)
    assert absurd.startswith("torque_absurd: peak commanded |tau_1| = 301 N m > 300 N m")
    # without a drive limit the applied torque is judged, as always
    assert control_status("", {**m, "peak_torque_command": np.full(3, 1e9)}, ControlLimits()) == "ok"
    assert is_ok("ok (saturated 3.2 %)") and is_ok("ok") and not is_ok("tracking_lost: x (modal oracle)")
    assert control_status("", m, ControlLimits(), modal_oracle=True) == "ok (modal oracle)"


def test_a_saturating_run_says_so_and_records_the_torque_the_plant_got():
    sc = _flight("actuators.torque_limit=15.0", "actuators.torque_rate_limit=2e4")
    r = run(sc)
    assert r.saturated_fraction > 0.01
    assert f"saturated {100 * r.saturated_fraction:.1f} %" in r.status
    assert np.max(np.abs(r["tau"])) <= 15.0
    assert np.max(np.abs(r["tau_command"])) > 15.0
    steps = np.abs(np.diff(r["tau"], axis=0))
    assert np.max(steps) <= 2e4 * sc.simulation.dt * (1 + 1e-12) if sc.simulation.dt != "auto" else True
    assert r.metrics()["torque_rms"].shape == (3,)


def test_batch_metrics_carry_the_saturation_and_the_commanded_peak():
    """The C++ batch behind sweeps gives a run's saturated fraction and commanded torque peak,
    the same numbers as the recorded run."""
    sc, _ = resolve_step(_flight("actuators.torque_limit=15.0", "actuators.torque_rate_limit=2e4"))
    spec = controller_spec(sc)
    r = run(sc, spec=spec)
    q0, qd0 = initial_state(sc)
    item = (sc.plant.to_cpp(), core_controller_config(spec), core_simulation_config(sc), q0, qd0)
    batch = _core.run_batch([item])
    assert batch["status"] == [""]
    assert batch["saturated_fraction"][0] == r.saturated_fraction > 0.01
    np.testing.assert_array_equal(batch["peak_torque_command"][0], r.metrics()["peak_torque_command"])
    assert batch["peak_torque_command"][0].max() > 15.0


def test_the_bench_with_a_twelve_mode_truth_model_sets_up_and_runs():
    """`--set plant.n_modes=12` on the bench: the 2-mode model on a 12-mode plant (damping 0.5 % in
    every mode) designs and runs; the record is the plant's, the status says what happened."""
    sc = load_scenario("bundled:flight_realistic", ["plant.n_modes=12", "simulation.duration=0.05"])
    assert (sc.plant.n_modes, sc.n_model) == (12, 2)
    assert sc.plant.damping_ratio == (0.005,) * 12 and sc.model_params.damping_ratio == (0.005,) * 2
    r = run(sc)
    assert r["q"].shape[1] == 3 + 12 and r.completed, r.status
    # The 2-mode flight design without its modal state loses the arm at once: the status names the
    # absurd command (judged against 10 x the 30 N m drive), else it is unverified (0.05 s < t_settle).
    absurd = np.abs(r["tau_command"]).max() > 300.0
    assert r.status.startswith("torque_absurd" if absurd else "unverified"), r.status


def test_noisy_bench_runs_are_the_same_bytes_for_the_same_seed():
    sets = ("sensors.rate_noise_std=1e-4", "sensors.encoder_quantum=6e-6", "actuators.delay=0.001")
    a, b = run(_flight(*sets)), run(_flight(*sets))
    c = run(_flight(*sets, "sensors.seed=2"))
    assert a["q"].tobytes() == b["q"].tobytes() and a["tau"].tobytes() == b["tau"].tobytes()
    assert a["q"].tobytes() != c["q"].tobytes()
    assert a.modal_oracle and "modal oracle" in a.status  # a sensor study that kept the oracle says so


def test_new_keys_are_validated_by_name():
    cases = {
        "actuators.delay=0.00037": "[actuators].delay[0] = 0.00037 s is not a multiple of the plant step",
        "sensors.strain_gauges=[0.5, 1.2]": "[sensors].strain_gauges[1] = 1.2 m must lie on the flexible link",
        'sensors.rate_source="laser"': "[sensors].rate_source = 'laser' is not one of gyro, encoder_difference",
        'sensors.modal="maybe"': "[sensors].modal = 'maybe' is not one of oracle, none",
        "actuators.torque_limit=-1.0": "[actuators].torque_limit[0] = -1.0 must be positive",
        "sensors.encoder_quantum=[1e-6, -1e-6, 0]": "[sensors].encoder_quantum[1] = -1e-06 must be >= 0",
        "sensors.colour=1": "unknown key(s) in [sensors]: colour",
    }
    for override, message in cases.items():
        with pytest.raises(ConfigError, match=None) as err:
            load_scenario("bundled:flight", ["simulation.dt=0.0001", override])
        assert message in str(err.value), (override, str(err.value))
    with pytest.raises(ConfigError, match="needs \\[simulation\\].mode"):
        load_scenario("bundled:paper", ["actuators.torque_limit=30.0"])


def test_every_key_of_the_bench_can_be_set():
    sets = [
        "model.n_modes=1",
        "model.EI=38.0",
        "sensors.encoder_quantum=1e-5",
        "sensors.angle_noise_std=[1e-6, 1e-6, 2e-6]",
        'sensors.rate_source="encoder_difference"',
        "sensors.rate_noise_std=0.0",
        "sensors.strain_gauges=[0.1]",
        "sensors.strain_noise_std=1e-4",
        "sensors.tip_accelerometer=true",
        "sensors.tip_acceleration_noise_std=0.01",
        'sensors.modal="oracle"',
        "sensors.seed=5",
        "actuators.torque_limit=[30.0, 25.0, 20.0]",
        "actuators.torque_rate_limit=5e3",
        "actuators.bandwidth=800.0",
        "actuators.delay=0.0005",
    ]
    sc = load_scenario("bundled:flight_realistic", sets)
    assert sc.n_model == 1 and sc.model_params.EI == 38.0 and sc.plant.EI == 40.0
    assert sc.sensors.rate_source == "encoder_difference" and sc.sensors.tip_accelerometer
    assert sc.actuators.torque_limit == (30.0, 25.0, 20.0) and sc.actuators.delay == (5e-4,) * 3


@pytest.mark.slow
def test_flight_realistic_tells_the_truth_about_the_shipped_flight_design():
    sc = load_scenario("bundled:flight_realistic")
    assert (sc.plant.n_modes, sc.n_model) == (6, 2) and sc.sensors.modal == "none"
    r = run(sc)
    assert not r.ok, r.status  # no modal state, one-period delay, 30 N m: the design loses the arm
    assert not r.modal_oracle and "modal oracle" not in r.status
    assert np.max(np.abs(r["tau"])) <= 30.0 + 1e-12
