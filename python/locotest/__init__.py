"""locotest: one walking controller, many physics engines.

The core (characters, engines, the controller, the stepping loop) is C++ in ``locotest._core``;
this package adds name resolution, recordings as numpy arrays and the analysis on top.
"""
from __future__ import annotations

from ._core import SimulationDivergedError, build_info, engines_not_built
from . import _core
from .data import character_path, controller_path, characters, styles
from .world import Controller, Recording, World, step_worlds

__version__ = _core.build_info()["version"]


def engines() -> list[str]:
    """Engine names this build can create, e.g. ``['ode', 'ode-quick']``."""
    return list(_core.engines())


__all__ = [
    "World", "Controller", "Recording", "step_worlds", "SimulationDivergedError", "engines", "engines_not_built",
    "build_info", "characters", "styles", "character_path", "controller_path",
]
