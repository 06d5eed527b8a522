"""What the reproduction must show, measured on scenarios/paper.toml.

Each test runs full 8 s scenarios in C++ (about 0.1-0.5 s each)."""

import dataclasses

import numpy as np
import pytest
from flexspace import bundled_scenario
from flexspace.config import load_scenario
from flexspace.simulation import run


@pytest.fixture(scope="module")
def paper():
    return load_scenario(bundled_scenario("paper"))


@pytest.fixture(scope="module")
def results(paper):
    return {s: run(paper, s) for s in ("computed_torque", "rbf", "hybrid", "hybrid_without_rbf")}


def test_every_scheme_completes(results):
    for scheme, r in results.items():
        assert r.completed, (scheme, r.numerics_status)
        assert r.t_stop == pytest.approx(8.0)


def test_status_says_which_schemes_hold_the_trajectory(results):
    # Without compensation joint 2 ends ~10 rad off: the integration completes, the control does not.
    for scheme in ("computed_torque", "hybrid_without_rbf"):
        assert results[scheme].status.startswith("tracking_lost:"), results[scheme].status
        assert "joint 2" in results[scheme].status
    for scheme in ("rbf", "hybrid"):
        assert results[scheme].ok, (scheme, results[scheme].status)


def test_compensation_lowers_every_joints_error_after_4s(results):
    ct = np.array(results["computed_torque"].metrics()["tracking_error_after"])
    for scheme in ("rbf", "hybrid"):
        comp = np.array(results[scheme].metrics()["tracking_error_after"])
        assert np.all(comp < ct), (scheme, comp, ct)
        # and by a wide margin on the hard joint (joint 2: D_req ~ 1.5e-3 kg m^2)
        assert comp[2] < 0.01 * ct[2]


def test_hybrid_lowers_early_vibration_relative_to_rbf(results):
    # The late-vibration claim of the paper is NOT reproduced with these choices (the report
    # says so); the early transient is where the virtual force measurably helps.
    rbf = np.array(results["rbf"].metrics()["vibration_early"])
    hyb = np.array(results["hybrid"].metrics()["vibration_early"])
    assert np.all(hyb < rbf)


@pytest.mark.parametrize("scheme", ["rbf", "hybrid"])
def test_halving_the_step_changes_no_reported_figure_by_more_than_1_percent(paper, results, scheme):
    from flexspace.step_choice import resolve_step

    step = resolve_step(paper)[0].simulation.dt  # the step the rule chose (paper.toml: dt = "auto")
    half = dataclasses.replace(
        paper, simulation=dataclasses.replace(paper.simulation, dt=step / 2, control_period=step / 2)
    )
    a, b = results[scheme].metrics(), run(half, scheme).metrics()
    for key in ("tracking_error_after", "deflection_late", "vibration_late", "vibration_early", "peak_torque"):
        x, y = np.array(a[key]), np.array(b[key])
        assert np.max(np.abs(x - y) / np.abs(x)) < 1e-2, key


def test_sampled_1khz_computed_torque_agrees_with_continuous(paper, results):
    s = dataclasses.replace(
        paper, simulation=dataclasses.replace(paper.simulation, mode="sampled", control_period=1e-3)
    )
    sampled = run(s, "computed_torque")
    cont = results["computed_torque"]
    diff = np.max(np.abs(sampled["q"][:, :3] - cont["q"][:, :3]), axis=0)
    # zero-order hold of 1 ms: first order in the period (8.2e-3 rad on joint 2 measured)
    assert np.all(diff < [1e-3, 2e-3, 1e-2])
