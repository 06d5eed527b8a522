"""What a controller of your own in Python costs beside a built-in scheme (a benchmark, never a test).

    taskset -c 1 python3 bench/own_controller.py [--repeat 5] [--duration 8]

bundled:flight_realistic (the test bench: 6-mode plant at the automatic step of 0.25 ms, sensors,
drives) for --duration seconds at T = 1 ms, i.e. duration / T + 1 controller calls, under

1. the scenario's built-in scheme (observer_lqr, designed once outside the timing);
2. the built-in computed_torque scheme;
3. a Python controller that returns zeros (the cost of the call itself: the GIL, the measurement
   copy, the torque's conversion);
4. a Python PD + feed-forward on the measured angles and rates (NumPy: the trajectory evaluated,
   a 3 x 3 product), the law of examples/pd_feedforward.hpp.

Each line: the C++ loop's time (Result.wall_time_s, which includes the Python calls), the median of
--repeat runs, and for the Python ones the time per call beyond the built-in computed_torque run.
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np
from flexspace import load_scenario, run
from flexspace.own_controller import trajectory
from flexspace.plant import Plant
from flexspace.specs import controller_spec


class Zero:
    def step(self, t, m):
        return np.zeros(3)


class PdFeedForward:
    def __init__(self, scenario, wn=20.0):
        self.reference = trajectory(scenario)
        q0 = np.concatenate([scenario.initial.theta, np.zeros(scenario.plant.n_modes)])
        self.inertia = Plant(scenario.plant).mass_matrix(q0)[:3, :3]
        self.kp, self.kd = wn**2, 2.0 * wn

    def step(self, t, m):
        position, velocity, acceleration = self.reference.evaluate(t)
        tau = self.inertia @ (acceleration + self.kd * (velocity - m.rate) + self.kp * (position - m.angle))
        return np.clip(tau, -30.0, 30.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--duration", type=float, default=8.0)
    args = parser.parse_args()
    scenario = load_scenario("bundled:flight_realistic").replace("simulation", duration=args.duration)
    calls = round(args.duration / scenario.simulation.control_period) + 1
    builtin_spec = controller_spec(scenario)  # the flight design: made once, not timed
    cases = [
        ("built-in observer_lqr (the scenario's)", lambda: run(scenario, spec=builtin_spec)),
        ("built-in computed_torque", lambda: run(scenario, scheme="computed_torque")),
        ("Python: return zeros", lambda: run(scenario, controller=Zero())),
        ("Python: PD + feed-forward (NumPy)", lambda: run(scenario, controller=PdFeedForward(scenario))),
    ]
    print(f"bundled:flight_realistic, {args.duration:g} s, T = 1 ms ({calls} controller calls), dt = 0.25 ms")
    print(f"{'controller':42s} {'C++ loop [s]':>13s} {'per call beyond computed_torque':>32s}  status")
    reference = None
    for name, case in cases:
        times, status = [], ""
        for _ in range(args.repeat):
            result = case()
            times.append(result.wall_time_s)
            status = result.status
        median = statistics.median(times)
        if name == "built-in computed_torque":
            reference = median
        extra = ""
        if name.startswith("Python") and reference is not None:
            extra = f"{1e6 * (median - reference) / calls:.1f} us"
        print(f"{name:42s} {median:13.3f} {extra:>32s}  {status.split(':')[0]}")


if __name__ == "__main__":
    main()
