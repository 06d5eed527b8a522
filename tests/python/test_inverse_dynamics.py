"""Inverse dynamics, D(q) q'' + h(q, q'), is computed in C++ without forming D. It is checked
against the pure-Python reference model (``flexspace.reference_dynamics``, an independent
implementation of D and h), against forward dynamics (the torque that produced q'' comes back),
and for its input checks.
"""

from __future__ import annotations

import flexspace
import numpy as np
import pytest
from flexspace import PlantParams
from flexspace import reference_dynamics as ref

CASES = [(n, "cantilever") for n in range(1, 7)] + [(n, "polynomial") for n in (2, 4, 6)]


@pytest.mark.parametrize(("n", "shapes"), CASES)
def test_inverse_dynamics_equals_the_reference_d_times_qdd_plus_h(n: int, shapes: str) -> None:
    params = PlantParams.paper(n_modes=n, shapes=shapes)
    params = params.replace(damping_ratio=tuple(0.01 * (i + 1) for i in range(n)))
    plant = flexspace.Plant(params)
    rng = np.random.default_rng(70 + n + len(shapes))
    for _ in range(5):
        q = np.concatenate([rng.uniform(-np.pi, np.pi, 3), 0.05 * rng.standard_normal(n)])
        qd = rng.standard_normal(3 + n)
        qdd = np.concatenate([5.0 * rng.standard_normal(3), 50.0 * rng.standard_normal(n)])
        D, h = ref.mass_matrix(params, q), ref.bias_forces(params, q, qd)
        expected = D @ qdd + h
        scale = np.abs(D).max() * np.abs(qdd).max() + np.abs(h).max()
        assert np.abs(plant.inverse_dynamics(q, qd, qdd) - expected).max() <= 1e-10 * scale


def test_inverse_dynamics_of_the_free_motion_gives_back_the_torque() -> None:
    plant = flexspace.Plant(PlantParams.paper(n_modes=4))
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = np.concatenate([rng.uniform(-np.pi, np.pi, 3), 0.05 * rng.standard_normal(4)])
        qd = rng.standard_normal(7)
        tau = rng.uniform(-2.0, 2.0, 3)
        force = plant.inverse_dynamics(q, qd, plant.forward_dynamics(q, qd, tau))
        np.testing.assert_allclose(force, np.concatenate([tau, np.zeros(4)]), rtol=0, atol=1e-10)


def test_inverse_dynamics_refuses_bad_input_by_name() -> None:
    plant = flexspace.Plant(PlantParams.paper(n_modes=2))
    q, qd = np.zeros(5), np.zeros(5)
    with pytest.raises(ValueError, match="qdd"):
        plant.inverse_dynamics(q, qd, np.zeros(4))
    with pytest.raises(ValueError, match="qdd"):
        plant.inverse_dynamics(q, qd, np.array([0.0, np.nan, 0.0, 0.0, 0.0]))
