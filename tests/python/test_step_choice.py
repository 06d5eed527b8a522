"""`[simulation] dt = "auto"`: the documented rule, and what every result records.

Rule (docs/model.md, section 9): dt = T / k, T the control period (sampled) or 1 ms
(continuous), k the smallest integer with omega_max dt <= 0.5 (explicit integrators) or
omega_1 dt <= 0.11 (generalized-alpha; in sampled mode also omega_max dt <= 1.5), frequencies of
the free-joint modal analysis at q0.
"""

from __future__ import annotations

import json
import math

import flexspace
import numpy as np
import pytest
from flexspace import simulation
from flexspace.config import ConfigError, scenario_from_mapping
from flexspace.specs import core_simulation_config, initial_state
from flexspace.step_choice import choose_step, resolve_step


def scenario(n: int, integrator: str, **sim):
    return scenario_from_mapping(
        {"plant": {"n_modes": n}, "simulation": {"dt": "auto", "integrator": integrator, **sim}}
    )


def bounds(integrator: str, mode: str) -> list[tuple]:
    if integrator == "rk4":
        return [(max, 0.5)]
    return [(min, 0.11)] + ([(max, 1.5)] if mode == "sampled" else [])


@pytest.mark.parametrize("n", [1, 2, 4, 6])
@pytest.mark.parametrize("integrator", ["rk4", "generalized_alpha"])
def test_auto_step_is_the_largest_divisor_of_the_period_meeting_the_bound(n, integrator):
    for mode, period in (("continuous", 1e-3), ("sampled", 2e-3)):
        sc = scenario(n, integrator, mode=mode, control_period=period)
        dt, rule = choose_step(sc)
        omegas = flexspace.Plant(sc.plant).natural_frequencies(initial_state(sc)[0], "free")
        k = round(period / dt)
        assert math.isclose(k * dt, period, rel_tol=1e-12)
        met = [pick(omegas) * dt <= bound * (1 + 1e-12) for pick, bound in bounds(integrator, mode)]
        assert all(met)
        larger = [pick(omegas) * period / (k - 1) <= bound for pick, bound in bounds(integrator, mode)] if k > 1 else []
        assert not all(larger) or k == 1  # no larger step would do
        assert rule.startswith("auto:")
        resolved, _ = resolve_step(sc)
        assert resolved.simulation.dt == dt
        assert math.isclose(core_simulation_config(sc).dt, dt)
        if mode == "sampled":
            assert resolved.simulation.control_period == period


def test_auto_step_values_for_the_paper_arm():
    # RK4: 1 ms for n = 2 (omega_max = 478 rad/s), 1/9 ms for n = 6 (4084 rad/s); the implicit
    # integrator keeps 1 ms for both (omega_1 = 102 rad/s).
    assert choose_step(scenario(2, "rk4"))[0] == pytest.approx(1e-3)
    assert choose_step(scenario(6, "rk4"))[0] == pytest.approx(1e-3 / 9)
    assert choose_step(scenario(6, "generalized_alpha"))[0] == pytest.approx(1e-3)
    # sampled at T = 1 ms the implicit step also keeps omega_max dt <= 1.5: T/3 for n = 6
    # (omega_max T = 4.08), T/2 for n = 4 and 5, T for n <= 3.
    for n, k in ((2, 1), (3, 1), (4, 2), (5, 2), (6, 3)):
        sampled = scenario(n, "generalized_alpha", mode="sampled", control_period=1e-3)
        assert choose_step(sampled)[0] == pytest.approx(1e-3 / k), n


@pytest.mark.parametrize("bad", ["fast", "", [1e-3]])
def test_dt_must_be_a_number_or_auto(bad):
    with pytest.raises(ConfigError, match=r"\[simulation\]\.dt"):
        scenario_from_mapping({"simulation": {"dt": bad}})


def test_result_metadata_records_integrator_step_and_loop_time(tmp_path):
    sc = scenario(2, "generalized_alpha", duration=0.5, rho_inf=0.9)
    result = simulation.run(sc, "computed_torque")
    assert result.completed, result.status
    assert result.scenario.simulation.dt == pytest.approx(1e-3)
    assert result.wall_time_s > 0.0
    _, meta = simulation.load_result(result.save(tmp_path / "r"))
    assert meta["integrator"] == "generalized_alpha"
    assert meta["rho_inf"] == 0.9
    assert meta["dt"] == pytest.approx(1e-3)
    assert meta["dt_rule"].startswith("auto: omega_1 dt <= 0.11")
    assert 0.0 < meta["wall_time_s"] < 60.0
    json.dumps(meta)
    fixed = simulation.run(scenario_from_mapping({"simulation": {"duration": 0.2}}), "computed_torque")
    assert fixed.dt_rule == "fixed"
    assert np.all(np.diff(fixed["t"]) > 0)
