"""The pure-NumPy reference closed loop (flexspace.reference_control, with the NumPy plant of
flexspace.reference_dynamics) and the C++ closed loop run the same design to round-off.

Short runs: the RBF-only loop amplifies round-off (see docs/reproduction.md), so agreement is
checked over 0.2 s, where it is still a test of the equations and not of chaos."""

import dataclasses

import numpy as np
import pytest
from flexspace import bundled_scenario, reference_control, specs
from flexspace.config import load_scenario
from flexspace.simulation import run


@pytest.mark.parametrize("scheme", ["computed_torque", "rbf", "hybrid", "hybrid_without_rbf"])
@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_numpy_reference_matches_cpp(scheme, mode):
    s = load_scenario(bundled_scenario("paper")).with_scheme(scheme)
    s = dataclasses.replace(s, simulation=dataclasses.replace(s.simulation, duration=0.2, mode=mode))
    cpp = run(s)
    ref = reference_control.simulate(s, specs.controller_spec(s), backend="numpy")
    assert ref["status"] == "" and cpp.completed  # 0.2 s: completed, tracking not yet verifiable
    n = ref["t"].shape[0]
    assert cpp["t"].shape[0] >= n
    for key in ("q", "qd", "tau", "th_h", "f_hat", "F", "weight_norm"):
        a, b = cpp[key][:n], ref[key]
        scale = max(1.0, float(np.max(np.abs(b))))
        assert np.max(np.abs(a - b)) <= 1e-9 * scale, key


@pytest.mark.parametrize("bound", ["projection", "sigma"])
def test_numpy_reference_matches_cpp_with_weight_bounds(bound):
    s = load_scenario(bundled_scenario("paper")).with_scheme("hybrid")
    rbf = dataclasses.replace(s.rbf, bound=bound, max_weight_norm=5.0, sigma=0.05)
    s = dataclasses.replace(s, rbf=rbf, simulation=dataclasses.replace(s.simulation, duration=0.2))
    cpp = run(s)
    ref = reference_control.simulate(s, specs.controller_spec(s), backend="numpy")
    n = ref["t"].shape[0]
    if bound == "projection":
        assert np.max(cpp["weight_norm"]) <= 5.0 + 1e-12 and np.max(cpp["weight_norm"]) > 4.0  # the bound is active
    for key in ("q", "tau", "weight_norm"):
        assert np.max(np.abs(cpp[key][:n] - ref[key])) <= 1e-9 * max(1.0, float(np.max(np.abs(ref[key])))), key


@pytest.mark.parametrize("scheme", ["rbf", "hybrid"])
def test_numpy_reference_matches_cpp_with_the_error_inputs(scheme):
    # The RBF fed (e_r, e_r') = (th - reference, its rate): under the hybrid trajectory the
    # reference is th_h, so this also checks which error the network sees.
    from flexspace.paper import error_inputs_scenario

    s = error_inputs_scenario(load_scenario(bundled_scenario("paper"))).with_scheme(scheme)
    s = s.replace("simulation", duration=0.2)
    cpp = run(s)
    ref = reference_control.simulate(s, specs.controller_spec(s), backend="numpy")
    n = ref["t"].shape[0]
    assert np.max(cpp["weight_norm"]) > 1e-3  # the network adapts: its inputs reach it
    for key in ("q", "tau", "f_hat", "weight_norm"):
        assert np.max(np.abs(cpp[key][:n] - ref[key])) <= 1e-9 * max(1.0, float(np.max(np.abs(ref[key])))), key
    states = run(load_scenario(bundled_scenario("paper")).with_scheme(scheme).replace("simulation", duration=0.2))
    assert np.max(np.abs(states["f_hat"] - cpp["f_hat"])) > 1e-6  # another input set, another compensation
