"""locotest: one walking controller, many physics engines.

The core (characters, engines, the controller, the stepping loop) is C++ in ``locotest._core``;
this package adds name resolution, recordings as numpy arrays and the analysis on top.
"""
from __future__ import annotations


def _load_ode_rng() -> None:
    # ODE's quickstep draws from one process-wide random seed; this small library gives each thread a
    # stream of its own and must be in the global symbol scope before ODE is loaded (ode_rng_hook.cc).
    # Without it (or with LOCOTEST_NO_ODE_RNG=1) ode-quick gives the same results, one world's quickstep
    # at a time.
    import ctypes
    import os
    from pathlib import Path

    lib = Path(__file__).with_name("liblocotest_ode_rng.so")
    if lib.exists() and not os.environ.get("LOCOTEST_NO_ODE_RNG"):
        try:
            ctypes.CDLL(str(lib), mode=os.RTLD_GLOBAL | os.RTLD_NOW)
        except OSError:
            pass


_load_ode_rng()


def _load_oidn() -> None:
    # the physx adapters link the sapien wheel's libsapien.so, whose renderer library asks for
    # libOpenImageDenoise.so.2 by a name the wheel does not ship (only the versioned file): loading that file
    # first lets the dynamic linker match it by its soname. Physics never calls it.
    import ctypes
    import importlib.util
    import os
    from pathlib import Path

    spec = importlib.util.find_spec("sapien")
    if spec is None or not spec.submodule_search_locations:
        return
    oidn = Path(list(spec.submodule_search_locations)[0]) / "oidn_library"
    for name in ("libOpenImageDenoise_core.so.2.0.1", "libOpenImageDenoise.so.2.0.1"):
        if (oidn / name).exists():
            try:
                ctypes.CDLL(str(oidn / name), mode=os.RTLD_LOCAL | os.RTLD_NOW)
            except OSError:
                pass


_load_oidn()

from ._core import SimulationDivergedError, WorldBusyError, build_info, engines_not_built
from . import _core
from .data import character_path, controller_path, characters, styles
from .world import Controller, Recording, World, step_worlds
from . import terrain
from .character_generator import make_character
from .recording import load_recording
from .registry import (PythonEngine, engine_info, engine_options, engines, load_engine_plugin, register_engine,
                       unregister_engine)
# the renderer and the exporters register themselves with the layers below them (Recording.video,
# World.to_mjcf); both import only numpy at the top
from . import export as _export, render as _render  # noqa: F401

__version__ = _core.build_info()["version"]


__all__ = [
    "World", "Controller", "Recording", "step_worlds", "SimulationDivergedError", "WorldBusyError", "engines",
    "engines_not_built", "build_info", "characters", "styles", "character_path", "controller_path",
    "make_character", "PythonEngine", "engine_info", "engine_options", "load_engine_plugin", "register_engine",
    "unregister_engine", "terrain", "load_recording",
]
