"""The plant: C++ dynamics of the free-floating flexible arm, with NumPy in and out."""

from __future__ import annotations

import dataclasses
import numbers

import numpy as np

from . import _core
from .guards import bounded_count, positive_finite, real_number
from .params import PlantParams


@dataclasses.dataclass(repr=False)
class Rollout:
    """Result of :meth:`Plant.rollout` (an open-loop integration; the desired trajectory of a
    scenario is its ``[trajectory]`` section). On failure it holds every step computed before it.

    Named ``Trajectory`` in earlier revisions; no alias is kept, so that the name cannot be taken for
    the desired trajectory."""

    t: np.ndarray  # (N+1,) [s]
    q: np.ndarray  # (N+1, n_dof)
    qd: np.ndarray  # (N+1, n_dof)
    status: str  # "" when every step completed, else the reason it stopped
    steps_completed: int

    @property
    def ok(self) -> bool:
        return self.status == ""

    def __repr__(self) -> str:
        span = f"t = {self.t[0]:g}..{self.t[-1]:g} s" if self.t.size else "empty"
        return f"<Rollout: {self.steps_completed} steps, {span}, {self.q.shape[1]} coordinates, {self.status or 'ok'}>"


# Rollout outputs: refuse before allocating more than this (q and qd, float64).
MAX_ROLLOUT_BYTES = 8 << 30
# Points of a drawn link: a polyline far finer than any screen or print.
MAX_SHAPE_POINTS = 100_000


class Plant(_core.PlantCore):
    """Free-floating base + rigid link + flexible link (assumed modes), exact Lagrangian model.

    Coordinates q = (th0, th1, th2, eta_1..eta_n); inputs tau = (tau0, tau1, tau2). Methods take
    1-D float arrays and refuse, with a ``ValueError`` naming the argument, wrong shapes, NaN/inf
    and what a cast to float would change (complex, boolean, string or object arrays); a result
    that overflows is refused the same way. The checks run in the bound C++ methods, so a call
    costs what the binding costs. One Plant holds one workspace: use one per thread.
    """

    def __init__(self, params: PlantParams | None = None) -> None:
        self.params = PlantParams.paper() if params is None else params
        if not isinstance(self.params, PlantParams):
            raise TypeError(f"params must be a PlantParams, got {type(self.params).__name__}")
        super().__init__(self.params.to_cpp())

    def __repr__(self) -> str:
        return f"Plant({self.params!r})"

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
    ) -> Rollout:
        """Integrate ``steps`` fixed steps in C++ (GIL released) with tau of shape (3,) held
        throughout or (steps, 3) per step. A failure (non-finite state) ends the run early and
        is reported in ``Rollout.status``; what was computed up to then is kept.

        integrator: "rk4", "semi_implicit_euler" or "generalized_alpha" (implicit, second order;
        rho_inf in [0, 1] is its spectral radius at infinite frequency, 1 = no numerical dissipation).
        """
        if isinstance(steps, (bool, np.bool_)) or not isinstance(steps, numbers.Integral):
            raise ValueError(f"steps = {steps!r} is invalid: must be a non-negative integer")
        steps = int(steps)
        if steps >= 2**31 - 1:
            raise ValueError(f"steps = {steps} is invalid: at most {2**31 - 2} steps per rollout")
        need = 2 * (steps + 1) * self.n_dof * 8
        if need > MAX_ROLLOUT_BYTES:
            raise ValueError(
                f"steps = {steps} would need {need / 2**30:.1f} GiB for q and qd (limit "
                f"{MAX_ROLLOUT_BYTES / 2**30:.0f} GiB): roll out in pieces"
            )
        dt = positive_finite("dt", dt)  # a string such as '1e-3' would run, then fail building t
        rho_inf = real_number("rho_inf", rho_inf)
        q, qd, done, status = self._rollout(q0, qd0, tau, steps, dt, integrator, rho_inf)
        t = dt * np.arange(q.shape[0])
        return Rollout(t=t, q=q, qd=qd, status=status, steps_completed=done)

    def link_shape(self, q: np.ndarray, points: int = 41) -> np.ndarray:
        """The whole arm as a polyline for drawing: base, O1, O2, then the deformed link."""
        points = bounded_count("points", points, 2, MAX_SHAPE_POINTS)
        b = self.body_positions(q)
        x = np.linspace(0.0, self.params.l2, points)
        return np.vstack([b["base"], b["joint1"], b["joint2"], self.flexible_link_points(q, x)])
