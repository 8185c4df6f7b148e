"""locotest: one walking controller, many physics engines.

The core (characters, engines, the controller, the stepping loop) is C++ in ``locotest._core``;
this package adds name resolution, recordings as numpy arrays and the analysis on top.
"""
from __future__ import annotations


def _preload_engine_libraries() -> None:
    # the shared libraries the built engines need loaded before locotest._core, as each engine's folder lists
    # them (cpp/locotest/engines/<name>/preload; the build writes them all into engine_preloads.txt). A line
    # reads "<package> <file in the package> <global|local> [unless <VARIABLE>]"; a package that is not
    # installed, a file that is missing or a library that does not load is passed over, as the engine then
    # does without it (or fails to load with the linker's own message).
    import ctypes
    import importlib.util
    import os
    from pathlib import Path

    listing = Path(__file__).with_name("engine_preloads.txt")
    if not listing.exists():
        return
    for line in listing.read_text().splitlines():
        words = line.split("#", 1)[0].split()
        if len(words) < 3:
            continue
        package, name, scope, *rest = words
        if rest[:1] == ["unless"] and len(rest) == 2 and os.environ.get(rest[1]):
            continue
        if package == "locotest":
            folder = Path(__file__).parent
        else:
            spec = importlib.util.find_spec(package)
            if spec is None or not spec.submodule_search_locations:
                continue
            folder = Path(list(spec.submodule_search_locations)[0])
        if (folder / name).exists():
            mode = os.RTLD_GLOBAL if scope == "global" else os.RTLD_LOCAL
            try:
                ctypes.CDLL(str(folder / name), mode=mode | os.RTLD_NOW)
            except OSError:
                pass


_preload_engine_libraries()

from ._core import SimulationDivergedError, WorldBusyError, build_info, engines_not_built
from . import _core
from .data import character_path, controller_path, characters, styles
from .world import Controller, Recording, World, step_worlds
from . import terrain
from .character_generator import make_character
from .recording import load_recording
from .registry import (PythonEngine, engine_info, engine_options, engines, load_engine_plugin, register_engine,
                       unregister_engine)
from . import drake_engine as _drake_engine


def _register_drake() -> None:
    """The drake engine, written in Python over pydrake, where pydrake is installed (it is imported only when a
    drake world is made)."""
    import importlib.util
    if importlib.util.find_spec("pydrake") is not None and "drake" not in _core.engines():
        _drake_engine.register_drake()


_register_drake()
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
