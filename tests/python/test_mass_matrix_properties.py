"""D(q) is symmetric positive definite and does not depend on the base attitude th0.

Checked on seeded random states for every supported number of modes (1..12 for the cantilever
shapes, 1..6 for the polynomial ones, whose Gram matrix is numerically singular beyond), for both
shape families, and for random (valid) parameter sets. The deflections drawn are far larger than the
controller ever sees (up to ~0.3 m): the model is exact, with no small-deflection truncation,
so these properties must hold for any eta.
"""

from __future__ import annotations

import flexspace
import numpy as np
import pytest
from flexspace import PlantParams

EPS = np.finfo(float).eps
N_STATES = 20


def random_state(rng: np.random.Generator, n: int, eta_scale: float = 0.1) -> np.ndarray:
    q = np.empty(3 + n)
    q[:3] = rng.uniform(-np.pi, np.pi, 3)
    q[3:] = eta_scale * rng.standard_normal(n)
    return q


def random_params(rng: np.random.Generator, n: int, shapes: str) -> PlantParams:
    def pos(lo: float, hi: float) -> float:
        return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))

    l1 = pos(0.2, 5.0)
    return PlantParams(
        m0=pos(1.0, 1e3),
        l0=pos(0.1, 3.0),
        J0=pos(0.1, 1e3),
        m1=pos(0.1, 20.0),
        l1=l1,
        a1=float(rng.uniform(0.0, l1)),
        J1=pos(0.01, 20.0),
        l2=pos(0.2, 5.0),
        rho=pos(0.05, 10.0),
        EI=pos(1.0, 1e4),
        n_modes=n,
        shapes=shapes,
    )


def check_symmetric_positive_definite(D: np.ndarray) -> None:
    scale = np.linalg.norm(D, 2)
    nd = D.shape[0]
    # Symmetric up to rounding of the assembly.
    assert np.max(np.abs(D - D.T)) <= 10 * nd * EPS * scale
    # Positive definite: Cholesky succeeds and the smallest eigenvalue is clear of the rounding
    # level of the matrix (eigenvalues of a symmetric matrix are perturbed by <= ||dD||).
    np.linalg.cholesky(D)
    lam = np.linalg.eigvalsh(0.5 * (D + D.T))
    assert lam[0] > 100 * nd * EPS * scale, (lam, scale)


CASES = [(n, "cantilever") for n in range(1, 13)] + [(n, "polynomial") for n in range(1, 7)]


@pytest.mark.parametrize(("n", "shapes"), CASES)
def test_mass_matrix_symmetric_positive_definite(n: int, shapes: str) -> None:
    plant = flexspace.Plant(PlantParams.paper(n_modes=n, shapes=shapes))
    rng = np.random.default_rng(1000 * n + len(shapes))
    for eta_scale in (0.01, 0.3):
        for _ in range(N_STATES):
            D = plant.mass_matrix(random_state(rng, n, eta_scale))
            assert D.shape == (3 + n, 3 + n)
            check_symmetric_positive_definite(D)


@pytest.mark.parametrize(("n", "shapes"), CASES)
def test_mass_matrix_independent_of_base_attitude(n: int, shapes: str) -> None:
    plant = flexspace.Plant(PlantParams.paper(n_modes=n, shapes=shapes))
    rng = np.random.default_rng(2000 * n + len(shapes))
    for _ in range(N_STATES):
        q = random_state(rng, n)
        qd = rng.standard_normal(3 + n)
        D = plant.mass_matrix(q)
        h = plant.bias_forces(q, qd)
        for th0 in rng.uniform(-10.0, 10.0, 3):
            q2 = q.copy()
            q2[0] = th0
            # Only cos/sin of th0 enter, so a change of th0 alters D by rounding only.
            np.testing.assert_allclose(plant.mass_matrix(q2), D, rtol=0, atol=1e-13 * np.abs(D).max())
            # The same rotational symmetry holds for the bias forces.
            np.testing.assert_allclose(plant.bias_forces(q2, qd), h, rtol=0, atol=1e-12 * np.abs(h).max())


@pytest.mark.parametrize("shapes", ["cantilever", "polynomial"])
def test_mass_matrix_properties_for_random_parameters(shapes: str) -> None:
    rng = np.random.default_rng(7 + len(shapes))
    for n in range(1, 13 if shapes == "cantilever" else 7):
        params = random_params(rng, n, shapes)
        plant = flexspace.Plant(params)
        for _ in range(5):
            q = random_state(rng, n, 0.05 * params.l2)
            D = plant.mass_matrix(q)
            check_symmetric_positive_definite(D)
            q2 = q.copy()
            q2[0] += rng.uniform(-np.pi, np.pi)
            np.testing.assert_allclose(plant.mass_matrix(q2), D, rtol=0, atol=1e-13 * np.abs(D).max())


def test_kinetic_energy_is_the_mass_matrix_quadratic_form() -> None:
    plant = flexspace.Plant(PlantParams.paper())
    rng = np.random.default_rng(3)
    for _ in range(N_STATES):
        q = random_state(rng, 2)
        qd = rng.standard_normal(5)
        T = plant.kinetic_energy(q, qd)
        assert T == pytest.approx(0.5 * qd @ plant.mass_matrix(q) @ qd, rel=1e-14)
        assert plant.potential_energy(q) == pytest.approx(0.5 * q[3:] @ plant.stiffness @ q[3:], rel=1e-14)
        assert plant.energy(q, qd) == pytest.approx(T + plant.potential_energy(q), rel=1e-14)
