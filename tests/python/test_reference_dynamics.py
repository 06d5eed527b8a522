"""flexspace.reference_dynamics (pure NumPy, mass points relative to the centre of mass, its own
quadrature rule and shape-function code) agrees with the C++ core to ~1e-10.

D and h are compared entry-wise against their norms (both are computed to rounding, so the
observed differences are ~1e-15). q'' is compared directly for the well-conditioned cantilever
basis; for every basis, each side's q'' is also checked to satisfy the *other* side's
equations to 1e-10 (a backward error), which is the meaningful statement when D is
ill-conditioned (the polynomial basis with 6 modes has cond(D) ~ 1e11, so any two correct
solvers may differ in q'' by cond(D) * eps ~ 1e-5 relative).
"""

from __future__ import annotations

import flexspace
import numpy as np
import pytest
from flexspace import PlantParams, _core
from flexspace import reference_dynamics as ref

TOL = 1e-10
CASES = [(n, s) for s in ("cantilever", "polynomial") for n in range(1, 7)]


def random_states(rng: np.random.Generator, n: int, count: int = 8):
    for k in range(count):
        eta_scale = 0.01 if k % 2 else 0.2
        q = np.concatenate([rng.uniform(-np.pi, np.pi, 3), eta_scale * rng.standard_normal(n)])
        yield q, rng.standard_normal(3 + n), 3 * rng.standard_normal(3)


@pytest.mark.parametrize(("n", "shapes"), CASES)
def test_reference_mass_matrix_and_bias_agree_with_cpp(n: int, shapes: str) -> None:
    params = PlantParams.paper(n_modes=n, shapes=shapes)
    plant = flexspace.Plant(params)
    rng = np.random.default_rng(400 + n + 10 * len(shapes))
    for q, qd, _ in random_states(rng, n):
        D = plant.mass_matrix(q)
        np.testing.assert_allclose(ref.mass_matrix(params, q), D, rtol=0, atol=TOL * np.abs(D).max())
        h = plant.bias_forces(q, qd)
        np.testing.assert_allclose(ref.bias_forces(params, q, qd), h, rtol=0, atol=TOL * np.abs(h).max())
        D2, h2 = ref.mass_matrix_and_bias(params, q, qd)
        np.testing.assert_array_equal(D2, ref.mass_matrix(params, q))
        np.testing.assert_array_equal(h2, ref.bias_forces(params, q, qd))
        assert ref.kinetic_energy(params, q, qd) == pytest.approx(plant.kinetic_energy(q, qd), rel=TOL)


@pytest.mark.parametrize(("n", "shapes"), CASES)
def test_reference_forward_dynamics_agrees_with_cpp(n: int, shapes: str) -> None:
    params = PlantParams.paper(n_modes=n, shapes=shapes)
    plant = flexspace.Plant(params)
    rng = np.random.default_rng(500 + n + 10 * len(shapes))
    for q, qd, tau in random_states(rng, n):
        a_cpp = plant.forward_dynamics(q, qd, tau)
        a_ref = ref.forward_dynamics(params, q, qd, tau)
        D, h = plant.mass_matrix(q), plant.bias_forces(q, qd)
        Dr, hr = ref.mass_matrix_and_bias(params, q, qd)
        rhs = np.concatenate([tau, np.zeros(n)])
        for DD, hh, a in ((D, h, a_ref), (Dr, hr, a_cpp)):
            scale = np.abs(DD).max() * np.abs(a).max() + np.abs(hh).max() + np.abs(tau).max()
            np.testing.assert_allclose(DD @ a + hh, rhs, rtol=0, atol=TOL * scale)
        if shapes == "cantilever":
            np.testing.assert_allclose(a_ref, a_cpp, rtol=0, atol=TOL * np.abs(a_cpp).max())


def test_reference_with_damping_and_other_parameters_agrees_with_cpp() -> None:
    params = PlantParams(
        m0=5.0, l0=0.6, J0=2.0, m1=1.5, l1=1.4, a1=0.2, J1=0.3, l2=2.2, rho=0.7, EI=15.0, n_modes=3,
        damping_ratio=(0.02, 0.05, 0.1),
    )  # fmt: skip
    plant = flexspace.Plant(params)
    np.testing.assert_allclose(ref.damping_matrix(params), plant.damping, rtol=1e-13)
    rng = np.random.default_rng(3)
    for q, qd, tau in random_states(rng, 3):
        h = plant.bias_forces(q, qd)
        np.testing.assert_allclose(ref.bias_forces(params, q, qd), h, rtol=0, atol=TOL * np.abs(h).max())
        a = plant.forward_dynamics(q, qd, tau)
        np.testing.assert_allclose(ref.forward_dynamics(params, q, qd, tau), a, rtol=0, atol=TOL * np.abs(a).max())


@pytest.mark.parametrize("shapes", ["cantilever", "polynomial"])
def test_reference_shapes_and_stiffness_agree_with_cpp(shapes: str) -> None:
    params = PlantParams.paper(n_modes=6, shapes=shapes, l2=1.7, EI=25.0)
    plant = flexspace.Plant(params)
    family = getattr(_core.ShapeFamily, shapes)
    x = np.linspace(0.0, params.l2, 57)
    for d in range(3):
        phi = ref.shape_functions(params, x, derivative=d)
        for i in range(6):
            cpp = _core.shape_function(family, i + 1, params.l2, x, d)
            np.testing.assert_allclose(phi[i], cpp, rtol=0, atol=1e-12 * np.abs(cpp).max())
    K = plant.stiffness
    np.testing.assert_allclose(ref.stiffness_matrix(params), K, rtol=0, atol=1e-12 * np.abs(K).max())
    if shapes == "cantilever":
        np.testing.assert_allclose(ref.cantilever_roots(6), plant.wavenumbers * params.l2, rtol=1e-15)


def test_reference_precomputation_is_cached_per_parameter_set() -> None:
    a = PlantParams.paper(n_modes=3)
    assert ref.beam_samples(a) is ref.beam_samples(PlantParams.paper(n_modes=3))
    assert ref.beam_samples(a) is not ref.beam_samples(PlantParams.paper(n_modes=4))
    assert not ref.beam_samples(a).phi.flags.writeable
