"""The cost of one Plant call from Python, side by side in one process: the methods users call
(flexspace.Plant), the bound C++ methods of its base class called directly
(flexspace._core.PlantCore), and Pinocchio's ABA from Python on the rigid equivalent of the
paper's arm (the model of bench/peers/peers.cpp) when the ``pin`` package is installed.

    python3 bench/python_calls.py [--calls 20000] [--rounds 7]

Run with an older tree's package (whose Plant checked its inputs in Python around the bare
binding) it measures that tree: the script prints which kind of Plant it found.

Rounds interleave the contenders (A B C A B C ...) so that a neighbour's load falls on all of
them alike; the figure is the median over rounds of the mean per call. Ratios are of medians
from the same run.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from flexspace import Plant, PlantParams, _core


def per_call(fn, calls: int) -> float:
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - t0) / calls


def pinocchio_aba():
    """pinocchio.aba(model, data, q, v, tau) on the rigid equivalent, or None without pin."""
    try:
        import pinocchio as pin
    except ImportError:
        return None
    p = PlantParams.paper()

    def inertia(m, cx, jz):
        return pin.Inertia(m, np.array([cx, 0.0, 0.0]), np.diag([jz, jz, jz]))

    model = pin.Model()
    base = model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(base, inertia(p.m0, 0.0, p.J0), pin.SE3.Identity())
    to_j1 = pin.SE3(np.eye(3), np.array([p.l0, 0.0, 0.0]))
    j1 = model.addJoint(base, pin.JointModelRZ(), to_j1, "joint1")
    model.appendBodyToJoint(j1, inertia(p.m1, p.a1, p.J1), pin.SE3.Identity())
    to_j2 = pin.SE3(np.eye(3), np.array([p.l1, 0.0, 0.0]))
    j2 = model.addJoint(j1, pin.JointModelRZ(), to_j2, "joint2")
    mb = p.rho * p.l2
    model.appendBodyToJoint(j2, inertia(mb, 0.5 * p.l2, mb * p.l2**2 / 12.0), pin.SE3.Identity())
    data = model.createData()
    v0 = np.zeros(model.nv)
    v0[-2:] = 1.5, -0.5
    q = pin.integrate(model, pin.neutral(model), v0)
    v = np.array([0.01, -0.02, 0.05, 0.3, -0.2])
    tau = np.array([0.0, 0.0, 0.1, 0.2, 0.01])
    return lambda: pin.aba(model, data, q, v, tau), pin.__version__


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=20000)
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()

    import flexspace.plant

    python_checked = hasattr(flexspace.plant, "_checked")  # the older trees' wrapper
    print(
        "Plant: input checks in Python around the bare binding"
        if python_checked
        else "Plant: the bound C++ methods, input checks in C++ (PlantCore is the same method)"
    )
    plant = Plant()  # the paper's plant, n = 2: 5 coordinates like the rigid equivalent's 5 velocities
    bare = _core.PlantCore(PlantParams.paper().to_cpp())
    q = np.array([0.1, 1.5, -0.5, 1e-3, -5e-4])
    qd = np.array([0.01, -0.3, 0.25, 2e-3, -1e-3])
    tau = np.array([0.0, 0.1, -0.01])
    qs, qds = q.copy(), qd.copy()
    qb, qdb = q.copy(), qd.copy()

    contenders = {
        "Plant.forward_dynamics": lambda: plant.forward_dynamics(q, qd, tau),
        "PlantCore.forward_dynamics (bare binding)": lambda: _core.PlantCore.forward_dynamics(bare, q, qd, tau),
        "Plant.mass_matrix": lambda: plant.mass_matrix(q),
        "PlantCore.mass_matrix (bare binding)": lambda: _core.PlantCore.mass_matrix(bare, q),
        "Plant.step (RK4, in place)": lambda: plant.step(qs, qds, tau, 1e-6),
        "PlantCore.step (bare binding)": lambda: _core.PlantCore.step(bare, qb, qdb, tau, 1e-6),
    }
    aba = pinocchio_aba()
    if aba is not None:
        contenders[f"pinocchio.aba (pin {aba[1]}, rigid equivalent)"] = aba[0]
    samples: dict[str, list[float]] = {k: [] for k in contenders}
    for fn in contenders.values():
        per_call(fn, 1000)  # warm-up
    for _ in range(args.rounds):
        for name, fn in contenders.items():
            samples[name].append(per_call(fn, args.calls))
    med = {k: 1e6 * statistics.median(v) for k, v in samples.items()}
    width = max(map(len, med))
    for k, v in med.items():
        print(f"{k:<{width}}  {v:7.3f} us/call")
    print()
    fd = med["Plant.forward_dynamics"]
    print(f"Plant.forward_dynamics / bare binding: {fd / med['PlantCore.forward_dynamics (bare binding)']:.3f}")
    print(f"Plant.step / bare binding: {med['Plant.step (RK4, in place)'] / med['PlantCore.step (bare binding)']:.3f}")
    if aba is not None:
        print(
            f"Plant.forward_dynamics / pinocchio.aba: {fd / med[next(k for k in med if k.startswith('pinocchio'))]:.3f}"
        )
    else:
        print("pinocchio is not installed (pip install pin): no pinocchio.aba row")


if __name__ == "__main__":
    main()
