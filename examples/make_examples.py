"""Regenerate the controller files shipped in examples/ (run from the repository root):

    python examples/make_examples.py

- flight_n2.cfg: `flexspace design bundled:flight` (the sampled-data flight design, T = 1 ms, n = 2);
  the flight_loop example runs it in CI for 8 s and fails if the late error exceeds 1e-3 rad.
- flight_realistic_n2.cfg: `flexspace design --structure output_feedback` on the arm as built
  (rotors of 0.1 and 0.02 kg m^2 reflected, 0.5 % modal damping, a plant of 6 modes, a model of 2):
  the output-feedback design, checked on the plant and the uncertainty set; CI runs it on the
  bench from C++ (flight_loop, sensors only, one period in flight) and fails above 1e-4 rad.
- hybrid_rbf_n2.cfg: the paper scenario's hybrid + RBF design (the paper's continuous-time law,
  which does not hold the trajectory at 1 kHz: kept to show exactly that).

tests/python/test_shipped_examples.py checks that the shipped files are what this writes.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from flexspace import specs
from flexspace.cli import bundled_scenario, main
from flexspace.config import load_scenario
from flexspace.flight_config import write_controller_config

HYBRID_COMMENT = """The paper scenario python/flexspace/scenarios/paper.toml (n = 2, hybrid + RBF: 7 nodes over
th, th', eta, eta' with scaled modal inputs, gamma = 300, LQR K_F at the initial configuration),
written by examples/make_examples.py. This is the paper's continuous-time law: run at 1 kHz by
flight_loop it loses joint 2 (status tracking_lost); examples/flight_n2.cfg is the flight design."""


# The arm as built, on top of bundled:flight: joint rotors, 0.5 % modal damping, six plant modes.
AS_BUILT = [
    "--set",
    "plant.rotor_inertia=[1e-5, 2e-6]",
    "--set",
    "plant.gear_ratio=[100.0, 100.0]",
    "--set",
    "plant.n_modes=6",
    "--set",
    "model.n_modes=2",
    "--set",
    "plant.damping_ratio=[0.005, 0.005, 0.005, 0.005, 0.005, 0.005]",
]


def write_examples(out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        if main(["design", "bundled:flight", "--out", tmp]) != 0:
            raise SystemExit("flexspace design bundled:flight failed")
        flight = out / "flight_n2.cfg"
        flight.write_text((Path(tmp) / "controller.cfg").read_text())
    with tempfile.TemporaryDirectory() as tmp:
        if main(["design", "bundled:flight", "--structure", "output_feedback", "--out", tmp, *AS_BUILT]) != 0:
            raise SystemExit("flexspace design --structure output_feedback failed")
        realistic = out / "flight_realistic_n2.cfg"
        realistic.write_text((Path(tmp) / "controller.cfg").read_text())
    spec = specs.controller_spec(load_scenario(bundled_scenario("paper")))
    hybrid = write_controller_config(
        specs.core_controller_config(spec),
        out / "hybrid_rbf_n2.cfg",
        trajectory=spec.trajectory,
        comment=HYBRID_COMMENT,
    )
    return [flight, realistic, hybrid]


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent
    for path in write_examples(target):
        print(f"wrote {path}")
