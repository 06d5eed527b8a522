"""Every plot renders (Agg) to a non-empty PNG of the documented size."""

import numpy as np
import pytest
from flexspace import plotting
from PIL import Image


@pytest.fixture
def signals():
    t = np.linspace(0, 1, 101)
    q = np.column_stack([np.sin(t), np.cos(t), t, 1e-3 * np.sin(30 * t), 1e-5 * np.cos(90 * t)])
    three = np.column_stack([t, t, t])
    return {"t": t, "q": q, "qd": q, "tau": three, "th_d": q[:, :3], "th_h": q[:, :3], "e": 1e-3 * three}


def _check(path, size):
    with Image.open(path) as im:
        assert im.size == size
        pixels = np.asarray(im.convert("L"))
        assert pixels.std() > 1.0  # something was drawn, not a blank canvas


def test_run_figures(tmp_path, signals):
    paths = plotting.run_figures(signals, tmp_path, "x")
    assert len(paths) == 6
    for p in paths:
        _check(p, (800, 600) if p.name.endswith("errors.png") else (800, 450))


def test_paper_figures(tmp_path, signals):
    figs = plotting.paper_figures(signals, signals, tmp_path)
    assert sorted(figs) == [f"fig{k}" for k in range(2, 8)]
    for p in figs.values():
        _check(p, (800, 450))
