"""The speed machinery changes no result: the process pool returns what a serial loop does, in
order; the design cache gives back the design it stored (and designs afresh when any input,
the code or the file changes); the reproduction's tables are the same serial, parallel, with
and without the cache; a flight design checked on two workers keeps the candidate (or refuses
with the candidates) of one after the other; a flight sweep designs once per grid point."""

from __future__ import annotations

import dataclasses
import json
import pickle

import numpy as np
import pytest
from flexspace import cli, design_cache, flight, paper, parallel, specs, sweep
from flexspace.config import load_scenario


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    """The design cache switched on in a fresh folder for one test, off again after it."""
    folder = tmp_path / "designs"
    monkeypatch.setenv(design_cache.CACHE_ENV, str(folder))
    design_cache.enable(True)
    yield folder
    design_cache.enable(False)


def _square_or_fail(x: int) -> int:
    if x == 13:
        raise ValueError("thirteen")
    return x * x


def test_run_ordered_returns_results_in_item_order_serial_or_parallel():
    items = list(range(12))[::-1]
    seen = []
    serial = parallel.run_ordered(_square_or_fail, items, 1)
    par = parallel.run_ordered(_square_or_fail, items, 2, done=lambda i, r, s: seen.append((i, r)))
    assert serial == par == [x * x for x in items]
    assert sorted(seen) == [(i, x * x) for i, x in enumerate(items)]
    with pytest.raises(ValueError, match="thirteen"):
        parallel.run_ordered(_square_or_fail, [1, 13, 2], 2)
    with pytest.raises(ValueError, match="workers = -1"):
        parallel.worker_count(-1)


def test_canonical_record_tells_apart_what_differs():
    sc = load_scenario("bundled:flight")
    record = design_cache.canonical(sc)
    assert design_cache.canonical(load_scenario("bundled:flight")) == record
    assert design_cache.canonical(1) != design_cache.canonical(1.0)
    assert design_cache.canonical((1.0,)) != design_cache.canonical([1.0])
    assert design_cache.canonical(float("nan")) == {"float": "nan"}
    changed = [
        sc.replace("plant", EI=sc.plant.EI * (1 + 1e-15)),
        sc.replace("flight", check_points=sc.flight.check_points + 1),
        sc.replace("status", tracking_error=sc.status.tracking_error / 2),
        sc.replace("simulation", control_period=2e-3),
        sc.replace("nominal", mass_scale=0.91),
    ]
    keys = {design_cache.key("f", c) for c in changed} | {design_cache.key("f", sc)}
    assert len(keys) == len(changed) + 1
    assert design_cache.key("f", sc) != design_cache.key("g", sc)  # the design function is part of the key
    with pytest.raises(TypeError, match="canonical record"):
        design_cache.canonical(object())


def _short_flight(duration=1.0, **simulation):
    """The flight scenario with fewer candidates (observer gain 1 only: 10 of them) and a short run."""
    sc = load_scenario("bundled:flight").replace("flight", observer_gain=1.0)
    return sc.replace("simulation", duration=duration, **simulation)


# 20 ms is beyond what the flight design holds on this arm: every candidate is refused (the
# radius leaves 1 after 2.4 s at the earliest, so the whole run is checked).
REFUSED = {"duration": 8.0, "control_period": 0.02}


def test_cached_design_equals_a_fresh_one_and_a_torn_file_is_designed_again(cache_dir):
    sc = _short_flight()
    fresh = specs.controller_spec(sc)
    assert design_cache.statistics()["misses"] >= 1
    files = list(cache_dir.rglob("*.pickle"))
    assert len(files) == 1
    hits = design_cache.statistics()["hits"]
    again = specs.controller_spec(sc.replace("simulation", duration=1.0))  # an equal scenario: a hit
    assert design_cache.statistics()["hits"] == hits + 1
    assert design_cache.canonical(again) == design_cache.canonical(fresh)
    # the name and description cannot reach a design: the same entry
    specs.controller_spec(dataclasses.replace(sc, name="other", description="x"))
    assert len(list(cache_dir.rglob("*.pickle"))) == 1
    files[0].write_bytes(b"torn")
    design_cache.enable(True)
    redesigned = specs.controller_spec(sc)
    assert design_cache.canonical(redesigned) == design_cache.canonical(fresh)
    with open(files[0], "rb") as f:
        assert pickle.load(f)[1] == "value"  # stored again, whole


def test_a_refusal_is_cached_with_its_candidates(cache_dir):
    sc = _short_flight(**REFUSED)
    with pytest.raises(flight.FlightDesignError) as first:
        specs.controller_spec(sc)
    hits = design_cache.statistics()["hits"]
    with pytest.raises(flight.FlightDesignError) as second:
        specs.controller_spec(sc)
    assert design_cache.statistics()["hits"] == hits + 1
    assert str(second.value) == str(first.value)
    assert second.value.tried == first.value.tried and len(first.value.tried) == 10
    np.testing.assert_array_equal(second.value.radii, first.value.radii)


def test_flight_candidates_checked_on_two_workers_give_the_serial_refusal():
    from flexspace.step_choice import resolve_step

    sc = resolve_step(_short_flight(**REFUSED))[0]
    base = specs._paper_spec(sc, False, False, sc.n_model, None)
    outcomes = []
    for workers in (1, 2):
        with pytest.raises(flight.FlightDesignError) as exc:
            flight.design_for_scenario(sc, controller_config_for=specs.FlightConfigFor(base), workers=workers)
        outcomes.append((str(exc.value), exc.value.tried, exc.value.radii))
    assert outcomes[0][0] == outcomes[1][0] and outcomes[0][1] == outcomes[1][1]
    np.testing.assert_array_equal(outcomes[0][2], outcomes[1][2])


def test_flight_candidates_on_two_workers_keep_the_serial_design():
    # A goal no candidate meets: every candidate is checked and the most accurate stable one kept.
    from flexspace.step_choice import resolve_step

    sc = resolve_step(_short_flight(control_period=4e-3))[0]
    sc = sc.replace("status", tracking_error=1e-12, t_settle=0.5)
    base = specs._paper_spec(sc, False, False, sc.n_model, None)
    designs = [
        flight.design_for_scenario(sc, controller_config_for=specs.FlightConfigFor(base), workers=w) for w in (1, 2)
    ]
    assert designs[0].tried == designs[1].tried
    assert design_cache.canonical(designs[0]) == design_cache.canonical(designs[1])


def test_reproduction_tables_equal_serial_parallel_and_cached(paper_run, tmp_path, cache_dir):
    """The tables of a parallel run with the cache (cold, then warm) are those of the serial
    run without it (the session's paper_run fixture, flight table left out as there)."""
    serial = json.loads((paper_run / "tables.json").read_text())
    for workers, label in ((2, "cold"), (1, "warm")):
        out = tmp_path / label
        rep = paper.reproduce(out, flight=None, workers=workers)
        paper.write(rep, out)
        assert json.loads((out / "tables.json").read_text()) == serial, label
        report = (out / "report.md").read_text()
        assert "Wall time of each part" in report and "whole reproduction" in report
    assert design_cache.statistics()["hits"] > 0  # the warm run reused designs in this process


def test_no_cache_flag_leaves_the_cache_alone(tmp_path, monkeypatch):
    folder = tmp_path / "designs"
    monkeypatch.setenv(design_cache.CACHE_ENV, str(folder))
    try:
        short = ["--set", "simulation.duration=0.5", "--quiet"]
        code = cli.main(["run", "paper", "--out", str(tmp_path / "a"), *short, "--no-cache"])
        assert not folder.exists()
        assert cli.main(["run", "paper", "--out", str(tmp_path / "b"), *short]) == code
        assert len(list(folder.rglob("*.pickle"))) == 1
        a, b = (np.load(tmp_path / d / "hybrid.npz") for d in ("a", "b"))
        np.testing.assert_array_equal(a["q"], b["q"])
        # the command put the library's defaults back: no cache, one worker
        assert design_cache.settings() == (False, None) and parallel.default_workers() == 1
    finally:
        design_cache.enable(False)
        parallel.set_default_workers(1)


def test_flight_sweep_designs_once_for_all_drawn_plants(tmp_path, monkeypatch):
    text = (
        'scenario = "bundled:flight"\nschemes = ["observer_lqr"]\nruns = 4\nseed = 1\n'
        '[parameters.stiffness]\ntarget = "plant.EI"\ndistribution = "uniform"\nlow = 0.9\nhigh = 1.1\nrelative = true\n'
    )
    path = tmp_path / "mc.toml"
    path.write_text(text)
    sw = sweep.load_sweep(path)
    sw = dataclasses.replace(sw, scenario=sw.scenario.replace("simulation", duration=1.0))
    calls = []
    real = sweep.controller_spec

    def counting(sc, *args, **kwargs):
        calls.append(sc)
        return real(sc, *args, **kwargs)

    monkeypatch.setattr(sweep, "controller_spec", counting)
    sweep._FLIGHT_DESIGNS.clear()
    _, values = sweep.draw(sw)
    items, errors = sweep._items(sw, values, range(len(values)))
    assert errors == [""] * 4
    assert len(calls) == 1 and calls[0].plant == sw.scenario.plant  # designed on the nominal values
    assert len({it[0].EI for it in items}) == 4  # each run integrates its own drawn plant


def test_output_feedback_design_is_cached_and_gives_the_same_file(tmp_path, monkeypatch):
    """`flexspace design --structure output_feedback` stores its design (the C++ config as its
    file's text) and a second command writes the same file from the cache, without designing."""
    folder = tmp_path / "designs"
    monkeypatch.setenv(design_cache.CACHE_ENV, str(folder))
    calls = []
    from flexspace import output_feedback

    original = output_feedback.design_and_check

    def counting(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(output_feedback, "design_and_check", counting)
    args = ["design", "bundled:flight_realistic", "--structure", "output_feedback", "--no-runs", "--quiet"]
    try:
        assert cli.main([*args, "--out", str(tmp_path / "a")]) == 0
        assert len(calls) == 1 and len(list(folder.rglob("*.pickle"))) == 1
        assert cli.main([*args, "--out", str(tmp_path / "b")]) == 0
        assert len(calls) == 1  # the second design came from the cache
        assert (tmp_path / "a" / "controller.cfg").read_text() == (tmp_path / "b" / "controller.cfg").read_text()
        assert json.loads((tmp_path / "a" / "design.json").read_text()) == json.loads(
            (tmp_path / "b" / "design.json").read_text()
        )
        assert cli.main([*args, "--out", str(tmp_path / "c"), "--no-cache"]) == 0
        assert len(calls) == 2  # --no-cache designs afresh, to the same file
        assert (tmp_path / "c" / "controller.cfg").read_text() == (tmp_path / "a" / "controller.cfg").read_text()
    finally:
        design_cache.enable(False)
        parallel.set_default_workers(1)
