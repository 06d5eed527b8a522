"""h(q, q') is what Lagrange's equations make of T = 1/2 q'^T D(q) q' and U = 1/2 eta^T K eta.

    h = D'(q) q' - 1/2 d/dq (q'^T D q') + [0; K eta],    D' = sum_j dD/dq_j q'_j,

with every derivative of D taken by central differences of ``Plant.mass_matrix`` (so the test
uses only D, never the C++ bias-force code). The step 1e-5 balances the O(step^2) truncation
(~1e-11 relative for these smooth, O(1)-scale functions of q) against rounding
(~eps / step ~ 1e-11); the required 1e-7 is four orders of magnitude above both.

The velocity-product part C(q, q') q' = h(q, q') - h(q, 0) is checked on its own as well, so
that the stiffness term (which is large for the higher modes) cannot hide an error in it.
"""

from __future__ import annotations

import flexspace
import numpy as np
import pytest
from flexspace import PlantParams

STEP = 1e-5
RTOL = 1e-7


def lagrangian_velocity_terms(plant: flexspace.Plant, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    nd = q.size
    dD = np.empty((nd, nd, nd))  # dD[j] = dD/dq_j
    for j in range(nd):
        dq = np.zeros(nd)
        dq[j] = STEP
        dD[j] = (plant.mass_matrix(q + dq) - plant.mass_matrix(q - dq)) / (2 * STEP)
    D_dot = np.tensordot(qd, dD, axes=1)
    grad_T = 0.5 * np.einsum("jab,a,b->j", dD, qd, qd)
    return D_dot @ qd - grad_T


CASES = [(n, "cantilever") for n in range(1, 7)] + [(n, "polynomial") for n in (1, 2, 4, 6)]


@pytest.mark.parametrize(("n", "shapes"), CASES)
def test_bias_forces_match_lagrangian_by_central_differences(n: int, shapes: str) -> None:
    plant = flexspace.Plant(PlantParams.paper(n_modes=n, shapes=shapes))
    K = plant.stiffness
    rng = np.random.default_rng(300 + 10 * n + len(shapes))
    for eta_scale in (0.01, 0.2):
        for _ in range(4):
            q = np.concatenate([rng.uniform(-np.pi, np.pi, 3), eta_scale * rng.standard_normal(n)])
            qd = rng.standard_normal(3 + n)
            c_fd = lagrangian_velocity_terms(plant, q, qd)
            h_fd = c_fd.copy()
            h_fd[3:] += K @ q[3:]

            h = plant.bias_forces(q, qd)
            assert np.linalg.norm(h - h_fd) <= RTOL * np.linalg.norm(h_fd)
            c = h - plant.bias_forces(q, np.zeros_like(qd))
            assert np.linalg.norm(c - c_fd) <= RTOL * np.linalg.norm(c_fd)


def test_bias_forces_at_rest_are_the_elastic_forces() -> None:
    plant = flexspace.Plant(PlantParams.paper(n_modes=3))
    rng = np.random.default_rng(4)
    q = np.concatenate([rng.uniform(-np.pi, np.pi, 3), 0.05 * rng.standard_normal(3)])
    h = plant.bias_forces(q, np.zeros(6))
    np.testing.assert_array_equal(h[:3], 0.0)
    np.testing.assert_allclose(h[3:], plant.stiffness @ q[3:], rtol=1e-15)


def test_bias_forces_are_quadratic_in_rates() -> None:
    """C(q, q') q' is homogeneous of degree 2 in q' (no damping by default)."""
    plant = flexspace.Plant(PlantParams.paper(n_modes=2))
    rng = np.random.default_rng(6)
    q = np.concatenate([rng.uniform(-np.pi, np.pi, 3), 0.05 * rng.standard_normal(2)])
    qd = rng.standard_normal(5)
    c1 = plant.bias_forces(q, qd) - plant.bias_forces(q, 0 * qd)
    c3 = plant.bias_forces(q, 3 * qd) - plant.bias_forces(q, 0 * qd)
    np.testing.assert_allclose(c3, 9 * c1, rtol=1e-12, atol=1e-12 * np.abs(c3).max())


def test_modal_damping_adds_its_viscous_force() -> None:
    """With damping ratios zeta_i, h gains C_d eta', C_d = diag(2 zeta_i sqrt(k_i m_i)),
    m_i = rho int phi_i^2 dx (the default is undamped, as in the paper)."""
    zeta = (0.01, 0.05)
    base = PlantParams.paper()
    damped = flexspace.Plant(base.replace(damping_ratio=zeta))
    plant = flexspace.Plant(base)
    m_modal = base.rho * np.diag(plant.shape_gram)
    C_d = np.diag(2 * np.array(zeta) * np.sqrt(np.diag(plant.stiffness) * m_modal))
    np.testing.assert_allclose(damped.damping, C_d, rtol=1e-14)
    np.testing.assert_array_equal(plant.damping, 0.0)
    rng = np.random.default_rng(8)
    q = np.concatenate([rng.uniform(-np.pi, np.pi, 3), 0.05 * rng.standard_normal(2)])
    qd = rng.standard_normal(5)
    extra = damped.bias_forces(q, qd) - plant.bias_forces(q, qd)
    np.testing.assert_allclose(extra[3:], C_d @ qd[3:], rtol=1e-12)
    np.testing.assert_allclose(extra[:3], 0.0, atol=1e-14)
