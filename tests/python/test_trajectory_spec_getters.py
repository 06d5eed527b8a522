"""The binding returns each trajectory's specification, so configurations can be written back
(flight config files) without the Python scenario at hand."""

import numpy as np
from flexspace import _core, flight_config
from flexspace.config import scenario_from_mapping
from flexspace.specs import core_trajectory


def test_spec_getters_round_trip_every_kind():
    T = _core.DesiredTrajectory
    s = T.sinusoid(np.array([0.0, 1, 2]), np.array([1.0, 2, 3]), np.array([0.5, 1, 2]), np.array([0.0, 0.1, 0.2]))
    np.testing.assert_array_equal(s.sinusoid_spec["amplitude"], [1.0, 2, 3])
    np.testing.assert_array_equal(T.constant(np.array([1.0, 2, 3])).constant_position, [1.0, 2, 3])
    qn = T.quintic(np.zeros(3), np.ones(3), 0.5, 2.0).quintic_spec
    assert qn["t_start"] == 0.5 and qn["duration"] == 2.0
    P = np.array([[0.0, 0, 0], [1, 2, 3], [2, 2, 2]])
    tab = T.table(np.array([0.0, 1, 3]), P, np.zeros((3, 3)), np.zeros((3, 3))).table_spec
    np.testing.assert_array_equal(tab["time"], [0, 1, 3])
    np.testing.assert_array_equal(tab["position"], P)


def test_flight_config_writes_a_quintic_trajectory_without_help(tmp_path):
    sc = scenario_from_mapping(
        {
            "trajectory": {
                "kind": "quintic",
                "start": [0, 1, -1],
                "goal": [0.2, 1.5, -0.5],
                "t_start": 0.5,
                "duration": 3.0,
            }
        }
    )
    traj = core_trajectory(sc.trajectory)
    text = flight_config._trajectory_from_core(traj)
    assert "quintic" in text and "3" in text
