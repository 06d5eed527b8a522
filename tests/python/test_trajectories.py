"""Desired trajectories (C++ DesiredTrajectory): values, derivatives, holds and validation."""

from __future__ import annotations

import numpy as np
import pytest
from flexspace import _core


def sample(traj, times):
    pos, vel, acc = zip(*(traj.evaluate(float(t)) for t in times))
    return np.array(pos), np.array(vel), np.array(acc)


def check_derivatives(traj, times, h=1e-5, rtol=1e-6, atol=1e-7):
    """Central differences of position and velocity match velocity and acceleration."""
    for t in times:
        p_m, v_m, _ = traj.evaluate(t - h)
        p_p, v_p, _ = traj.evaluate(t + h)
        _, v, a = traj.evaluate(t)
        np.testing.assert_allclose((p_p - p_m) / (2 * h), v, rtol=rtol, atol=atol, err_msg=f"velocity at t={t}")
        np.testing.assert_allclose((v_p - v_m) / (2 * h), a, rtol=rtol, atol=atol, err_msg=f"acceleration at t={t}")


def test_paper_formula():
    traj = _core.DesiredTrajectory.paper()
    assert traj.kind == "sinusoid"
    assert _core.DesiredTrajectory().kind == "sinusoid"  # default = paper
    t = np.linspace(0.0, 8.0, 81)
    pos, vel, acc = sample(traj, t)
    w = np.pi / 3
    np.testing.assert_allclose(pos[:, 0], 0.0, atol=0)
    np.testing.assert_allclose(pos[:, 1], np.cos(w * t) + np.pi / 3, rtol=0, atol=1e-15)
    np.testing.assert_allclose(pos[:, 2], np.sin(w * t) - np.pi / 3, rtol=0, atol=1e-15)
    np.testing.assert_allclose(vel[:, 1], -w * np.sin(w * t), atol=1e-15)
    np.testing.assert_allclose(vel[:, 2], w * np.cos(w * t), atol=1e-15)
    np.testing.assert_allclose(acc[:, 1], -(w**2) * np.cos(w * t), atol=1e-15)
    np.testing.assert_allclose(acc[:, 2], -(w**2) * np.sin(w * t), atol=1e-15)
    # vectorised sampling agrees with evaluate
    P, V, A = traj.sample(t)
    np.testing.assert_array_equal(P, pos)
    np.testing.assert_array_equal(V, vel)
    np.testing.assert_array_equal(A, acc)


def test_sinusoid_values_and_derivatives():
    off, amp, w, ph = (
        np.array([0.1, -0.2, 0.3]),
        np.array([1.0, 0.5, 2.0]),
        np.array([2.0, 0.7, 5.0]),
        np.array([0.3, 0, -1]),
    )
    traj = _core.DesiredTrajectory.sinusoid(off, amp, w, ph)
    assert traj.kind == "sinusoid"
    for t in (0.0, 0.37, 2.5):
        p, v, a = traj.evaluate(t)
        np.testing.assert_allclose(p, off + amp * np.sin(w * t + ph), atol=1e-15)
        np.testing.assert_allclose(v, amp * w * np.cos(w * t + ph), atol=1e-14)
        np.testing.assert_allclose(a, -amp * w**2 * np.sin(w * t + ph), atol=1e-13)
    check_derivatives(traj, [0.2, 1.1, 3.3])


def test_constant():
    traj = _core.DesiredTrajectory.constant(np.array([0.5, -1.0, 2.0]))
    assert traj.kind == "constant"
    for t in (-1.0, 0.0, 10.0):
        p, v, a = traj.evaluate(t)
        np.testing.assert_array_equal(p, [0.5, -1.0, 2.0])
        np.testing.assert_array_equal(v, 0.0)
        np.testing.assert_array_equal(a, 0.0)


def test_quintic_rest_to_rest():
    start, goal = np.array([0.0, 1.0, -1.0]), np.array([1.0, -1.0, 0.5])
    traj = _core.DesiredTrajectory.quintic(start, goal, 1.0, 2.0)
    assert traj.kind == "quintic"
    # held outside [1, 3], boundary conditions at rest
    for t, ref in ((0.0, start), (1.0, start), (3.0, goal), (5.0, goal)):
        p, v, a = traj.evaluate(t)
        np.testing.assert_allclose(p, ref, atol=1e-15)
        np.testing.assert_allclose(v, 0.0, atol=1e-15)
        np.testing.assert_allclose(a, 0.0, atol=1e-14)
    # midpoint: half way, peak velocity 15/8 * delta / T, zero acceleration
    p, v, a = traj.evaluate(2.0)
    np.testing.assert_allclose(p, 0.5 * (start + goal), atol=1e-15)
    np.testing.assert_allclose(v, 15.0 / 8.0 * (goal - start) / 2.0, atol=1e-14)
    np.testing.assert_allclose(a, 0.0, atol=1e-13)
    check_derivatives(traj, [1.3, 2.0, 2.71])
    # monotone between start and goal
    pos, _, _ = sample(traj, np.linspace(1.0, 3.0, 201))
    d = np.diff(pos, axis=0) * np.sign(goal - start)
    assert np.all(d >= -1e-15)


def test_table_matches_knots_and_is_c2():
    rng = np.random.default_rng(3)
    time = np.array([0.0, 0.4, 1.0, 1.7, 2.0])
    pos, vel, acc = rng.normal(size=(5, 3)), rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    traj = _core.DesiredTrajectory.table(time, pos, vel, acc)
    assert traj.kind == "table"
    for k, t in enumerate(time):
        p, v, a = traj.evaluate(t)
        np.testing.assert_allclose(p, pos[k], atol=1e-12)
        np.testing.assert_allclose(v, vel[k], atol=1e-10)
        np.testing.assert_allclose(a, acc[k], atol=1e-8)
    # continuity of p, v, a across interior knots (left and right limits agree)
    eps = 1e-9
    for t in time[1:-1]:
        left, right = traj.evaluate(t - eps), traj.evaluate(t + eps)
        for x_l, x_r in zip(left, right):
            np.testing.assert_allclose(x_l, x_r, atol=1e-5)  # |jerk| * 2 eps ~ 3e-6 here
    check_derivatives(traj, [0.1, 0.5, 0.99, 1.2, 1.9], rtol=1e-5, atol=1e-5)
    # held outside the table with zero rates
    for t, k in ((-1.0, 0), (3.0, -1)):
        p, v, a = traj.evaluate(t)
        np.testing.assert_array_equal(p, pos[k])
        np.testing.assert_array_equal(v, 0.0)
        np.testing.assert_array_equal(a, 0.0)


def test_table_reproduces_a_quintic_exactly():
    # Knots sampled from a quintic polynomial: the per-segment quintic Hermite is exact.
    c = np.array(
        [
            [0.1, 0.2, -0.3],
            [1.0, -0.5, 0.2],
            [0.3, 0.1, 0.0],
            [-0.2, 0.05, 0.1],
            [0.02, 0.0, -0.01],
            [0.003, -0.002, 0.001],
        ]
    )
    poly = lambda t, d: sum(c[k] * np.prod(range(k - d + 1, k + 1)) * t ** (k - d) for k in range(d, 6))  # noqa: E731
    time = np.array([0.0, 0.5, 1.5, 3.0])
    traj = _core.DesiredTrajectory.table(
        time,
        np.array([poly(t, 0) for t in time]),
        np.array([poly(t, 1) for t in time]),
        np.array([poly(t, 2) for t in time]),
    )
    for t in np.linspace(0.0, 3.0, 37):
        p, v, a = traj.evaluate(t)
        np.testing.assert_allclose(p, poly(t, 0), atol=1e-12)
        np.testing.assert_allclose(v, poly(t, 1), atol=1e-11)
        np.testing.assert_allclose(a, poly(t, 2), atol=1e-10)


def test_table_validation():
    z = np.zeros((3, 3))
    with pytest.raises(ValueError, match=r"strictly increasing.*time\[2\]"):
        _core.DesiredTrajectory.table(np.array([0.0, 1.0, 1.0]), z, z, z)
    with pytest.raises(ValueError, match=r"strictly increasing"):
        _core.DesiredTrajectory.table(np.array([0.0, 2.0, 1.0]), z, z, z)
    with pytest.raises(ValueError, match=r"at least 2"):
        _core.DesiredTrajectory.table(np.array([0.0]), z[:1], z[:1], z[:1])
    with pytest.raises(ValueError, match=r"velocity must have shape \(3, 3\)"):
        _core.DesiredTrajectory.table(np.array([0.0, 1.0, 2.0]), z, np.zeros((2, 3)), z)
    bad = z.copy()
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"acceleration"):
        _core.DesiredTrajectory.table(np.array([0.0, 1.0, 2.0]), z, z, bad)
    with pytest.raises(ValueError, match=r"time\[1\]"):
        _core.DesiredTrajectory.table(np.array([0.0, np.inf, 2.0]), z, z, z)


def test_factory_validation():
    with pytest.raises(ValueError, match=r"QuinticSpec.duration = 0"):
        _core.DesiredTrajectory.quintic(np.zeros(3), np.ones(3), 0.0, 0.0)
    with pytest.raises(ValueError, match=r"amplitude"):
        _core.DesiredTrajectory.sinusoid(np.zeros(3), np.array([1.0, np.nan, 0.0]), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match=r"position must have shape \(3,\)"):
        _core.DesiredTrajectory.constant(np.zeros(2))
