"""Convergence of the plant model in the number of assumed modes (the table of docs/model.md).

For the paper's arm at its initial configuration th = (0.1, 1.5, -0.5), eta = 0, with and without
the joint rotors (rotor_inertia = [1e-5, 2e-6] kg m^2, gear_ratio = [100, 100]: reflected 0.1 and
0.02 kg m^2): the first three natural frequencies with the joints locked and free, and the reduced
inertia of joint 2, D_req(2, 2), for every n from 2 to MAX_MODES (12). Prints a markdown table,
then the largest relative change of those quantities between n = 8, 10 and 12.

    python bench/model_convergence.py
"""

from __future__ import annotations

import flexspace
import numpy as np
from flexspace import PlantParams

ROTORS = {"rotor_inertia": (1e-5, 2e-6), "gear_ratio": (100.0, 100.0)}
THETA = np.array([0.1, 1.5, -0.5])


def quantities(params: PlantParams) -> np.ndarray:
    """(locked w1..w3, free w1..w3, D_req(2, 2)), NaN where the model has fewer than three modes."""
    plant = flexspace.Plant(params)
    q = np.concatenate([THETA, np.zeros(params.n_modes)])
    out = np.full(7, np.nan)
    locked = plant.natural_frequencies(q, joints="locked")[:3]
    free = plant.natural_frequencies(q, joints="free")[:3]
    out[: locked.size] = locked
    out[3 : 3 + free.size] = free
    out[6] = plant.reduced_dynamics(q, np.zeros_like(q))[0][2, 2]
    return out


def cells(values: np.ndarray) -> list[str]:
    return ["-" if np.isnan(x) else f"{x:.6g}" for x in values]


def main() -> None:
    head = "| rotors | n | locked w1, w2, w3 [rad/s] | free w1, w2, w3 [rad/s] | D_req(2,2) [kg m^2] |"
    print(head)
    print("|---|---|---|---|---|")
    rows = {}
    for label, extra in (("bundled", ROTORS), ("none", {})):
        for n in range(2, flexspace.MAX_MODES + 1):
            rows[label, n] = v = quantities(PlantParams.paper(n_modes=n, **extra))
            c = cells(v)
            print(f"| {label} | {n} | {', '.join(c[0:3])} | {', '.join(c[3:6])} | {c[6]} |")
    print()
    print("| rotors | from n | to n = 12 | max relative change, locked w1..w3 | free w1..w3 | D_req(2,2) |")
    print("|---|---|---|---|---|---|")
    top = flexspace.MAX_MODES
    for label in ("bundled", "none"):
        for n in (8, 10):
            change = np.abs(rows[label, n] / rows[label, top] - 1)
            print(f"| {label} | {n} | {top} | {change[:3].max():.2g} | {change[3:6].max():.2g} | {change[6]:.2g} |")


if __name__ == "__main__":
    main()
