"""The controller files shipped in examples/ are what examples/make_examples.py writes today,
so they never go stale against the design code; the flight file holds the trajectory."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from flexspace import _core

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _make_examples():
    spec = importlib.util.spec_from_file_location("make_examples", EXAMPLES / "make_examples.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    out = tmp_path_factory.mktemp("examples")
    _make_examples().write_examples(out)
    return out


@pytest.mark.parametrize("name", ["flight_n2.cfg", "hybrid_rbf_n2.cfg"])
def test_shipped_controller_files_match_the_design_code(regenerated, name):
    shipped = _core.load_controller_config(str(EXAMPLES / name))
    fresh = _core.load_controller_config(str(regenerated / name))
    assert shipped.structure == fresh.structure and shipped.use_rbf == fresh.use_rbf
    assert shipped.hybrid.enabled == fresh.hybrid.enabled and shipped.start_blend_time == fresh.start_blend_time
    # Gains from SciPy's Riccati and Lyapunov solvers: equal to LAPACK round-off (1e-9 relative
    # covers the differences between LAPACK builds; a design change moves them by far more).
    for a, b in ((shipped.observer_lqr.K, fresh.observer_lqr.K), (shipped.hybrid.K_F, fresh.hybrid.K_F)):
        a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
        assert a.shape == b.shape
        if a.size:
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())
