"""Scenario TOML validation: every bad key or value is refused with a message naming it."""

import math

import pytest
from flexspace import bundled_scenario
from flexspace.config import ConfigError, load_scenario, scenario_from_mapping


def test_bundled_scenarios_load_with_the_papers_numbers():
    for name in ("paper", "paper_as_printed"):
        s = load_scenario(bundled_scenario(name))
        assert s.plant.m0 == 40.0 and s.plant.EI == 40.0 and s.plant.n_modes == 2
        assert s.nominal.mass_scale == 0.9 and s.nominal.bias_scale == 0.9
        assert s.controller.kp == (1.0, 1.0, 1.0) and s.controller.kv == (3.0, 3.0, 3.0)
        assert s.lqr.a == (1.0, 1.0, 1.0) and s.lqr.b == (50.0, 50.0, 50.0)
        assert s.initial.theta == (0.1, 1.5, -0.5)
        assert s.simulation.duration == 8.0
    printed = load_scenario(bundled_scenario("paper_as_printed"))
    assert printed.rbf.gamma == 20.0 and printed.rbf.Q == 50.0
    assert printed.rbf.inputs == ("theta", "theta_rate", "theta_acc", "eta", "eta_rate")
    assert printed.simulation.mode == "continuous" and printed.simulation.integrator == "rk4"


@pytest.mark.parametrize(
    ("doc", "needle"),
    [
        ({"bogus": 1}, "bogus"),
        ({"plant": {"m0": -1.0}}, "m0"),
        ({"plant": {"EI": math.nan}}, "EI"),
        ({"plant": {"stiffness": 3}}, "stiffness"),
        ({"plant": {"n_modes": 13}}, "n_modes"),
        ({"controller": {"kp": [1, -2, 1]}}, "kp[1]"),
        ({"controller": {"kv": [1, 2]}}, "kv"),
        ({"controller": {"scheme": "pid"}}, "scheme"),
        ({"rbf": {"width": 0}}, "width"),
        ({"rbf": {"nodes": 0}}, "nodes"),
        ({"rbf": {"inputs": ["theta", "omega"]}}, "inputs"),
        ({"rbf": {"scale": {"eta": -1}}}, "eta"),
        ({"rbf": {"bound": "projection"}}, "max_weight_norm"),
        ({"rbf": {"gama": 20}}, "gama"),
        ({"lqr": {"q": [1, 2, 3]}}, "q"),
        ({"lqr": {"design_point": "middle"}}, "design_point"),
        ({"simulation": {"dt": 0}}, "dt"),
        ({"simulation": {"dt": 1e-3, "control_period": 1.5e-3}}, "control_period"),
        ({"simulation": {"integrator": "euler"}}, "integrator"),
        ({"simulation": {"record_every": 0}}, "record_every"),
        ({"trajectory": {"kind": "table", "time": [0, 1, 1], "position": [[0, 0, 0]] * 3}}, "strictly increasing"),
        ({"trajectory": {"kind": "paper", "offset": [0, 0, 0]}}, "offset"),
        ({"initial": {"eta": [0.0]}}, "eta"),
        ({"nominal": {"mass_scale": 0}}, "mass_scale"),
        ({"nominal": {"params": {"m1": -3}}}, "m1"),
    ],
)
def test_bad_config_is_refused_naming_the_key(doc, needle):
    with pytest.raises(ConfigError) as err:
        scenario_from_mapping(doc)
    assert needle in str(err.value)


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[plant\nm0 = 1")
    with pytest.raises(ConfigError, match="bad.toml"):
        load_scenario(bad)
    with pytest.raises(ConfigError, match="not found"):
        load_scenario(tmp_path / "missing.toml")
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[rbf]\nnodes = 5\ncentre = 'line'\n")
    with pytest.raises(ConfigError, match=r"unknown.toml.*centre"):
        load_scenario(unknown)


def test_nominal_parameter_overrides_model_a_payload():
    s = scenario_from_mapping({"nominal": {"params": {"m1": 3.0}, "mass_scale": 1.0, "bias_scale": 1.0}})
    assert s.plant.m1 == 2.0 and s.nominal_params.m1 == 3.0


@pytest.mark.parametrize(
    ("section", "changes", "needle"),
    [
        ("simulation", {"dt": "fast"}, "[simulation].dt = 'fast'"),
        ("simulation", {"integrator": "rk5"}, "[simulation].integrator = 'rk5'"),
        ("simulation", {"dt": -1e-3}, "[simulation].dt = -0.001"),
        ("simulation", {"dt": 1e-3, "control_period": 1.5e-3}, "[simulation].control_period"),
        ("simulation", {"dtt": 1e-3}, "unknown key(s) in [simulation]: dtt (allowed: "),
        ("plant", {"EI": -1.0}, "EI"),
        ("plant", {"E_I": 1.0}, "unknown key(s) in [plant]: E_I"),
        ("nominal", {"mass_scale": 0.0}, "[nominal].mass_scale = 0.0"),
        ("trajectory", {"kind": "spline"}, "[trajectory].kind = 'spline'"),
        ("trajectory", {"amplitude": (1.0, 1.0, 1.0)}, "[trajectory].amplitude is not used by kind = 'paper'"),
        ("initial", {"theta": (1.0, 2.0)}, "[initial].theta"),
        ("controller", {"scheme": "pid"}, "[controller].scheme = 'pid'"),
        ("controller", {"kp": (1.0, -1.0, 1.0)}, "[controller].kp[1] = -1.0"),
        ("rbf", {"nodes": 0}, "[rbf].nodes = 0"),
        ("rbf", {"inputs": ("theta", "omega")}, "[rbf].inputs = 'omega'"),
        ("lqr", {"a": (1.0, -1.0, 1.0)}, "[lqr].a[1] = -1.0"),
        ("flight", {"observer_gain": 2.0}, "[flight].observer_gain = 2.0"),
        ("status", {"torque": -1.0}, "[status].torque = -1.0"),
    ],
)
def test_replace_validates_every_section_naming_the_field_and_value(section, changes, needle):
    with pytest.raises(ConfigError) as err:
        load_scenario("bundled:paper").replace(section, **changes)
    assert needle in str(err.value)


def test_replace_with_an_unknown_section_lists_the_sections():
    with pytest.raises(ConfigError, match=r"no section 'simulaton' .*simulation"):
        load_scenario("bundled:paper").replace("simulaton", dt=1e-3)
    with pytest.raises(ConfigError, match=r"unknown key\(s\) in \[Scenario.replace\]: nme"):
        load_scenario("bundled:paper").replace(nme="x")


def test_replace_refuses_a_flight_scheme_in_continuous_mode():
    with pytest.raises(ConfigError, match="sampled-data design"):
        load_scenario("bundled:flight").replace("simulation", mode="continuous")


@pytest.mark.parametrize("name", ["paper", "paper_as_printed", "flight"])
def test_replace_of_a_section_with_its_own_values_changes_nothing(name):
    # Each section goes back through the file parser: the round trip must give the same section.
    scenario = load_scenario(f"bundled:{name}")
    for section in ("nominal", "trajectory", "initial", "controller", "rbf", "lqr", "simulation", "flight", "status"):
        assert scenario.replace(section) == scenario, section
    sinusoid = scenario.replace("trajectory", kind="sinusoid", amplitude=(0.1, 0.2, 0.3), angular_frequency=(1, 2, 3))
    assert sinusoid.trajectory.amplitude == (0.1, 0.2, 0.3) and sinusoid.trajectory.angular_frequency == (1.0, 2.0, 3.0)
    assert scenario.replace("simulation", dt=5e-4).simulation.dt == 5e-4
