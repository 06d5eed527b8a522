"""The arm as built: joint rotors (and, below, the tip payload) against an independent Lagrangian.

The kinetic energy here is written from the positions of docs/conventions.md alone: the base,
the rigid link's centroid and the flexible link sampled as mass points, their velocities by
complex-step differentiation of the positions along q' (exact to rounding), the translation
eliminated by Koenig's theorem, and the rotary terms written from their definitions:

    T_rotor,i = 1/2 J_rotor,i (omega_up,i + N_i th_i')^2,  omega_up,1 = th0', omega_up,2 = th0' + th1'.

From that T alone (no D, no h of the core):

    D_ij = d^2 T / dq'_i dq'_j            (T is quadratic in q': exact by polarisation),
    h    = (d/dq (D q')) q' - dT/dq + [0; K eta]   (central differences in q).

The mode shapes are evaluated in 50-digit arithmetic (mpmath) from the textbook formula
cosh - cos - s (sinh - sin), so that the cancellation of cosh and s sinh at high b x cannot
hide in the reference.
"""

from __future__ import annotations

import functools
from pathlib import Path

import flexspace
import mpmath
import numpy as np
import pytest
from flexspace import PlantParams, _core
from flexspace import reference_dynamics as ref

PANELS, POINTS = 8, 24  # Gauss-Legendre, exact to rounding for these entire integrands
STEP = 1e-5  # central-difference step in q: truncation ~1e-11, rounding ~1e-11 relative

ROTORS = {"rotor_inertia": (1e-5, 2e-6), "gear_ratio": (100.0, 100.0)}  # reflected 0.1 and 0.02 kg m^2


@functools.cache
def cantilever_root_mp(i: int) -> mpmath.mpf:
    with mpmath.workdps(50):
        return mpmath.findroot(lambda z: mpmath.cos(z) + 1 / mpmath.cosh(z), (i - 0.5) * mpmath.pi)


@functools.cache
def shape_mp(i: int, l2: float, x: float, derivative: int) -> float:
    """phi_i^(d)(x), d = 0, 1, 2, in 50 digits from cosh bx - cos bx - s (sinh bx - sin bx)."""
    with mpmath.workdps(50):
        bl = cantilever_root_mp(i)
        b = bl / mpmath.mpf(l2)
        s = (mpmath.cosh(bl) + mpmath.cos(bl)) / (mpmath.sinh(bl) + mpmath.sin(bl))
        bx = b * mpmath.mpf(x)
        ch, sh, c, sn = mpmath.cosh(bx), mpmath.sinh(bx), mpmath.cos(bx), mpmath.sin(bx)
        forms = {0: ch - c - s * (sh - sn), 1: b * (sh + sn - s * (ch - c)), 2: b**2 * (ch + c - s * (sh + sn))}
        return float(forms[derivative])


def beam_nodes(l2: float) -> tuple[np.ndarray, np.ndarray]:
    g, w = np.polynomial.legendre.leggauss(POINTS)
    h = l2 / PANELS
    x = (h * np.arange(PANELS)[:, None] + 0.5 * h * (g + 1.0)).ravel()
    return x, np.tile(0.5 * h * w, PANELS)


@functools.cache
def beam_shapes(n: int, l2: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Nodes, weights, phi (n, G) at the nodes, and (phi(l2), phi'(l2)) of each mode."""
    x, w = beam_nodes(l2)
    phi = np.array([[shape_mp(i, l2, float(xk), 0) for xk in x] for i in range(1, n + 1)])
    tip = np.array([[shape_mp(i, l2, l2, d) for i in range(1, n + 1)] for d in (0, 1)])
    return x, w, phi, tip


def kinetic_energy(p: PlantParams, q: np.ndarray, qd: np.ndarray) -> float:
    """T(q, q') of the bodies as mass points plus the rotary terms (see the module docstring)."""
    x, w, phi, tip = beam_shapes(p.n_modes, p.l2)

    def e(a):
        return np.array([np.cos(a), np.sin(a)])

    def nrm(a):
        return np.array([-np.sin(a), np.cos(a)])

    def points(qq):
        ph0, ph1, ph2 = qq[0], qq[0] + qq[1], qq[0] + qq[1] + qq[2]
        o2 = p.l0 * e(ph0) + p.l1 * e(ph1)
        u = qq[3:] @ phi
        beam = o2[:, None] + x[None, :] * e(ph2)[:, None] + u[None, :] * nrm(ph2)[:, None]
        payload = o2 + p.l2 * e(ph2) + (qq[3:] @ tip[0]) * nrm(ph2)
        c1 = p.l0 * e(ph0) + p.a1 * e(ph1)
        return np.vstack([np.zeros((1, 2)), c1[None, :], beam.T, payload[None, :]])

    h = 1e-30
    v = points(q + 1j * h * qd).imag / h
    m = np.concatenate(([p.m0, p.m1], p.rho * w, [p.tip_mass]))
    vc = m @ v / m.sum()
    T = 0.5 * np.sum(m * np.sum(v**2, axis=1)) - 0.5 * m.sum() * vc @ vc
    w0, w1 = qd[0], qd[0] + qd[1]
    (j1, j2), (n1, n2) = p.rotor_inertia, p.gear_ratio
    T += 0.5 * p.J0 * w0**2 + 0.5 * p.J1 * w1**2
    T += 0.5 * j1 * (w0 + n1 * qd[1]) ** 2 + 0.5 * j2 * (w1 + n2 * qd[2]) ** 2
    # The payload turns with the tip's tangent, psi = phi2 + atan(u'(l2)); psi' by complex step.
    psi = lambda qq: qq[0] + qq[1] + qq[2] + np.arctan(qq[3:] @ tip[1])  # noqa: E731
    psi_rate = psi(q + 1j * h * qd).imag / h
    return float(T + 0.5 * p.tip_inertia * psi_rate**2)


def lagrangian_mass_matrix(p: PlantParams, q: np.ndarray) -> np.ndarray:
    nd = q.size
    eye = np.eye(nd)
    T = np.array([kinetic_energy(p, q, eye[i]) for i in range(nd)])
    D = np.diag(2.0 * T)
    for i in range(nd):
        for j in range(i):
            D[i, j] = D[j, i] = kinetic_energy(p, q, eye[i] + eye[j]) - T[i] - T[j]
    return D


def lagrangian_bias(p: PlantParams, q: np.ndarray, qd: np.ndarray, K: np.ndarray, step: float = STEP) -> np.ndarray:
    """(d/dq (D q')) q' - dT/dq + [0; K eta] by central differences of T (and of D q' from T)."""
    nd = q.size
    d = step * qd
    dp = (lagrangian_mass_matrix(p, q + d) - lagrangian_mass_matrix(p, q - d)) @ qd / (2 * step)
    grad = np.array(
        [
            (kinetic_energy(p, q + step * np.eye(nd)[j], qd) - kinetic_energy(p, q - step * np.eye(nd)[j], qd))
            / (2 * step)
            for j in range(nd)
        ]
    )
    h = dp - grad
    h[3:] += K @ q[3:]
    return h


def random_state(rng: np.random.Generator, n: int, eta_scale: float = 0.05):
    q = np.concatenate([rng.uniform(-np.pi, np.pi, 3), eta_scale * rng.standard_normal(n)])
    return q, rng.standard_normal(3 + n)


ROTOR_CASES = [
    dict(ROTORS),
    {"rotor_inertia": (3e-3, 0.0), "gear_ratio": (7.0, 1.0)},  # one rotor only, an odd ratio
    {"rotor_inertia": (0.0, 4e-4), "gear_ratio": (1.0, 25.0)},
]


@pytest.mark.parametrize("n", [1, 2, 4])
@pytest.mark.parametrize("extra", ROTOR_CASES)
def test_mass_matrix_and_bias_with_rotors_match_the_lagrangian(n: int, extra: dict) -> None:
    params = PlantParams.paper(n_modes=n, **extra)
    plant = flexspace.Plant(params)
    rng = np.random.default_rng(1700 + n)
    for _ in range(3):
        q, qd = random_state(rng, n)
        D_ref = lagrangian_mass_matrix(params, q)
        D = plant.mass_matrix(q)
        np.testing.assert_allclose(D, D_ref, rtol=0, atol=1e-10 * np.abs(D_ref).max())
        h_ref = lagrangian_bias(params, q, qd, plant.stiffness)
        h = plant.bias_forces(q, qd)
        assert np.linalg.norm(h - h_ref) <= 1e-7 * np.linalg.norm(h_ref)


def test_rotors_add_their_reflected_inertia_to_the_joints() -> None:
    """D(2, 2) grows by J_r,2 N_2^2 (the reflected inertia) and D(1, 1) by J_r,1 N_1^2 + J_r,2 (rotor 2
    rides on link 1), the coupling terms by the cross terms of (th0' + N1 th1')^2 and
    (th0' + th1' + N2 th2')^2."""
    base = flexspace.Plant(PlantParams.paper())
    built = flexspace.Plant(PlantParams.paper(**ROTORS))
    q = np.array([0.1, 1.5, -0.5, 3e-3, -1e-4])
    j1, j2, n1, n2 = 1e-5, 2e-6, 100.0, 100.0
    r1, r2 = np.array([1.0, n1, 0.0]), np.array([1.0, 1.0, n2])
    expected = j1 * np.outer(r1, r1) + j2 * np.outer(r2, r2)
    delta = built.mass_matrix(q) - base.mass_matrix(q)
    # The difference of two D's of entries up to ~50 kg m^2: rounding of ~1e-14 absolute.
    np.testing.assert_allclose(delta[:3, :3], expected, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(delta[3:, :], 0.0)
    assert delta[2, 2] == pytest.approx(j2 * n2**2, rel=1e-12)  # 0.02 kg m^2 reflected
    assert delta[1, 1] == pytest.approx(j1 * n1**2 + j2, rel=1e-12)  # 0.1 reflected + rotor 2 carried
    # No velocity-product force: the rotors' inertia is constant.
    qd = np.array([0.3, -1.0, 2.0, 0.1, -0.5])
    np.testing.assert_allclose(built.bias_forces(q, qd), base.bias_forces(q, qd), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("n", [1, 3])
def test_reference_dynamics_with_rotors_agrees_with_the_core(n: int) -> None:
    params = PlantParams.paper(n_modes=n, **ROTORS)
    plant = flexspace.Plant(params)
    rng = np.random.default_rng(1750 + n)
    for _ in range(4):
        q, qd = random_state(rng, n)
        tau = 3 * rng.standard_normal(3)
        D, h = plant.mass_matrix(q), plant.bias_forces(q, qd)
        Dr, hr = ref.mass_matrix_and_bias(params, q, qd)
        np.testing.assert_allclose(Dr, D, rtol=0, atol=1e-10 * np.abs(D).max())
        np.testing.assert_allclose(hr, h, rtol=0, atol=1e-10 * np.abs(h).max())
        a = plant.forward_dynamics(q, qd, tau)
        rhs = np.concatenate([tau, np.zeros(n)])
        scale = np.abs(Dr).max() * np.abs(a).max() + np.abs(hr).max() + np.abs(tau).max()
        np.testing.assert_allclose(Dr @ a + hr, rhs, rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(plant.inverse_dynamics(q, qd, a), D @ a + h, rtol=0, atol=1e-10 * scale)


def test_angular_momentum_with_rotors_is_conserved_and_is_the_th0_momentum() -> None:
    """tau0 = 0: the angular momentum about the centre of mass, rotors included, stays constant
    under any joint torques (they are internal); it equals (D q')_0 at every sample."""
    params = PlantParams.paper(**ROTORS)
    plant = flexspace.Plant(params)
    q0 = np.array([0.1, 1.5, -0.5, 5e-3, -1e-4])
    qd0 = np.array([0.2, 1.0, -1.0, 0.0, 0.0])
    steps, dt = 4000, 2e-4
    t = dt * np.arange(steps)
    tau = np.column_stack([np.zeros(steps), 2.0 * np.sin(1.3 * t), 0.3 - 0.5 * np.cos(2.1 * t)])
    run = plant.rollout(q0, qd0, tau, steps, dt)
    assert run.ok, run.status
    L = np.array([plant.angular_momentum(q, qd) for q, qd in zip(run.q[::200], run.qd[::200])])
    p0 = np.array([(plant.mass_matrix(q) @ qd)[0] for q, qd in zip(run.q[::200], run.qd[::200])])
    np.testing.assert_allclose(L, p0, rtol=1e-12, atol=1e-13)
    assert np.abs(L - L[0]).max() <= 1e-9 * np.abs(L).max()
    # The rotors carry J_r,i (omega_up,i + N_i th_i') of their own (8.0e-4 N m s here).
    bare = flexspace.Plant(PlantParams.paper())
    rotors = 1e-5 * (qd0[0] + 100.0 * qd0[1]) + 2e-6 * (qd0[0] + qd0[1] + 100.0 * qd0[2])
    assert L[0] - bare.angular_momentum(q0, qd0) == pytest.approx(rotors, rel=1e-9)


def test_energy_balance_with_rotors_equals_the_work_of_the_torques() -> None:
    """E(t) - E(0) = sum_k tau_k . (th(t_{k+1}) - th(t_k)) with tau held over each step."""
    plant = flexspace.Plant(PlantParams.paper(**ROTORS))
    q0 = np.array([0.1, 1.5, -0.5, 5e-3, -1e-4])
    qd0 = np.array([0.0, 1.0, -1.0, 0.0, 0.0])
    steps, dt = 8000, 1e-4
    t = dt * np.arange(steps)
    tau = np.column_stack([0.4 * np.cos(0.7 * t), 2.0 * np.sin(1.3 * t), 0.3 - 0.5 * np.cos(2.1 * t)])
    run = plant.rollout(q0, qd0, tau, steps, dt)
    assert run.ok, run.status
    work = np.concatenate([[0.0], np.cumsum(np.sum(tau * np.diff(run.q[:, :3], axis=0), axis=1))])
    E = np.array([plant.energy(q, qd) for q, qd in zip(run.q, run.qd)])
    assert np.abs(E - E[0] - work).max() <= 1e-7 * max(np.abs(E).max(), np.abs(work).max())
    assert np.abs(work).max() > 0.1  # the torques did work worth checking


def test_rotor_fields_are_validated_by_name() -> None:
    for field, value, text in [
        ("rotor_inertia", (-1e-5, 0.0), "rotor_inertia[0]"),
        ("rotor_inertia", (0.0, float("nan")), "rotor_inertia[1]"),
        ("gear_ratio", (0.0, 1.0), "gear_ratio[0]"),
        ("gear_ratio", (1.0, float("inf")), "gear_ratio[1]"),
        ("gear_ratio", (1.0,), "gear_ratio"),
        ("rotor_inertia", "big", "rotor_inertia"),
        ("tip_mass", -1.0, "tip_mass"),
        ("tip_inertia", float("nan"), "tip_inertia"),
    ]:
        with pytest.raises(ValueError, match=text.replace("[", r"\[").replace("]", r"\]")):
            PlantParams.paper(**{field: value})


def test_paper_arm_is_unchanged_by_the_new_fields_at_their_defaults() -> None:
    """Defaults are the paper's arm: the same bits as with the fields left out."""
    explicit = flexspace.Plant(
        PlantParams.paper(rotor_inertia=(0.0, 0.0), gear_ratio=(1.0, 1.0), tip_mass=0.0, tip_inertia=0.0)
    )
    plain = flexspace.Plant(PlantParams.paper())
    q = np.array([0.1, 1.5, -0.5, 5e-3, -1e-4])
    qd = np.array([0.2, 1.0, -1.0, 0.3, 0.1])
    np.testing.assert_array_equal(explicit.mass_matrix(q), plain.mass_matrix(q))
    np.testing.assert_array_equal(explicit.bias_forces(q, qd), plain.bias_forces(q, qd))


BUILT_ARM = {"rotor_inertia": [1e-5, 2e-6], "gear_ratio": [100.0, 100.0], "tip_mass": 0.5, "tip_inertia": 1e-3}


def test_plant_table_and_controller_file_carry_the_new_fields(tmp_path) -> None:
    """[plant] reads the new keys (pairs as 2-lists); the controller file writes them (only when
    set) and both readers, Python's writer -> C++ parser and C++ writer -> C++ parser, give them back."""
    from flexspace import config, specs
    from flexspace.flight_config import controller_config_text

    scenario = config.scenario_from_mapping({"plant": dict(BUILT_ARM)})
    assert scenario.plant.rotor_inertia == (1e-5, 2e-6)
    assert scenario.plant.gear_ratio == (100.0, 100.0)
    assert (scenario.plant.tip_mass, scenario.plant.tip_inertia) == (0.5, 1e-3)
    with pytest.raises(config.ConfigError, match=r"gear_ratio\[1\]"):
        config.scenario_from_mapping({"plant": {"gear_ratio": [100.0, -1.0]}})

    cfg = specs.core_controller_config(specs.controller_spec(config.Scenario()))
    assert "rotor_inertia" not in controller_config_text(cfg)  # the paper's arm: the file as before
    p = cfg.nominal.params
    p.rotor_inertia, p.gear_ratio, p.tip_mass, p.tip_inertia = [1e-5, 2e-6], [100.0, 100.0], 0.5, 1e-3
    cfg.nominal.params = p
    text = controller_config_text(cfg)
    assert "nominal.gear_ratio = 100 100" in text.replace("100.0", "100")
    back = _core.parse_controller_config(text, "python-written").nominal.params
    _core.save_controller_config(cfg, str(tmp_path / "c.cfg"))
    again = _core.load_controller_config(str(tmp_path / "c.cfg")).nominal.params
    for q in (back, again):
        assert list(q.rotor_inertia) == [1e-5, 2e-6] and list(q.gear_ratio) == [100.0, 100.0]
        assert (q.tip_mass, q.tip_inertia) == (0.5, 1e-3)


# --------------------------------------------------------------------------------------------
# The payload at the tip: a point mass at O2 + l2 e2 + u(l2) n2, a rotary inertia turning with
# psi = phi2 + atan(u'(l2)).

PAYLOAD_CASES = [
    {"tip_mass": 0.7},
    {"tip_inertia": 2e-2},
    {"tip_mass": 0.5, "tip_inertia": 1e-2, **ROTORS},
]


@pytest.mark.parametrize("n", [1, 2, 4])
@pytest.mark.parametrize("extra", PAYLOAD_CASES)
def test_mass_matrix_and_bias_with_a_payload_match_the_lagrangian(n: int, extra: dict) -> None:
    """Large deflections (eta ~ 0.2: tip slopes of order 1) so that atan(u'(l2)) is far from linear."""
    params = PlantParams.paper(n_modes=n, **extra)
    plant = flexspace.Plant(params)
    rng = np.random.default_rng(1800 + n)
    for eta_scale in (0.02, 0.2):
        q, qd = random_state(rng, n, eta_scale)
        D_ref = lagrangian_mass_matrix(params, q)
        np.testing.assert_allclose(plant.mass_matrix(q), D_ref, rtol=0, atol=1e-10 * np.abs(D_ref).max())
        h_ref = lagrangian_bias(params, q, qd, plant.stiffness)
        h = plant.bias_forces(q, qd)
        assert np.linalg.norm(h - h_ref) <= 1e-7 * np.linalg.norm(h_ref)
        # The velocity-product part alone (the stiffness term cannot hide an error in it).
        c_ref = h_ref - np.concatenate([np.zeros(3), plant.stiffness @ q[3:]])
        c = h - plant.bias_forces(q, np.zeros_like(qd))
        assert np.linalg.norm(c - c_ref) <= 1e-7 * np.linalg.norm(c_ref)


@pytest.mark.parametrize("n", [8, 10, 12])
def test_mass_matrix_and_bias_at_many_modes_match_the_lagrangian(n: int) -> None:
    """Rotors, payload mass and payload rotary inertia together at n = 8, 10, 12, where the shapes'
    hyperbolic parts reach cosh(b_n l2) ~ 1e15 (the reference evaluates them in 50 digits). Modal
    amplitudes of order 1e-2 in every mode (tip slopes of order 1 from the high modes); D is
    symmetric positive definite; the velocity-product part of h is compared by itself, since
    K eta (K_nn ~ EI b_n^4 l2 ~ 7e7 N m at n = 12) would otherwise dominate the norm."""
    params = PlantParams.paper(n_modes=n, tip_mass=0.5, tip_inertia=1e-2, **ROTORS)
    plant = flexspace.Plant(params)
    rng = np.random.default_rng(1900 + n)
    for eta_scale in (0.002, 0.02):
        q, qd = random_state(rng, n, eta_scale)
        D_ref = lagrangian_mass_matrix(params, q)
        D = plant.mass_matrix(q)
        np.testing.assert_allclose(D, D_ref, rtol=0, atol=1e-10 * np.abs(D_ref).max())
        scale = np.linalg.norm(D, 2)
        assert np.abs(D - D.T).max() <= 10 * (3 + n) * np.finfo(float).eps * scale
        assert np.linalg.eigvalsh(0.5 * (D + D.T))[0] > 100 * (3 + n) * np.finfo(float).eps * scale
        # The high modes' tip slopes (phi_n'(l2) ~ 2 b_n ~ 70) make the central differences'
        # truncation, O(STEP^2), reach 1e-5 of the velocity terms at n = 12: Richardson's
        # extrapolation of STEP and STEP / 2 removes it (measured: agreement to ~1e-11).
        h_ref = (
            4 * lagrangian_bias(params, q, qd, plant.stiffness, STEP / 2)
            - lagrangian_bias(params, q, qd, plant.stiffness)
        ) / 3
        h = plant.bias_forces(q, qd)
        assert np.linalg.norm(h - h_ref) <= 1e-9 * np.linalg.norm(h_ref)
        c_ref = h_ref - np.concatenate([np.zeros(3), plant.stiffness @ q[3:]])
        c = h - plant.bias_forces(q, np.zeros_like(qd))
        assert np.linalg.norm(c - c_ref) <= 1e-9 * np.linalg.norm(c_ref)


@pytest.mark.parametrize("extra", PAYLOAD_CASES)
def test_payload_dynamics_agree_with_the_reference_and_between_the_core_paths(extra: dict) -> None:
    """NumPy reference; forward dynamics solves D q'' + h = [tau; 0] (the block elimination with a
    q-dependent D_ff); inverse dynamics gives [tau; 0] back; the torque response is D^-1 [tau; 0]."""
    n = 3
    params = PlantParams.paper(n_modes=n, **extra)
    plant = flexspace.Plant(params)
    rng = np.random.default_rng(1850)
    for eta_scale in (0.02, 0.2):
        q, qd = random_state(rng, n, eta_scale)
        tau = 3 * rng.standard_normal(3)
        D, h = plant.mass_matrix(q), plant.bias_forces(q, qd)
        Dr, hr = ref.mass_matrix_and_bias(params, q, qd)
        np.testing.assert_allclose(Dr, D, rtol=0, atol=1e-10 * np.abs(D).max())
        np.testing.assert_allclose(hr, h, rtol=0, atol=1e-10 * np.abs(h).max())
        a = plant.forward_dynamics(q, qd, tau)
        np.testing.assert_allclose(a, np.linalg.solve(D, np.concatenate([tau, np.zeros(n)]) - h), rtol=1e-9, atol=1e-9)
        rhs = np.concatenate([tau, np.zeros(n)])
        np.testing.assert_allclose(plant.inverse_dynamics(q, qd, a), rhs, rtol=0, atol=1e-9 * np.abs(D @ a).max())
        D_req, C_req = plant.reduced_dynamics(q, qd)
        Drr, Drf, Dff = D[:3, :3], D[:3, 3:], D[3:, 3:]
        np.testing.assert_allclose(D_req, Drr - Drf @ np.linalg.solve(Dff, Drf.T), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(C_req, h[:3] - Drf @ np.linalg.solve(Dff, h[3:]), rtol=1e-9, atol=1e-10)


def test_generalized_alpha_with_a_payload_follows_rk4() -> None:
    """The implicit step (inverse dynamics in Newton, the torque response when the torque changes)
    with the payload's q-dependent D_ff: a 0.5 s run at 1e-4 s agrees with RK4 at 1e-5 s."""
    params = PlantParams.paper(n_modes=3, tip_mass=0.5, tip_inertia=1e-2, **ROTORS)
    plant = flexspace.Plant(params)
    q0 = np.array([0.1, 1.5, -0.5, 5e-3, -1e-4, 0.0])
    qd0 = np.array([0.0, 1.0, -1.0, 0.0, 0.0, 0.0])
    t = 1e-4 * np.arange(5000)
    tau = np.column_stack([np.zeros_like(t), 2.0 * np.sin(1.3 * t), 0.3 - 0.5 * np.cos(2.1 * t)])
    ga = plant.rollout(q0, qd0, tau, 5000, 1e-4, integrator="generalized_alpha")
    rk = plant.rollout(q0, qd0, np.repeat(tau, 10, axis=0), 50000, 1e-5)
    assert ga.ok and rk.ok
    assert np.abs(ga.q[-1, :3] - rk.q[-1, :3]).max() < 1e-5


def test_angular_momentum_and_energy_with_a_payload() -> None:
    """tau0 = 0: L (payload mass and rotary inertia included) is conserved and equals (D q')_0;
    with tau0 too, E - E0 is the work of the torques."""
    params = PlantParams.paper(tip_mass=0.5, tip_inertia=1e-2, **ROTORS)
    plant = flexspace.Plant(params)
    q0 = np.array([0.1, 1.5, -0.5, 2e-2, -1e-3])
    qd0 = np.array([0.2, 1.0, -1.0, 0.5, 0.0])
    steps, dt = 8000, 1e-4
    t = dt * np.arange(steps)
    joint = np.column_stack([2.0 * np.sin(1.3 * t), 0.3 - 0.5 * np.cos(2.1 * t)])
    run = plant.rollout(q0, qd0, np.column_stack([np.zeros(steps), joint]), steps, dt)
    assert run.ok, run.status
    sample = list(zip(run.q[::400], run.qd[::400]))
    L = np.array([plant.angular_momentum(q, qd) for q, qd in sample])
    np.testing.assert_allclose(L, [(plant.mass_matrix(q) @ qd)[0] for q, qd in sample], rtol=1e-12, atol=1e-13)
    assert np.abs(L - L[0]).max() <= 1e-9 * np.abs(L).max()
    tau = np.column_stack([0.4 * np.cos(0.7 * t), joint])
    run = plant.rollout(q0, qd0, tau, steps, dt)
    work = np.concatenate([[0.0], np.cumsum(np.sum(tau * np.diff(run.q[:, :3], axis=0), axis=1))])
    E = np.array([plant.energy(q, qd) for q, qd in zip(run.q, run.qd)])
    assert np.abs(E - E[0] - work).max() <= 1e-7 * max(np.abs(E).max(), np.abs(work).max())


def test_payload_moves_the_centre_of_mass_and_adds_to_the_total_mass() -> None:
    params = PlantParams.paper(tip_mass=0.8)
    plant, bare = flexspace.Plant(params), flexspace.Plant(PlantParams.paper())
    q = np.array([0.1, 1.5, -0.5, 2e-2, -1e-3])
    assert plant.total_mass == pytest.approx(bare.total_mass + 0.8, rel=1e-15)
    tip = bare.body_positions(q)["tip"] + bare.center_of_mass_offset(q)  # relative to O0
    expected = (bare.total_mass * bare.center_of_mass_offset(q) + 0.8 * tip) / plant.total_mass
    np.testing.assert_allclose(plant.center_of_mass_offset(q), expected, rtol=1e-13)


def tip_mass_beam_roots(mass_ratio: float, inertia_ratio: float, count: int) -> np.ndarray:
    """lambda = b l2 of a clamped beam carrying a tip mass (mass_ratio = m_t / (rho l2)) and rotary
    inertia (inertia_ratio = J_t / (rho l2^3)), from its boundary conditions directly:
    W = A (cosh - cos) + B (sinh - sin) (clamped root), and at the tip
    EI W'' = J_t w^2 W' and EI W''' = -m_t w^2 W (the variation of the Lagrangian's tip terms);
    with w^2 = lambda^4 EI / (rho l2^4) the 2x2 determinant in (A, B) vanishes."""

    def det(lam):
        mu, j = mass_ratio, inertia_ratio
        ch, sh, c, s = mpmath.cosh(lam), mpmath.sinh(lam), mpmath.cos(lam), mpmath.sin(lam)
        W = (ch - c, sh - s)  # W(l2) per (A, B), in units of the shape
        W1 = (lam * (sh + s), lam * (ch - c))  # l2 W'
        W2 = (lam**2 * (ch + c), lam**2 * (sh + s))  # l2^2 W''
        W3 = (lam**3 * (sh - s), lam**3 * (ch + c))  # l2^3 W'''
        row1 = [W2[k] - j * lam**4 * W1[k] for k in (0, 1)]
        row2 = [W3[k] + mu * lam**4 * W[k] for k in (0, 1)]
        return (row1[0] * row2[1] - row1[1] * row2[0]) / mpmath.cosh(lam) ** 2

    roots = []
    grid = np.linspace(0.05, 3.2 * count + 2, 4000)
    with mpmath.workdps(30):
        values = [det(mpmath.mpf(z)) for z in grid]
        for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:]):
            if fa * fb < 0 and len(roots) < count:
                roots.append(float(mpmath.findroot(det, (a, b), solver="anderson")))
    return np.array(roots)


def test_tip_mass_frequency_equation_in_its_textbook_form() -> None:
    """A check of the test's own root finder: with J_t = 0 its roots solve the classical
    1 + cos l cosh l + mu l (cos l sinh l - sin l cosh l) = 0, and with mu = 0 too they are the
    cantilever's."""
    np.testing.assert_allclose(tip_mass_beam_roots(0.0, 0.0, 3), [float(cantilever_root_mp(i)) for i in (1, 2, 3)])
    mu = 0.8
    for lam in tip_mass_beam_roots(mu, 0.0, 3):
        value = 1 + np.cos(lam) * np.cosh(lam) + mu * lam * (np.cos(lam) * np.sinh(lam) - np.sin(lam) * np.cosh(lam))
        assert abs(value) <= 1e-9 * np.cosh(lam) * lam


@pytest.mark.parametrize(("tip_mass", "tip_inertia"), [(0.8, 0.0), (0.3, 0.02), (2.0, 0.0)])
def test_payload_frequencies_converge_to_the_clamped_mass_beam(tip_mass: float, tip_inertia: float) -> None:
    """Base made immovable (m0 = J0 = 1e9) and everything locked: the assumed-modes frequencies
    fall towards the exact ones from above as n grows (Rayleigh-Ritz) and the first is within
    1e-3 at the largest n."""
    l2, rho, EI = 1.0, 1.0, 40.0
    exact = tip_mass_beam_roots(tip_mass / (rho * l2), tip_inertia / (rho * l2**3), 2) ** 2 * np.sqrt(EI / rho) / l2**2
    largest = flexspace.MAX_MODES
    errors = []
    for n in range(2, largest + 1):
        params = PlantParams.paper(n_modes=n, m0=1e9, J0=1e9, tip_mass=tip_mass, tip_inertia=tip_inertia)
        w = flexspace.Plant(params).natural_frequencies(np.zeros(3 + n), joints="clamped")[:2]
        assert np.all(w >= exact * (1 - 1e-7)), (n, w, exact)
        errors.append(w[0] / exact[0] - 1)
    assert all(b <= a * (1 + 1e-9) for a, b in zip(errors[:-1], errors[1:])), errors
    assert errors[-1] < 1e-3, errors


# --------------------------------------------------------------------------------------------
# Mode shapes at high wavenumber: the core's exponential form against 50-digit arithmetic.


def test_cantilever_roots_and_shapes_are_accurate_to_mode_twelve() -> None:
    """For i <= 12 (b_12 l2 = 36.1, cosh ~ 2e15: the textbook form loses every digit in double),
    the roots agree with 50-digit ones to 2 ulp and phi, phi', phi'' with the 50-digit textbook
    formula to 1e-12 of their scale b^d max|phi| (max|phi| = 2, at the tip)."""
    l2 = 1.3
    x = np.linspace(0.0, l2, 53)
    fam = _core.ShapeFamily.cantilever
    for i in range(1, 13):
        root = float(cantilever_root_mp(i))
        assert abs(_core.cantilever_root(i) - root) <= 2 * np.spacing(root)
        for d in (0, 1, 2):
            exact = np.array([shape_mp(i, l2, float(xk), d) for xk in x])
            core = _core.shape_function(fam, i, l2, x, d)
            scale = 2.0 * (root / l2) ** d
            assert np.abs(core - exact).max() <= 1e-12 * scale, (i, d)


def test_bundled_payload_sweep_varies_the_tip_mass() -> None:
    """scenarios/payload_flight.toml studies the payload, i.e. plant.tip_mass (not m1)."""
    from importlib import resources

    from flexspace import sweep as sw

    path = resources.files("flexspace") / "scenarios" / "payload_flight.toml"
    s = sw.load_sweep(Path(str(path)))
    names, values = sw.draw(s)
    assert names == ["payload"]
    np.testing.assert_array_equal(values[:, 0], [0.0, 0.1, 0.25, 0.5, 1.0])
    runs = [sw.apply_parameters(s.scenario, {"plant.tip_mass": v}) for v in values[:, 0]]
    assert [r.plant.tip_mass for r in runs] == [0.0, 0.1, 0.25, 0.5, 1.0]
    assert {r.plant.m1 for r in runs} == {s.scenario.plant.m1}
    assert {r.nominal_params.tip_mass for r in runs} == {0.0}  # the controller expects none
