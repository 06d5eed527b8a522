"""The plant: C++ dynamics of the free-floating flexible arm, with NumPy in and out."""

from __future__ import annotations

import dataclasses
import numbers

import numpy as np

from . import _core
from .params import PlantParams


@dataclasses.dataclass
class Trajectory:
    """Result of :meth:`Plant.rollout`. On failure it holds every step computed before it."""

    t: np.ndarray  # (N+1,) [s]
    q: np.ndarray  # (N+1, n_dof)
    qd: np.ndarray  # (N+1, n_dof)
    status: str  # "" when every step completed, else the reason it stopped
    steps_completed: int

    @property
    def ok(self) -> bool:
        return self.status == ""


class Plant(_core.PlantCore):
    """Free-floating base + rigid link + flexible link (assumed modes), exact Lagrangian model.

    Coordinates q = (th0, th1, th2, eta_1..eta_n); inputs tau = (tau0, tau1, tau2). Methods take
    1-D float arrays and refuse wrong shapes and NaN/inf with ``ValueError``. One Plant holds one
    workspace: use one per thread.
    """

    def __init__(self, params: PlantParams | None = None) -> None:
        self.params = PlantParams.paper() if params is None else params
        if not isinstance(self.params, PlantParams):
            raise TypeError(f"params must be a PlantParams, got {type(self.params).__name__}")
        super().__init__(self.params.to_cpp())

    def natural_frequencies(self, q: np.ndarray, joints: str = "free") -> np.ndarray:
        """Flexible natural frequencies [rad/s] about q at rest.

        joints: "free" (all rigid coordinates torque-free), "locked" (joints 1-2 locked, base
        attitude free) or "clamped" (base attitude locked too).
        """
        return self.modal_analysis(q, joints)[0]

    def rollout(
        self,
        q0: np.ndarray,
        qd0: np.ndarray,
        tau: np.ndarray,
        steps: int,
        dt: float,
        integrator: str = "rk4",
        rho_inf: float = 1.0,
    ) -> Trajectory:
        """Integrate ``steps`` fixed steps in C++ (GIL released) with tau of shape (3,) held
        throughout or (steps, 3) per step. A failure (non-finite state) ends the run early and
        is reported in ``Trajectory.status``; what was computed up to then is kept.

        integrator: "rk4", "semi_implicit_euler" or "generalized_alpha" (implicit, second order;
        rho_inf in [0, 1] is its spectral radius at infinite frequency, 1 = no numerical dissipation).
        """
        if isinstance(steps, (bool, np.bool_)) or not isinstance(steps, numbers.Integral):
            raise ValueError(f"steps = {steps!r} is invalid: must be a non-negative integer")
        tau = np.asarray(tau, dtype=float)
        q, qd, done, status = self._rollout(q0, qd0, tau, int(steps), float(dt), integrator, float(rho_inf))
        t = dt * np.arange(q.shape[0])
        return Trajectory(t=t, q=q, qd=qd, status=status, steps_completed=done)

    def link_shape(self, q: np.ndarray, points: int = 41) -> np.ndarray:
        """The whole arm as a polyline for drawing: base, O1, O2, then the deformed link."""
        b = self.body_positions(q)
        x = np.linspace(0.0, self.params.l2, points)
        return np.vstack([b["base"], b["joint1"], b["joint2"], self.flexible_link_points(q, x)])
