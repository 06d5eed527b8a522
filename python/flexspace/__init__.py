"""flexspace: simulator and controllers for free-floating flexible space manipulators.

The hot loop (dynamics, integrators, controllers) is C++/Eigen in ``flexspace._core``; this
package adds configuration, control design (SciPy), plotting and the command-line tool.

    from flexspace import load_scenario, run
    result = run(load_scenario("bundled:paper"), scheme="hybrid")
"""

from __future__ import annotations

from . import _core
from .params import PlantParams
from .plant import Plant, Rollout

__version__ = "0.1.0"
MAX_MODES: int = _core.MAX_MODES

from .config import ConfigError, Scenario, bundled_names, bundled_scenario, load_scenario  # noqa: E402
from .simulation import Result, load_result, run  # noqa: E402

__all__ = [
    "MAX_MODES",
    "ConfigError",
    "Plant",
    "PlantParams",
    "Result",
    "Rollout",
    "Scenario",
    "__version__",
    "bundled_names",
    "bundled_scenario",
    "load_result",
    "load_scenario",
    "run",
]
