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
        ({"plant": {"n_modes": 9}}, "n_modes"),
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
