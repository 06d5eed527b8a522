"""`[simulation] dt = "auto"`: the documented rule, and what every result records.

Rule (docs/model.md, section 9): dt = T / k, T the control period (sampled) or 1 ms
(continuous), k the smallest integer with omega_max dt <= 0.5 (explicit integrators) or
omega_1 dt <= 0.11 (generalized-alpha; in sampled mode also omega_max dt <= 1.5), frequencies of
the free-joint modal analysis at q0.
"""

from __future__ import annotations

import json
import math
import warnings

import flexspace
import numpy as np
import pytest
from flexspace import simulation
from flexspace.config import ConfigError, scenario_from_mapping
from flexspace.specs import core_simulation_config, initial_state
from flexspace.step_choice import StepBoundWarning, choose_step, resolve_step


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
    fixed = simulation.run(scenario_from_mapping({"simulation": {"duration": 0.2, "dt": 1e-3}}), "computed_torque")
    assert fixed.dt_rule == "fixed"
    assert np.all(np.diff(fixed["t"]) > 0)


def _omega_max(sc) -> float:
    return float(np.max(flexspace.Plant(sc.plant).natural_frequencies(initial_state(sc)[0], "free")))


@pytest.mark.parametrize(
    "changed",
    [
        lambda sc: sc.with_modes(4),
        lambda sc: flexspace.load_scenario("bundled:paper", ["plant.n_modes=4"]),
        lambda sc: sc.replace("plant", EI=400.0),  # ten times stiffer
        lambda sc: sc.with_modes(4).replace("plant", m1=3.0),
    ],
    ids=["with_modes", "set_n_modes", "stiffer", "heavier_link_1"],
)
def test_the_paper_step_follows_the_model_when_n_or_the_stiffness_changes(changed):
    # The bundled paper scenario leaves dt to the rule: 1 ms at n = 2, re-chosen for any other plant.
    paper = flexspace.load_scenario("bundled:paper")
    assert paper.simulation.dt == "auto" and core_simulation_config(paper).dt == 1e-3
    sc = changed(paper)
    dt = core_simulation_config(sc).dt
    assert _omega_max(sc) * dt <= 0.5 * (1 + 1e-12)
    assert math.isclose(1e-3 / dt, round(1e-3 / dt))


def test_a_step_left_out_of_the_file_is_chosen_for_the_plant():
    sc = scenario_from_mapping({"plant": {"n_modes": 4}})
    assert sc.simulation.dt == "auto"
    assert _omega_max(sc) * core_simulation_config(sc).dt <= 0.5


def test_an_explicit_step_that_breaks_the_bound_warns_naming_the_bound_and_the_mode():
    sc = flexspace.load_scenario("bundled:paper").with_modes(4).replace("simulation", dt=1e-3, duration=0.05)
    omega = _omega_max(sc)
    with pytest.warns(StepBoundWarning) as caught:
        result = simulation.run(sc, "computed_torque")
    text = str(caught[0].message)
    assert "[simulation].dt = 0.001 s" in text and "free mode 4 of 4" in text
    assert f"omega_max dt = {omega * 1e-3:.3g}, above the rk4 accuracy bound 0.5" in text
    assert result.step_bound.endswith(": BROKEN")
    # one that meets it does not warn, and the bound is stated for that run too
    fine = sc.replace("simulation", dt=1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = simulation.run(fine, "computed_torque")
    assert result.step_bound == f"omega_max dt = {omega * 1e-4:.3g} (bound 0.5, free mode 4 of 4 at {omega:.4g} rad/s)"


def test_every_run_records_its_step_bound(tmp_path):
    result = simulation.run(scenario(2, "generalized_alpha", duration=0.2, mode="sampled"), "computed_torque")
    _, meta = simulation.load_result(result.save(tmp_path / "r"))
    assert meta["step_bound"].startswith("omega_1 dt = 0.1") and "; omega_max dt = " in meta["step_bound"]


def test_the_paper_at_four_modes_loses_joint_2_by_tracking_not_by_a_numerical_torque():
    # At dt = 1 ms the 4-mode run is integrated past the accuracy bound (omega_max dt = 1.8) and ends
    # with an absurd torque; at the step the rule gives it is a tracking loss of a few tenths of a rad.
    result = simulation.run(flexspace.load_scenario("bundled:paper").with_modes(4), "hybrid")
    assert result.status.startswith("tracking_lost"), result.status
    assert result.completed and np.max(result.metrics()["peak_torque"]) < 1e3
