"""Computed torque on the exact model (D0 = D_req, C0 = C_req) closes e'' + kv e' + kp e = 0.

The control law evaluated at every RK4 stage makes the rigid closed loop the linear error ODE
exactly, so the simulated e(t) must match its analytic solution to RK4 accuracy (4th order in
dt), whatever the flexible coordinates do.
"""

from __future__ import annotations

import numpy as np
import pytest
from flexspace import _core

Q0 = np.array([0.1, 1.5, -0.5, 0.0, 0.0])
QD0 = np.zeros(5)


def analytic_error(t, e0, ed0, kp, kv):
    """Solution of e'' + kv e' + kp e = 0 per axis (distinct real or complex roots)."""
    out = np.zeros((len(t), 3))
    for i in range(3):
        r1, r2 = np.roots([1.0, kv[i], kp[i]]).astype(complex)
        c2 = (ed0[i] - r1 * e0[i]) / (r2 - r1)
        c1 = e0[i] - c2
        out[:, i] = np.real(c1 * np.exp(r1 * t) + c2 * np.exp(r2 * t))
    return out


def exact_model_run(dt, kp=(1.0, 1.0, 1.0), kv=(3.0, 3.0, 3.0), duration=8.0, integrator="rk4"):
    cfg = _core.ControllerConfig()
    cfg.nominal.mass_scale = 1.0
    cfg.nominal.bias_scale = 1.0
    cfg.kp = np.array(kp)
    cfg.kv = np.array(kv)
    sim = _core.SimulationConfig()
    sim.dt = dt
    sim.duration = duration
    sim.integrator = integrator
    rec = _core.ClosedLoop(_core.PlantParamsCpp(), cfg, sim).run(Q0, QD0)
    assert rec["status"] == ""
    th_d0, thd_d0, _ = cfg.trajectory.evaluate(0.0)
    e_ref = analytic_error(rec["t"], Q0[:3] - th_d0, QD0[:3] - thd_d0, cfg.kp, cfg.kv)
    return rec, np.abs(rec["e"] - e_ref).max()


def test_error_matches_linear_ode_to_integrator_accuracy():
    errors = {dt: exact_model_run(dt)[1] for dt in (4e-3, 2e-3, 1e-3)}
    # measured: 2.1e-11, 1.3e-12, 8.0e-14 rad
    assert errors[1e-3] < 1e-12
    # 4th order: each halving of dt divides the error by ~16
    assert errors[4e-3] / errors[2e-3] > 10.0
    assert errors[2e-3] / errors[1e-3] > 10.0


def test_other_gains_and_flexible_motion_present():
    rec, err = exact_model_run(1e-3, kp=(4.0, 9.0, 2.0), kv=(5.0, 2.0, 5.0), duration=4.0)
    assert err < 1e-11
    # the link does vibrate/bend: the test is not trivially rigid
    assert np.abs(rec["q"][:, 3]).max() > 1e-3


def test_semi_implicit_euler_is_first_order():
    e1 = exact_model_run(1e-3, integrator="semi_implicit_euler", duration=4.0)[1]
    e2 = exact_model_run(5e-4, integrator="semi_implicit_euler", duration=4.0)[1]
    assert e1 < 1e-2
    assert e1 / e2 == pytest.approx(2.0, rel=0.2)
