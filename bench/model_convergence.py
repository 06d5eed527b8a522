"""Convergence of the plant model in the number of assumed modes (the table of docs/model.md).

For the paper's arm at its initial configuration th = (0.1, 1.5, -0.5), eta = 0, with and without
the joint rotors (rotor_inertia = [1e-5, 2e-6] kg m^2, gear_ratio = [100, 100]: reflected 0.1 and
0.02 kg m^2): the first three natural frequencies with the joints locked and free, and the reduced
inertia of joint 2, D_req(2, 2), for every n from 2 to MAX_MODES. Prints a markdown table.

    python bench/model_convergence.py
"""

from __future__ import annotations

import flexspace
import numpy as np
from flexspace import PlantParams

ROTORS = {"rotor_inertia": (1e-5, 2e-6), "gear_ratio": (100.0, 100.0)}
THETA = np.array([0.1, 1.5, -0.5])


def row(params: PlantParams) -> list[str]:
    plant = flexspace.Plant(params)
    q = np.concatenate([THETA, np.zeros(params.n_modes)])
    locked = plant.natural_frequencies(q, joints="locked")[:3]
    free = plant.natural_frequencies(q, joints="free")[:3]
    d22 = plant.reduced_dynamics(q, np.zeros_like(q))[0][2, 2]

    def cells(w):
        return [f"{x:.6g}" for x in w] + ["-"] * (3 - len(w))

    return cells(locked) + cells(free) + [f"{d22:.6g}"]


def main() -> None:
    head = "| rotors | n | locked w1, w2, w3 [rad/s] | free w1, w2, w3 [rad/s] | D_req(2,2) [kg m^2] |"
    print(head)
    print("|---|---|---|---|---|")
    for label, extra in (("bundled", ROTORS), ("none", {})):
        for n in range(2, flexspace.MAX_MODES + 1):
            c = row(PlantParams.paper(n_modes=n, **extra))
            print(f"| {label} | {n} | {', '.join(c[0:3])} | {', '.join(c[3:6])} | {c[6]} |")


if __name__ == "__main__":
    main()
