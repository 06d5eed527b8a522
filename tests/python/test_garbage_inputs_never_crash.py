"""Hypothesis-generated garbage at the public entry points: every call either works or raises a
Python exception (ValueError/TypeError/ConfigError) with a message; none crashes the
interpreter or returns NaN silently."""

import math

import numpy as np
from flexspace import Plant, PlantParams
from flexspace.config import ConfigError, scenario_from_mapping
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

PLANT = Plant()
FIELDS = ["m0", "l0", "J0", "m1", "l1", "a1", "J1", "l2", "rho", "EI", "n_modes", "shapes", "damping_ratio"]
anything = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    st.lists(st.floats(), max_size=4),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
arrays = st.one_of(
    hnp.arrays(
        dtype=st.sampled_from([np.float64, np.float32, np.int64, np.complex128, np.bool_]),
        shape=hnp.array_shapes(min_dims=0, max_dims=3, max_side=7),
    ),
    st.lists(st.floats(), max_size=7),
    anything,
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(field=st.sampled_from(FIELDS), value=anything)
def test_plant_params_garbage(field, value):
    try:
        p = PlantParams(**{field: value})
    except (ValueError, TypeError) as exc:
        assert str(exc)
    else:
        try:  # whatever was accepted builds a plant, or is refused naming a field
            Plant(p)
        except ValueError as exc:
            assert "PlantParams." in str(exc)


@settings(max_examples=300, deadline=None)
@given(q=arrays, qd=arrays, tau=arrays)
def test_plant_methods_garbage(q, qd, tau):
    for call in (
        lambda: PLANT.mass_matrix(q),
        lambda: PLANT.bias_forces(q, qd),
        lambda: PLANT.forward_dynamics(q, qd, tau),
        lambda: PLANT.energy(q, qd),
        lambda: PLANT.reduced_dynamics(q, qd),
    ):
        try:
            out = call()
        except (ValueError, TypeError, RuntimeError) as exc:
            assert str(exc)
        else:
            vals = np.concatenate(
                [np.ravel(np.asarray(o, dtype=float)) for o in (out if isinstance(out, tuple) else (out,))]
            )
            assert np.all(np.isfinite(vals))


section_keys = {
    "plant": FIELDS,
    "controller": ["scheme", "kp", "kv"],
    "rbf": ["nodes", "width", "gamma", "inputs", "scale", "centres", "Q", "bound"],
    "lqr": ["a", "b", "q", "r", "design_point"],
    "simulation": ["dt", "duration", "integrator", "mode", "control_period", "record_every"],
    "trajectory": ["kind", "offset", "time", "position"],
    "initial": ["theta", "eta"],
    "nominal": ["mass_scale", "params"],
}


@settings(max_examples=400, deadline=None)
@given(data=st.data())
def test_scenario_mapping_garbage(data):
    section = data.draw(st.sampled_from(sorted(section_keys) + ["bogus"]))
    key = data.draw(st.sampled_from(section_keys.get(section, ["x"]) + ["unknown_key"]))
    doc = {section: {key: data.draw(anything)}} if section != "bogus" else {"bogus": 1}
    try:
        s = scenario_from_mapping(doc)
    except ConfigError as exc:
        assert str(exc)
    else:
        dt = s.simulation.dt  # "auto" (the default) or a number
        assert dt == "auto" or math.isfinite(dt)
        assert all(math.isfinite(v) for v in (s.rbf.width, s.rbf.gamma))
