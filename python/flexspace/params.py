"""Physical parameters of the plant (docs/conventions.md, C1), validated by the C++ core."""

from __future__ import annotations

import dataclasses
import numbers
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from . import _core

_SHAPES = {"cantilever": _core.ShapeFamily.cantilever, "polynomial": _core.ShapeFamily.polynomial}


def _as_float(name: str, value: Any) -> float:
    """float(value), with an integer too large for a double (10**400) as ValueError."""
    try:
        return float(value)
    except OverflowError:
        text = repr(value) if len(repr(value)) <= 40 else f"{repr(value)[:12]}...({len(repr(value))} digits)"
        raise ValueError(f"{name} = {text} is invalid: too large for a double (must be finite)") from None


# Per-joint fields: one number for each of joints 1 and 2.
_PAIRS = ("rotor_inertia", "gear_ratio")


def _pair(name: str, value: Any) -> tuple[float, float]:
    """(a, b) from a sequence of two numbers (a TOML list), each named in the error."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise ValueError(f"{name} = {value!r} is invalid: must be two numbers, one per joint (joints 1 and 2)")
    items = tuple(value)
    if len(items) != 2:
        raise ValueError(f"{name} = {value!r} is invalid: must be two numbers, one per joint (joints 1 and 2)")
    for i, v in enumerate(items):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
            raise ValueError(f"{name}[{i}] = {v!r} is invalid: must be a number")
    return (_as_float(f"{name}[0]", items[0]), _as_float(f"{name}[1]", items[1]))


@dataclasses.dataclass(frozen=True)
class PlantParams:
    """Planar free-floating base + rigid link + flexible Euler-Bernoulli link.

    Units: kg, m, kg m^2, kg/m, N m^2. ``damping_ratio`` holds one ratio per mode (default 0).
    ``rotor_inertia`` [kg m^2] and ``gear_ratio`` [-] are pairs (joints 1 and 2): the motor rotors,
    whose reflected inertia is ``rotor_inertia * gear_ratio**2``; ``tip_mass`` [kg] and
    ``tip_inertia`` [kg m^2] are the payload at the flexible link's tip. All default to the paper's
    arm (no rotors, no payload).
    Construction validates every field; a bad one raises ``ValueError`` naming it and its value.
    """

    m0: float = 40.0
    l0: float = 1.5
    J0: float = 35.0
    m1: float = 2.0
    l1: float = 2.0
    a1: float = 1.0
    J1: float = 2.0
    l2: float = 1.0
    rho: float = 1.0
    EI: float = 40.0
    n_modes: int = 2
    shapes: str = "cantilever"
    damping_ratio: tuple[float, ...] = ()
    rotor_inertia: tuple[float, float] = (0.0, 0.0)
    gear_ratio: tuple[float, float] = (1.0, 1.0)
    tip_mass: float = 0.0
    tip_inertia: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "shapes":
                if not isinstance(value, str) or value not in _SHAPES:
                    raise ValueError(f"PlantParams.shapes = {value!r} is invalid: use one of {sorted(_SHAPES)}")
            elif f.name == "n_modes":
                if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
                    raise ValueError(f"PlantParams.n_modes = {value!r} is invalid: must be an integer")
                if not 1 <= value <= _core.MAX_MODES:
                    raise ValueError(
                        f"PlantParams.n_modes = {value!r} is invalid: must be between 1 and {_core.MAX_MODES}"
                    )
                object.__setattr__(self, "n_modes", int(value))
            elif f.name == "damping_ratio":
                if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
                    raise ValueError(
                        f"PlantParams.damping_ratio = {value!r} is invalid: must be a sequence of numbers, one per mode"
                    )
                ratios = tuple(value)
                for i, z in enumerate(ratios):
                    if isinstance(z, (bool, np.bool_)) or not isinstance(z, numbers.Real):
                        raise ValueError(f"PlantParams.damping_ratio[{i}] = {z!r} is invalid: must be a number")
                    _as_float(f"PlantParams.damping_ratio[{i}]", z)
                object.__setattr__(self, "damping_ratio", ratios)
                if len(ratios) not in (0, self.n_modes):
                    raise ValueError(
                        f"PlantParams.damping_ratio = {ratios!r} is invalid: give one ratio per "
                        f"mode ({self.n_modes}) or none"
                    )
            elif f.name in _PAIRS:
                object.__setattr__(self, f.name, _pair(f"PlantParams.{f.name}", value))
            elif isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
                raise ValueError(f"PlantParams.{f.name} = {value!r} is invalid: must be a number")
            else:
                _as_float(f"PlantParams.{f.name}", value)
        message = _core.validation_error(self.to_cpp())
        if message:
            raise ValueError(message)

    def __repr__(self) -> str:
        # Only what differs from the paper's set, so the repr is short and evaluates back.
        changed = [
            f"{f.name}={getattr(self, f.name)!r}"
            for f in dataclasses.fields(self)
            if getattr(self, f.name) != f.default
        ]
        return f"PlantParams({', '.join(changed)})"

    @classmethod
    def paper(cls, **overrides: Any) -> PlantParams:
        """The paper's Section 4 parameter set, optionally with some fields replaced."""
        return cls(**overrides)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], where: str = "plant") -> PlantParams:
        """Build from a mapping (e.g. a TOML table); unknown keys are rejected by name. A number for
        ``damping_ratio`` is the same ratio for every mode, so that it follows ``n_modes``."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown key(s) in [{where}]: {', '.join(unknown)}; known: {sorted(known)}")
        values = dict(values)
        zeta = values.get("damping_ratio")
        if isinstance(zeta, numbers.Real) and not isinstance(zeta, (bool, np.bool_)):
            n = values.get("n_modes", cls.n_modes)
            if isinstance(n, numbers.Integral) and not isinstance(n, (bool, np.bool_)) and 1 <= n <= _core.MAX_MODES:
                values["damping_ratio"] = (zeta,) * int(n)
        return cls(**values)

    def replace(self, **changes: Any) -> PlantParams:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["damping_ratio"] = list(self.damping_ratio)
        for name in _PAIRS:
            d[name] = list(getattr(self, name))
        return d

    def to_cpp(self) -> _core.PlantParamsCpp:
        p = _core.PlantParamsCpp()
        for name in ("m0", "l0", "J0", "m1", "l1", "a1", "J1", "l2", "rho", "EI", "tip_mass", "tip_inertia"):
            setattr(p, name, float(getattr(self, name)))
        p.n_modes = int(self.n_modes)
        p.shapes = _SHAPES[self.shapes]
        ratios = [0.0] * _core.MAX_MODES
        for i, z in enumerate(self.damping_ratio[: _core.MAX_MODES]):
            ratios[i] = float(z)  # NaN and inf are passed on for the C++ check to name
        p.damping_ratio = ratios
        p.rotor_inertia = list(self.rotor_inertia)
        p.gear_ratio = list(self.gear_ratio)
        return p
