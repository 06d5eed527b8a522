"""Sensor noise and quantisation (off by default, seeded, reproducible) and the energy guard."""

import dataclasses

import numpy as np
import pytest
from flexspace import bundled_scenario
from flexspace.config import SENSOR_FIELDS, ConfigError, load_scenario, scenario_from_mapping
from flexspace.simulation import run


@pytest.fixture(scope="module")
def base():
    s = load_scenario(bundled_scenario("paper")).with_scheme("hybrid")
    return dataclasses.replace(s, simulation=dataclasses.replace(s.simulation, duration=1.0))


def _sim(s, **kw):
    return dataclasses.replace(s, simulation=dataclasses.replace(s.simulation, **kw))


def test_sensor_model_is_off_by_default_and_the_seed_alone_changes_nothing(base):
    a, b = run(base), run(_sim(base, noise_seed=99))
    np.testing.assert_array_equal(a["q"], b["q"])


def test_noise_is_reproducible_per_seed_and_changes_the_run(base):
    noisy = _sim(base, noise_angle_std=1e-4, noise_rate_std=1e-3, noise_modal_std=1e-5, noise_modal_rate_std=1e-4)
    a, b, c = run(noisy), run(noisy), run(_sim(noisy, noise_seed=2))
    clean = run(base)
    np.testing.assert_array_equal(a["q"], b["q"])
    np.testing.assert_array_equal(a["tau"], b["tau"])
    assert not np.array_equal(a["q"], c["q"])
    assert a.completed and np.max(np.abs(a["tau"] - clean["tau"])) > 0


def test_computed_torque_responds_linearly_to_sensor_noise(base):
    # The computed-torque loop is smooth: the deviation from the clean run scales with the noise
    # amplitude (same seed, so the same normalised draws), measured 1.38e-6, 1.38e-5, 1.37e-4 rad.
    ct = base.with_scheme("computed_torque")
    clean = run(ct)
    dev = []
    for amp in (1e-6, 1e-5, 1e-4):
        r = run(_sim(ct, noise_angle_std=amp, noise_rate_std=10 * amp))
        dev.append(np.max(np.abs(r["q"][:, :3] - clean["q"][:, :3])))
    np.testing.assert_allclose(dev[1] / dev[0], 10.0, rtol=0.02)
    np.testing.assert_allclose(dev[2] / dev[1], 10.0, rtol=0.02)


def test_quantisation_changes_what_the_controller_sees(base):
    s = _sim(base, mode="sampled", quantization_angle=1e-3, quantization_rate=1e-2)
    q = run(s)
    clean = run(_sim(base, mode="sampled"))
    assert q.completed and np.max(np.abs(q["tau"] - clean["tau"])) > 0
    np.testing.assert_array_equal(run(s)["tau"], q["tau"])


def test_energy_guard_stops_the_run_and_keeps_the_rows(base):
    r = run(_sim(base, max_energy=1e-3))
    assert r.status.startswith("diverged") and 0 < r.t_stop < 1.0
    assert r["t"].shape[0] >= 2 and np.all(np.isfinite(r["q"]))


@pytest.mark.parametrize(
    ("guard", "needle"),
    [
        ({"max_energy": 1e-3}, "[simulation].max_energy = 0.001 J"),
        ({"max_abs_torque": 10.0}, "[simulation].max_abs_torque = 10 N m"),
        ({"max_abs_state": 1.55}, "[simulation].max_abs_state = 1.55"),  # th1 starts at 1.5 rad and rises
    ],
)
def test_a_divergence_names_the_guard_that_stopped_the_run(base, guard, needle):
    r = run(_sim(base, **guard))
    assert r.status.startswith("diverged") and needle in r.status, r.status


@pytest.mark.parametrize("key", SENSOR_FIELDS)
def test_negative_sensor_settings_are_refused_by_name(key):
    with pytest.raises(ConfigError, match=key):
        scenario_from_mapping({"simulation": {key: -1.0}})


def test_noise_seed_and_max_energy_are_validated():
    with pytest.raises(ConfigError, match="noise_seed"):
        scenario_from_mapping({"simulation": {"noise_seed": -3}})
    with pytest.raises(ConfigError, match="max_energy"):
        scenario_from_mapping({"simulation": {"max_energy": 0}})
