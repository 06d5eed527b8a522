"""flexspace: simulator and controllers for free-floating flexible space manipulators.

The hot loop (dynamics, integrators, controllers) is C++/Eigen in ``flexspace._core``; this
package adds configuration, control design (SciPy), plotting and the command-line tool.
"""

from __future__ import annotations

from . import _core
from .params import PlantParams
from .plant import Plant, Trajectory

__version__ = "0.1.0"
MAX_MODES: int = _core.MAX_MODES

__all__ = ["MAX_MODES", "Plant", "PlantParams", "Trajectory", "__version__"]
