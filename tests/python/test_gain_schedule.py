"""The LQR gain schedule over the joint angles: one design per grid node, bilinear in between,
identical in C++ and in the NumPy reference."""

import dataclasses

import numpy as np
import pytest
from flexspace import _core, bundled_scenario, reference_control, specs
from flexspace.config import ConfigError, load_scenario, scenario_from_mapping
from flexspace.simulation import run


@pytest.fixture(scope="module")
def paper():
    s = load_scenario(bundled_scenario("paper")).with_scheme("hybrid")
    return dataclasses.replace(s, simulation=dataclasses.replace(s.simulation, duration=0.3))


def _scheduled(s, t1, t2):
    return dataclasses.replace(s, lqr=dataclasses.replace(s.lqr, schedule_theta1=tuple(t1), schedule_theta2=tuple(t2)))


def test_one_node_schedule_is_the_fixed_design_at_that_node(paper):
    fixed = run(paper)  # designed at q(0): th1 = 1.5, th2 = -0.5
    one = run(_scheduled(paper, [1.5], [-0.5]))
    np.testing.assert_array_equal(fixed["q"], one["q"])


def test_schedule_gains_are_the_node_designs_and_interpolate_bilinearly(paper):
    s = _scheduled(paper, [1.0, 1.5, 2.0], [-1.0, -0.5])
    spec = specs.controller_spec(s)
    assert spec.schedule_gains.shape == (3, 2, 3, 10)
    node = specs.hybrid_design(
        dataclasses.replace(s, lqr=dataclasses.replace(s.lqr, design_point=(0.1, 2.0, -1.0, 0.0, 0.0)))
    )
    np.testing.assert_allclose(spec.schedule_gains[2, 0], node.K_F, rtol=1e-12)
    ctrl = _core.Controller(specs.core_controller_config(spec), 2)
    ref = reference_control.ReferenceController(spec, backend="cpp")
    for th1, th2 in [(1.0, -1.0), (1.25, -0.75), (1.9, -0.6), (3.0, 0.5)]:  # node, cell, cell, clamped
        q = np.array([0.1, th1, th2, 2e-3, -1e-4])
        qd = np.array([0.01, 0.2, -0.1, 0.05, 0.01])
        out = ctrl.evaluate(0.7, q, qd, np.zeros(3))
        z = np.concatenate([q[3:], out["e"], qd[3:], out["ed"]])
        np.testing.assert_allclose(out["F"], -ref.gain(th1, th2) @ z, rtol=1e-12, atol=1e-14)
    # bilinear: the gain at a cell centre is the mean of its four corners
    G = spec.schedule_gains
    np.testing.assert_allclose(ref.gain(1.25, -0.75), (G[0, 0] + G[0, 1] + G[1, 0] + G[1, 1]) / 4, rtol=1e-12)


def test_scheduled_closed_loop_matches_the_numpy_reference(paper):
    s = _scheduled(paper, [1.0, 1.5, 2.0], [-1.0, -0.5, 0.0])
    cpp = run(s)
    ref = reference_control.simulate(s, specs.controller_spec(s), backend="numpy")
    n = ref["t"].shape[0]
    for key in ("q", "tau", "F"):
        assert np.max(np.abs(cpp[key][:n] - ref[key])) <= 1e-9 * max(1.0, float(np.max(np.abs(ref[key])))), key


@pytest.mark.parametrize(
    ("lqr", "needle"),
    [
        ({"schedule_theta1": [1.0, 2.0]}, "together"),
        ({"schedule_theta1": [1.0, 1.0], "schedule_theta2": [0.0]}, "increasing"),
        ({"schedule_theta1": [], "schedule_theta2": [0.0]}, "schedule_theta1"),
    ],
)
def test_bad_schedules_are_refused(lqr, needle):
    with pytest.raises(ConfigError, match=needle):
        scenario_from_mapping({"lqr": lqr})


def test_cpp_refuses_a_gain_table_of_the_wrong_size():
    h = _core.HybridConfig()
    with pytest.raises(ValueError, match="set_gain_schedule"):
        h.set_gain_schedule(np.array([0.0, 1.0]), np.array([0.0]), np.zeros((2, 2, 3, 10)))
