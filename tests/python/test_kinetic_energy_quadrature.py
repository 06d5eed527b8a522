"""1/2 q'^T D q' equals the kinetic energy of the bodies sampled as mass points.

The construction here shares nothing with the C++ core but the conventions: it writes down the
*positions* of docs/conventions.md, C2 (base centroid, link-1 centroid, the deformed beam
x e(phi2) + u(x) n(phi2) sampled at Gauss-Legendre nodes), gets every velocity by complex-step
differentiation of those positions along q' (exact to rounding, no subtraction), gives the base
an arbitrary inertial translation velocity v0, and eliminates the translation by Koenig's
theorem:

    T = 1/2 sum m_b |v_b|^2 + 1/2 J0 phi0'^2 + 1/2 J1 phi1'^2 - 1/2 M |v_c|^2,
    v_c = (1/M) sum m_b v_b.

The result must not depend on v0 (only the motion relative to the centre of mass carries
energy in the free-floating system) and must equal 1/2 q'^T D q' to 1e-10 relative.

The cantilever shapes are evaluated from the spec's formula in extended precision
(numpy.longdouble), which keeps the cancellation of cosh(bx) against s sinh(bx) (for b_6 l2 =
17.3, cosh ~ 1.6e7) well below 1e-10.
"""

from __future__ import annotations

import flexspace
import numpy as np
import pytest
from flexspace import PlantParams

PANELS, POINTS = 8, 24  # exact to rounding for these entire integrands (wavenumbers <= 17.3/l2)


def cantilever_roots_longdouble(n: int) -> np.ndarray:
    """Roots of 1 + cos z cosh z = 0 by Newton on cos z + 1/cosh z, in extended precision."""
    z = (np.arange(1, n + 1, dtype=np.longdouble) - np.longdouble(0.5)) * np.pi
    for _ in range(60):
        z = z - (np.cos(z) + 1 / np.cosh(z)) / (-np.sin(z) - np.tanh(z) / np.cosh(z))
    return z


def shapes_at(params: PlantParams, x: np.ndarray) -> np.ndarray:
    """phi_i(x), shape (n, len(x)), straight from the spec's formula."""
    n, l2 = params.n_modes, params.l2
    if params.shapes == "polynomial":
        return (x[None, :] / l2) ** np.arange(2, n + 2)[:, None]
    bl = cantilever_roots_longdouble(n)[:, None]
    bx = bl / np.longdouble(l2) * x.astype(np.longdouble)[None, :]
    s = (np.cosh(bl) + np.cos(bl)) / (np.sinh(bl) + np.sin(bl))
    phi = np.cosh(bx) - np.cos(bx) - s * (np.sinh(bx) - np.sin(bx))
    return phi.astype(float)


def beam_nodes(l2: float) -> tuple[np.ndarray, np.ndarray]:
    g, w = np.polynomial.legendre.leggauss(POINTS)
    h = l2 / PANELS
    x = (h * np.arange(PANELS)[:, None] + 0.5 * h * (g + 1.0)).ravel()
    return x, np.tile(0.5 * h * w, PANELS)


def positions(params: PlantParams, q: np.ndarray, phi: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Positions relative to O0 of [C1, beam nodes...], shape (1 + G, 2); q may be complex."""

    def e(a):
        return np.array([np.cos(a), np.sin(a)])

    def nrm(a):
        return np.array([-np.sin(a), np.cos(a)])

    p = params
    ph0, ph1, ph2 = q[0], q[0] + q[1], q[0] + q[1] + q[2]
    c1 = p.l0 * e(ph0) + p.a1 * e(ph1)
    o2 = p.l0 * e(ph0) + p.l1 * e(ph1)
    u = q[3:] @ phi
    beam = o2[:, None] + x[None, :] * e(ph2)[:, None] + u[None, :] * nrm(ph2)[:, None]
    return np.vstack([c1[None, :], beam.T])


def mass_point_kinetic_energy(params: PlantParams, q: np.ndarray, qd: np.ndarray, v0: np.ndarray) -> float:
    x, w = beam_nodes(params.l2)
    phi = shapes_at(params, x)
    step = 1e-30  # complex step: v = Im r(q + i step q') / step, exact to rounding
    v_rel = positions(params, q + 1j * step * qd, phi, x).imag / step
    masses = np.concatenate(([params.m0, params.m1], params.rho * w))
    v = np.vstack([np.zeros((1, 2)), v_rel]) + v0[None, :]  # base centroid, C1, beam
    M = masses.sum()
    vc = masses @ v / M
    w0, w1 = qd[0], qd[0] + qd[1]
    T_points = 0.5 * np.sum(masses * np.sum(v**2, axis=1))
    return T_points - 0.5 * M * vc @ vc + 0.5 * params.J0 * w0**2 + 0.5 * params.J1 * w1**2


CASES = [(n, "cantilever") for n in range(1, 7)] + [(n, "polynomial") for n in (1, 3, 6)]


@pytest.mark.parametrize(("n", "shapes"), CASES)
def test_kinetic_energy_equals_mass_point_quadrature(n: int, shapes: str) -> None:
    params = PlantParams.paper(n_modes=n, shapes=shapes)
    plant = flexspace.Plant(params)
    rng = np.random.default_rng(50 + n + len(shapes))
    for eta_scale in (0.01, 0.2):
        for _ in range(10):
            q = np.concatenate([rng.uniform(-np.pi, np.pi, 3), eta_scale * rng.standard_normal(n)])
            qd = rng.standard_normal(3 + n)
            v0 = 0.5 * rng.standard_normal(2)
            T_ref = mass_point_kinetic_energy(params, q, qd, v0)
            T = 0.5 * qd @ plant.mass_matrix(q) @ qd
            assert T == pytest.approx(T_ref, rel=1e-10)
            assert plant.kinetic_energy(q, qd) == pytest.approx(T_ref, rel=1e-10)


def test_kinetic_energy_for_non_paper_parameters() -> None:
    params = PlantParams(m0=7.0, l0=0.4, J0=1.3, m1=3.5, l1=1.2, a1=0.9, J1=0.2, l2=2.5, rho=0.3, EI=12.0, n_modes=4)
    plant = flexspace.Plant(params)
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = np.concatenate([rng.uniform(-np.pi, np.pi, 3), 0.1 * rng.standard_normal(4)])
        qd = rng.standard_normal(7)
        T_ref = mass_point_kinetic_energy(params, q, qd, rng.standard_normal(2))
        assert 0.5 * qd @ plant.mass_matrix(q) @ qd == pytest.approx(T_ref, rel=1e-10)


def test_base_translation_carries_no_energy() -> None:
    """Koenig: the mass-point energy is the same for any base velocity (a check of the test)."""
    params = PlantParams.paper(n_modes=3)
    rng = np.random.default_rng(9)
    q = np.concatenate([rng.uniform(-np.pi, np.pi, 3), 0.05 * rng.standard_normal(3)])
    qd = rng.standard_normal(6)
    T0 = mass_point_kinetic_energy(params, q, qd, np.zeros(2))
    for v0 in rng.standard_normal((5, 2)):
        assert mass_point_kinetic_energy(params, q, qd, v0) == pytest.approx(T0, rel=1e-13)
