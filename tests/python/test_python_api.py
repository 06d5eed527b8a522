"""The Python API: top-level exports, with_modes, the error a mismatched replace gives, reprs,
and the rollout result's name."""

import dataclasses

import flexspace
import numpy as np
import pytest
from flexspace import ConfigError, Plant, PlantParams, load_scenario, run


def test_top_level_exports():
    for name in ("run", "load_scenario", "Result", "Scenario", "Rollout", "bundled_scenario", "bundled_names"):
        assert hasattr(flexspace, name) and name in flexspace.__all__
    assert not hasattr(flexspace, "Trajectory"), "the rollout result is Rollout ([trajectory] is the desired one)"


def test_cli_and_sweep_do_not_import_each_other():
    import ast
    from pathlib import Path

    src = Path(flexspace.__file__).parent
    for module, other in (("sweep", "cli"), ("paper", "cli"), ("config", "cli")):
        tree = ast.parse((src / f"{module}.py").read_text())
        names = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert other not in names, f"{module} imports {other}"


@pytest.mark.parametrize("n", [1, 3, 4, 6])
def test_with_modes_resizes_everything_and_runs(n):
    s = load_scenario("paper").replace("initial", eta=(1e-4, -2e-5))
    s = s.replace("plant", damping_ratio=(0.01, 0.02))
    m = s.with_modes(n)
    assert m.plant.n_modes == n and len(m.initial.eta) == n and len(m.plant.damping_ratio) == n
    assert m.initial.eta[: min(n, 2)] == (1e-4, -2e-5)[: min(n, 2)]
    short = m.replace("simulation", duration=0.05, dt=1e-4, control_period=1e-4)
    r = run(short, "hybrid")
    assert r.completed and r["q"].shape[1] == 3 + n


def test_replacing_the_plant_alone_says_to_use_with_modes():
    s = load_scenario("paper")
    with pytest.raises(ConfigError, match=r"\[initial\]\.eta has 2 entries but \[plant\]\.n_modes = 4.*with_modes"):
        dataclasses.replace(s, plant=s.plant.replace(n_modes=4))


def test_with_modes_refuses_what_it_cannot_resize():
    s = load_scenario("paper")
    with pytest.raises(ConfigError, match="between 1 and"):
        s.with_modes(0)
    listed = s.replace("lqr", q=(1.0,) * 10)
    with pytest.raises(ConfigError, match=r"\[lqr\]\.q is a list.*scalar q"):
        listed.with_modes(3)


def test_reprs_are_short_and_say_what_they_are():
    p = PlantParams.paper(n_modes=4)
    assert repr(p) == "PlantParams(n_modes=4)" and eval(repr(p), {"PlantParams": PlantParams}) == p
    assert repr(PlantParams()) == "PlantParams()"
    assert repr(Plant(p)) == "Plant(PlantParams(n_modes=4))"
    s = load_scenario("paper")
    assert repr(s) == "<Scenario 'paper': hybrid, 2 modes, 8 s at dt = auto (continuous, rk4)>"
    assert "8 s at dt = 0.0005 s (continuous" in repr(s.replace("simulation", dt=5e-4))
    r = run(s.replace("simulation", duration=0.1), "rbf")
    # 0.1 s ends before t_settle: the repr names the status kind, unverified (Result.status says why)
    assert (
        repr(r).startswith("<Result 'paper'/rbf: unverified, t = 0..0.1 s, 101 samples, 2 modes") and len(repr(r)) < 200
    )
    roll = Plant(p).rollout(np.zeros(7), np.zeros(7), np.zeros(3), steps=5, dt=1e-3)
    assert repr(roll) == "<Rollout: 5 steps, t = 0..0.005 s, 7 coordinates, ok>"
