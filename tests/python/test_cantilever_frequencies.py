"""Cantilever limit, the shape functions and the modal stiffness.

* Roots of 1 + cos z cosh z = 0 are solved (not tabulated), to rounding.
* The unnormalised eigenfunctions satisfy the clamped-free boundary conditions, phi_i(l2) = +-2
  and int phi_i^2 = l2; int phi_i and int x phi_i have closed forms 2 s_i / b_i and 2 / b_i^2;
  K_ii = EI int phi_i''^2 = EI b_i^4 l2; for the paper's numbers k_1 = 494.4945 N m and
  k_2 = 19420.75 N m (docs/conventions.md, C3), to 1e-6 relative.
* Base mass and inertia made huge (1e9) and the joints locked: the link is a cantilever on an
  immovable root, so its frequencies are b_i^2 sqrt(EI / rho), to 1e-6 relative, for every mode
  up to the twelfth (the roots beyond the table's six from 50-digit arithmetic). The residual
  coupling to the base is O(m_arm / m0, J_arm / J0) ~ 1e-9, and is checked to shrink as 1/m0.
"""

from __future__ import annotations

import flexspace
import mpmath
import numpy as np
import pytest
from flexspace import PlantParams, _core

# b_i l2 to 20 digits (Blevins, "Formulas for natural frequency and mode shape", Table 8-1).
ROOTS = np.array(
    [
        1.87510406871196116645,
        4.69409113297417457643,
        7.85475743823761256486,
        10.9955407348754669909,
        14.1371683910464705809,
        17.2787595320882363913,
    ]
)
Q_PAPER = np.array([0.1, 1.5, -0.5])


def _roots_of_the_frequency_equation(count: int) -> np.ndarray:
    """The first `count` roots of 1 + cos z cosh z = 0 in 50-digit arithmetic, where the equation
    can be solved as written (in double, cosh z ~ 2e15 at the twelfth root swamps it)."""
    with mpmath.workdps(50):
        f = lambda z: 1 + mpmath.cos(z) * mpmath.cosh(z)  # noqa: E731
        return np.array([float(mpmath.findroot(f, (i - 0.5) * mpmath.pi)) for i in range(1, count + 1)])


ROOTS_12 = _roots_of_the_frequency_equation(12)


def test_cantilever_roots_solve_the_frequency_equation() -> None:
    np.testing.assert_allclose(ROOTS_12[:6], ROOTS, rtol=2e-16)  # the reference against the table
    for i in range(1, 13):
        z = _core.cantilever_root(i)
        assert z == pytest.approx(ROOTS_12[i - 1], rel=2e-16, abs=0)
        # cos z + 1/cosh z is the frequency equation divided by cosh z (well scaled); rounding z
        # to a double alone leaves a residual of up to |g'(z)| ulp(z) / 2.
        slope = abs(np.sin(z) + np.tanh(z) / np.cosh(z))
        assert abs(np.cos(z) + 1 / np.cosh(z)) <= slope * np.spacing(z) + 4 * np.finfo(float).eps
    plant = flexspace.Plant(PlantParams.paper(n_modes=12, l2=2.5))
    np.testing.assert_allclose(plant.wavenumbers * 2.5, ROOTS_12, rtol=2e-16)


@pytest.mark.parametrize("l2", [1.0, 0.3, 4.0])
def test_cantilever_shape_normalisation_and_boundary_conditions(l2: float) -> None:
    plant = flexspace.Plant(PlantParams.paper(n_modes=12, l2=l2))
    fam = _core.ShapeFamily.cantilever
    ends = np.array([0.0, l2])
    for i in range(1, 13):
        scale = (ROOTS_12[i - 1] / l2) ** np.arange(4)
        phi = _core.shape_function(fam, i, l2, ends, 0)
        dphi = _core.shape_function(fam, i, l2, ends, 1)
        ddphi = _core.shape_function(fam, i, l2, ends, 2)
        assert abs(phi[0]) <= 1e-13 and abs(dphi[0]) <= 1e-13 * scale[1]  # clamped root
        assert abs(ddphi[1]) <= 1e-12 * scale[2]  # free tip: no bending moment
        assert abs(phi[1]) == pytest.approx(2.0, rel=1e-13)  # unnormalised form: +-2 at the tip
    np.testing.assert_allclose(np.diag(plant.shape_gram), l2, rtol=1e-13)  # int phi_i^2 = l2
    np.testing.assert_array_equal(plant.shape_gram - np.diag(np.diag(plant.shape_gram)), 0.0)


@pytest.mark.parametrize("l2", [1.0, 0.3, 4.0])
def test_cantilever_modal_integrals_match_closed_forms(l2: float) -> None:
    """phi^(4) = b^4 phi with phi(0) = phi^(1)(0) = phi^(2)(l2) = phi^(3)(l2) = 0 integrates by
    parts to int phi dx = -phi^(3)(0) / b^4 = 2 s / b and int x phi dx = phi^(2)(0) / b^4 = 2 / b^2
    (closed forms the C++ core does not use: it integrates by composite Gauss-Legendre)."""
    plant = flexspace.Plant(PlantParams.paper(n_modes=12, l2=l2))
    bl = ROOTS_12
    b = bl / l2
    s = (np.cosh(bl) + np.cos(bl)) / (np.sinh(bl) + np.sin(bl))
    # The high modes' integrals are small against their integrands (|phi| <= 2 over the length):
    # the quadrature's rounding is a few eps of int |x^k phi| dx ~ l2^(k+1), hence the atol.
    np.testing.assert_allclose(plant.shape_integral, 2 * s / b, rtol=1e-13, atol=1e-14 * l2)
    np.testing.assert_allclose(plant.shape_first_moment, 2 / b**2, rtol=1e-13, atol=1e-14 * l2**2)


@pytest.mark.parametrize("EI,l2", [(40.0, 1.0), (7.5, 2.0), (1e3, 0.5)])
def test_modal_stiffness_is_EI_b4_l2(EI: float, l2: float) -> None:
    plant = flexspace.Plant(PlantParams.paper(n_modes=12, EI=EI, l2=l2))
    b = ROOTS_12 / l2
    np.testing.assert_allclose(np.diag(plant.stiffness), EI * b**4 * l2, rtol=1e-13)
    assert np.count_nonzero(plant.stiffness - np.diag(np.diag(plant.stiffness))) == 0


def test_paper_modal_stiffness_values() -> None:
    K = flexspace.Plant(PlantParams.paper()).stiffness
    assert K.shape == (2, 2)
    assert K[0, 0] == pytest.approx(494.4945, rel=1e-6)
    assert K[1, 1] == pytest.approx(19420.75, rel=1e-6)


def clamped_frequencies(params: PlantParams) -> np.ndarray:
    return ROOTS_12[: params.n_modes] ** 2 / params.l2**2 * np.sqrt(params.EI / params.rho)


@pytest.mark.parametrize("n", [2, 6, 12])
@pytest.mark.parametrize(
    "overrides",
    [{}, {"EI": 12.0, "rho": 0.4, "l2": 1.7}, {"l0": 0.3, "l1": 0.8, "a1": 0.1, "m1": 9.0, "J1": 0.5}],
)
def test_huge_base_with_locked_joints_gives_cantilever_frequencies(n: int, overrides: dict) -> None:
    params = PlantParams.paper(n_modes=n, m0=1e9, J0=1e9, **overrides)
    plant = flexspace.Plant(params)
    rng = np.random.default_rng(n)
    for th in [Q_PAPER, rng.uniform(-np.pi, np.pi, 3)]:
        q = np.concatenate([th, np.zeros(n)])
        w = plant.natural_frequencies(q, joints="locked")
        assert w.shape == (n,)
        np.testing.assert_allclose(w, clamped_frequencies(params), rtol=1e-6)
        # with the base attitude locked too the answer is the same limit
        np.testing.assert_allclose(
            plant.natural_frequencies(q, joints="clamped"), clamped_frequencies(params), rtol=1e-6
        )


def test_cantilever_limit_converges_as_one_over_base_mass() -> None:
    errors = []
    for big in (1e5, 1e6, 1e7):
        params = PlantParams.paper(m0=big, J0=big)
        w = flexspace.Plant(params).natural_frequencies(np.concatenate([Q_PAPER, [0.0, 0.0]]), joints="locked")
        errors.append(w / clamped_frequencies(params) - 1)
    errors = np.array(errors)
    assert np.all(errors > 0)  # a finite base adds flexibility of the root: frequencies are higher
    np.testing.assert_allclose(errors[:-1] / errors[1:], 10.0, rtol=1e-3)


def test_polynomial_shapes_give_ritz_upper_bounds() -> None:
    """Admissible (non-eigen) shapes: Rayleigh-Ritz frequencies lie above the exact ones and
    fall towards them as modes are added."""
    exact = clamped_frequencies(PlantParams.paper(n_modes=2))
    previous = np.full(2, np.inf)
    for n in range(2, 7):
        params = PlantParams.paper(n_modes=n, m0=1e9, J0=1e9, shapes="polynomial")
        w = flexspace.Plant(params).natural_frequencies(np.zeros(3 + n), joints="clamped")[:2]
        assert np.all(w >= exact * (1 - 1e-8))
        assert np.all(w <= previous * (1 + 1e-12))
        previous = w
    assert previous[0] == pytest.approx(exact[0], rel=1e-7)
