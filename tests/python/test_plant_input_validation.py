"""Every validation error path refuses with a ValueError (TypeError for a wrong params object)
whose message names the offending field or argument and its value."""

from __future__ import annotations

import math
import re

import flexspace
import numpy as np
import pytest
from flexspace import PlantParams

POSITIVE_FIELDS = ["m0", "l0", "J0", "m1", "l1", "J1", "l2", "rho", "EI"]
NON_POSITIVE_OR_NON_FINITE = [0.0, -1.0, -1e-300, math.nan, math.inf, -math.inf]


def raises_naming(*parts: str, exc: type[Exception] = ValueError):
    """pytest.raises whose message must contain every part (literally)."""
    return pytest.raises(exc, match=".*".join(re.escape(p) for p in parts))


# ---------------------------------------------------------------------------------------------
# PlantParams


@pytest.mark.parametrize("field", POSITIVE_FIELDS)
@pytest.mark.parametrize("value", NON_POSITIVE_OR_NON_FINITE)
def test_non_positive_or_non_finite_field_is_refused(field: str, value: float) -> None:
    with raises_naming(f"PlantParams.{field} = {value:g}", "positive and finite"):
        PlantParams(**{field: value})


@pytest.mark.parametrize("field", [*POSITIVE_FIELDS, "a1"])
@pytest.mark.parametrize("value", [True, False, "1.0", None, [1.0], 1 + 0j])
def test_non_numeric_field_is_refused(field: str, value: object) -> None:
    with raises_naming(f"PlantParams.{field} = {value!r}", "must be a number"):
        PlantParams(**{field: value})


@pytest.mark.parametrize("a1", [-0.1, 2.0 + 1e-9, 5.0, math.nan, math.inf])
def test_link_centroid_outside_the_link_is_refused(a1: float) -> None:
    with raises_naming(f"PlantParams.a1 = {a1:g}", "0 <= a1 <= l1 = 2"):
        PlantParams(a1=a1)  # l1 = 2


@pytest.mark.parametrize("a1", [0.0, 2.0])
def test_link_centroid_at_either_end_is_accepted(a1: float) -> None:
    assert PlantParams(a1=a1).a1 == a1


@pytest.mark.parametrize("n", [0, 13, -1, 100, 10**30])
def test_number_of_modes_out_of_range_is_refused(n: int) -> None:
    with raises_naming(f"PlantParams.n_modes = {n}", "between 1 and 12"):
        PlantParams(n_modes=n)


@pytest.mark.parametrize("n", [2.0, True, "2", None])
def test_non_integer_number_of_modes_is_refused(n: object) -> None:
    with raises_naming(f"PlantParams.n_modes = {n!r}", "integer"):
        PlantParams(n_modes=n)


def test_numpy_integer_number_of_modes_is_accepted() -> None:
    p = PlantParams(n_modes=np.int64(3))
    assert p.n_modes == 3 and type(p.n_modes) is int
    assert flexspace.Plant(p).n_dof == 6


@pytest.mark.parametrize("shapes", ["legendre", "Cantilever", "", None, 0, ["cantilever"]])
def test_unknown_shape_family_is_refused(shapes: object) -> None:
    with raises_naming(f"PlantParams.shapes = {shapes!r}", "cantilever", "polynomial"):
        PlantParams(shapes=shapes)


@pytest.mark.parametrize(
    ("ratios", "message"),
    [
        ((0.1,), "PlantParams.damping_ratio = (0.1,) is invalid: give one ratio per mode (2)"),
        ((0.1, 0.2, 0.3), "PlantParams.damping_ratio = (0.1, 0.2, 0.3) is invalid"),
        ((0.1, -0.2), "PlantParams.damping_ratio[1] = -0.2 is invalid"),
        ((0.1, math.nan), "PlantParams.damping_ratio[1] = nan is invalid"),
        ((math.inf, 0.1), "PlantParams.damping_ratio[0] = inf is invalid"),
        ((0.1, "a"), "PlantParams.damping_ratio[1] = 'a' is invalid"),
        ((True, 0.1), "PlantParams.damping_ratio[0] = True is invalid"),
        (0.1, "PlantParams.damping_ratio = 0.1 is invalid"),
        ("ab", "PlantParams.damping_ratio = 'ab' is invalid"),
    ],
)
def test_bad_damping_ratio_is_refused(ratios: object, message: str) -> None:
    with raises_naming(message):
        PlantParams(damping_ratio=ratios)


def test_unknown_mapping_key_is_refused() -> None:
    with raises_naming("unknown key(s) in [plant]: mass0"):
        PlantParams.from_mapping({"mass0": 1.0})


def test_plant_refuses_a_non_params_object() -> None:
    with raises_naming("params must be a PlantParams, got dict", exc=TypeError):
        flexspace.Plant({"m0": 40.0})


def test_paper_parameters_are_the_default() -> None:
    p = PlantParams.paper()
    assert (p.m0, p.l0, p.J0, p.m1, p.l1, p.a1, p.J1, p.l2, p.rho, p.EI, p.n_modes) == (
        40.0,
        1.5,
        35.0,
        2.0,
        2.0,
        1.0,
        2.0,
        1.0,
        1.0,
        40.0,
        2,
    )
    assert p.shapes == "cantilever" and p == PlantParams()


# ---------------------------------------------------------------------------------------------
# Arrays given to the plant

N_DOF = 5
Z = np.zeros(N_DOF)
Z3 = np.zeros(3)


@pytest.fixture(scope="module")
def plant() -> flexspace.Plant:
    return flexspace.Plant(PlantParams.paper())


# (method name, positional arguments); the argument names are those the messages use.
CALLS = {
    "mass_matrix": ("q",),
    "bias_forces": ("q", "qd"),
    "forward_dynamics": ("q", "qd", "tau"),
    "reduced_dynamics": ("q", "qd"),
    "kinetic_energy": ("q", "qd"),
    "potential_energy": ("q",),
    "energy": ("q", "qd"),
    "angular_momentum": ("q", "qd"),
    "center_of_mass_offset": ("q",),
    "body_positions": ("q",),
    "modal_analysis": ("q",),
    "natural_frequencies": ("q",),
}


def good_args(names: tuple[str, ...]) -> list[np.ndarray]:
    return [Z3.copy() if n == "tau" else Z.copy() for n in names]


def shape_text(a: np.ndarray) -> str:
    shape = np.shape(a)
    return f"({shape[0]},)" if len(shape) == 1 else "(" + ", ".join(map(str, shape)) + ")"


BAD_SHAPES = [np.zeros(4), np.zeros(6), np.zeros((5, 1)), np.zeros((1, 5)), np.float64(0.0)]


@pytest.mark.parametrize("method", sorted(CALLS))
def test_wrong_array_shape_is_refused(plant: flexspace.Plant, method: str) -> None:
    names = CALLS[method]
    for i, name in enumerate(names):
        size = 3 if name == "tau" else N_DOF
        for bad in BAD_SHAPES if name != "tau" else [np.zeros(2), np.zeros(4), np.zeros((3, 1))]:
            args = good_args(names)
            args[i] = bad
            with raises_naming(f"{name} must have shape ({size},), got {shape_text(bad)}"):
                getattr(plant, method)(*args)


@pytest.mark.parametrize("method", sorted(CALLS))
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_entry_is_refused(plant: flexspace.Plant, method: str, bad: float) -> None:
    names = CALLS[method]
    for i, name in enumerate(names):
        args = good_args(names)
        args[i][-1] = bad
        index = args[i].size - 1
        with raises_naming(f"{name}[{index}] = {bad}", "not finite"):
            getattr(plant, method)(*args)


def test_unknown_joint_condition_is_refused(plant: flexspace.Plant) -> None:
    with raises_naming("joints = 'pinned' is unknown", "free", "locked", "clamped"):
        plant.natural_frequencies(Z, joints="pinned")


@pytest.mark.parametrize("x", [-1e-9, 1.0 + 1e-9, math.nan, math.inf])
def test_flexible_link_point_off_the_link_is_refused(plant: flexspace.Plant, x: float) -> None:
    with raises_naming(f"x[1] = {x!r}", "0 <= x <= l2 = 1.0"):
        plant.flexible_link_points(Z, np.array([0.5, x]))


# ---------------------------------------------------------------------------------------------
# step and rollout

BAD_DT = [0.0, -1e-3, -1e-12, math.nan, math.inf, -math.inf]


@pytest.mark.parametrize("dt", BAD_DT)
def test_step_refuses_bad_dt(plant: flexspace.Plant, dt: float) -> None:
    with raises_naming(f"dt = {dt!r} is invalid", "positive and finite"):
        plant.step(Z.copy(), Z.copy(), Z3, dt)


@pytest.mark.parametrize("dt", BAD_DT)
def test_rollout_refuses_bad_dt(plant: flexspace.Plant, dt: float) -> None:
    with raises_naming(f"dt = {dt!r} is invalid", "positive and finite"):
        plant.rollout(Z, Z, Z3, 10, dt)


def test_step_refuses_non_finite_state_and_torque(plant: flexspace.Plant) -> None:
    for name, pos in (("q", 0), ("qd", 1)):
        for bad in (math.nan, math.inf):
            args = [Z.copy(), Z.copy()]
            args[pos][2] = bad
            with raises_naming(f"{name}[2] = {bad!r}", "not finite"):
                plant.step(args[0], args[1], Z3, 1e-3)
    with raises_naming("tau[1] = nan", "not finite"):
        plant.step(Z.copy(), Z.copy(), np.array([0.0, math.nan, 0.0]), 1e-3)
    with raises_naming("tau must have shape (3,), got (2,)"):
        plant.step(Z.copy(), Z.copy(), np.zeros(2), 1e-3)


def test_step_refuses_state_it_cannot_update_in_place(plant: flexspace.Plant) -> None:
    with raises_naming("q must be a numpy float64 array of shape (5,)", "in place", "got list"):
        plant.step([0.0] * 5, Z.copy(), Z3, 1e-3)
    for bad in (np.zeros(5, dtype=np.float32), np.zeros(10)[::2], np.zeros(4)):
        with raises_naming("q must be a writable, contiguous float64 array of shape (5,)"):
            plant.step(bad, Z.copy(), Z3, 1e-3)
    frozen = Z.copy()
    frozen.setflags(write=False)
    with raises_naming("qd must be a writable, contiguous float64 array of shape (5,)"):
        plant.step(Z.copy(), frozen, Z3, 1e-3)


def test_unknown_integrator_is_refused(plant: flexspace.Plant) -> None:
    with raises_naming("integrator = 'euler' is unknown", "rk4", "semi_implicit_euler"):
        plant.step(Z.copy(), Z.copy(), Z3, 1e-3, integrator="euler")
    with raises_naming("integrator = 'RK4' is unknown"):
        plant.rollout(Z, Z, Z3, 3, 1e-3, integrator="RK4")


def test_rollout_refuses_bad_arguments(plant: flexspace.Plant) -> None:
    with raises_naming("steps = -1 is invalid: must be >= 0"):
        plant.rollout(Z, Z, Z3, -1, 1e-3)
    for steps in (1.5, "10", None, True):
        with raises_naming(f"steps = {steps!r} is invalid: must be a non-negative integer"):
            plant.rollout(Z, Z, Z3, steps, 1e-3)
    for tau in (np.zeros(2), np.zeros((9, 3)), np.zeros((10, 2)), np.zeros((10, 3, 1))):
        with raises_naming("tau must have shape (3,) or (steps, 3) = (10, 3)"):
            plant.rollout(Z, Z, tau, 10, 1e-3)
    tau = np.zeros((10, 3))
    tau[4, 1] = math.inf
    with raises_naming("tau contains NaN or inf at flat index 13"):
        plant.rollout(Z, Z, tau, 10, 1e-3)
    bad = Z.copy()
    bad[3] = math.nan
    with raises_naming("q0[3] = nan is not finite"):
        plant.rollout(bad, Z, Z3, 10, 1e-3)
    with raises_naming("qd0[3] = nan is not finite"):
        plant.rollout(Z, bad, Z3, 10, 1e-3)
    with raises_naming("q0 must have shape (5,), got (4,)"):
        plant.rollout(np.zeros(4), Z, Z3, 10, 1e-3)


def test_array_checks_follow_the_number_of_modes() -> None:
    plant = flexspace.Plant(PlantParams.paper(n_modes=6))
    assert plant.mass_matrix(np.zeros(9)).shape == (9, 9)
    with raises_naming("q must have shape (9,), got (5,)"):
        plant.mass_matrix(np.zeros(5))
