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


def _real_array_arg(name: str, value: object) -> None:
    """Refuse arrays that the binding would cast silently (complex, strings, objects, bools)."""
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{name} = {value!r} is invalid: must be a float array")
    if isinstance(value, (list, tuple, np.ndarray)):
        kind = np.asarray(value).dtype.kind
        if kind not in "iuf":
            raise ValueError(
                f"{name} has dtype {np.asarray(value).dtype} ({'complex' if kind == 'c' else 'not real numbers'}): "
                "must be a real float array"
            )


def _finite_output(method: str, out: object) -> object:
    """Refuse a non-finite result: it means the state or the parameters are outside the range
    the model can evaluate in double precision (e.g. q = 1e154, l2 = 1e300)."""
    values = out.values() if isinstance(out, dict) else out if isinstance(out, tuple) else (out,)
    for v in values:
        if isinstance(v, np.ndarray) and v.dtype.kind == "f" and not np.all(np.isfinite(v)):
            raise ValueError(
                f"Plant.{method} gives non-finite values: the state or the plant parameters are outside the "
                "range the model can evaluate in double precision"
            )
        if isinstance(v, float) and not np.isfinite(v):
            raise ValueError(f"Plant.{method} gives {v}: the state or the plant parameters are out of range")
    return out


def _checked(method: str):
    base = getattr(_core.PlantCore, method)

    names = _ARG_NAMES[method]

    def wrapper(self, *args, **kwargs):
        for name, a in zip(names, args):
            _real_array_arg(name, a)
        for k, a in kwargs.items():
            if k in names:
                _real_array_arg(k, a)
        return _finite_output(method, base(self, *args, **kwargs))

    wrapper.__name__ = method
    wrapper.__doc__ = base.__doc__
    return wrapper


_ARG_NAMES = {
    "mass_matrix": ("q",),
    "bias_forces": ("q", "qd"),
    "inverse_dynamics": ("q", "qd", "qdd"),
    "forward_dynamics": ("q", "qd", "tau"),
    "reduced_dynamics": ("q", "qd", "tau"),
    "kinetic_energy": ("q", "qd"),
    "potential_energy": ("q",),
    "energy": ("q", "qd"),
    "angular_momentum": ("q", "qd"),
    "body_positions": ("q",),
    "flexible_link_points": ("q", "x"),
    "center_of_mass_offset": ("q",),
    "modal_analysis": ("q",),
    "step": ("q", "qd", "tau"),
}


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
        for name, a in (("q0", q0), ("qd0", qd0), ("tau", tau)):
            _real_array_arg(name, a)
        dt = positive_finite("dt", dt)  # a string such as '1e-3' would run, then fail building t
        rho_inf = real_number("rho_inf", rho_inf)
        tau = np.asarray(tau, dtype=float)
        q, qd, done, status = self._rollout(q0, qd0, tau, steps, dt, integrator, rho_inf)
        t = dt * np.arange(q.shape[0])
        return Rollout(t=t, q=q, qd=qd, status=status, steps_completed=done)

    def link_shape(self, q: np.ndarray, points: int = 41) -> np.ndarray:
        """The whole arm as a polyline for drawing: base, O1, O2, then the deformed link."""
        points = bounded_count("points", points, 2, MAX_SHAPE_POINTS)
        b = self.body_positions(q)
        x = np.linspace(0.0, self.params.l2, points)
        return _finite_output(
            "link_shape", np.vstack([b["base"], b["joint1"], b["joint2"], self.flexible_link_points(q, x)])
        )


# Every array-in method of the binding, checked on the way in (real arrays only) and out
# (finite results only): the class of "silent garbage" inputs and outputs, not one method.
for _method in _ARG_NAMES:
    setattr(Plant, _method, _checked(_method))
del _method
