"""Engines by name: the built-in adapters, C++ plugins and engines written in Python.

A Python engine is any object with the methods of :class:`PythonEngine`; register a factory that makes one
from the options, and every World, experiment and conformance test can use it by name::

    locotest.register_engine("my-engine", MyEngine, options=[
        {"name": "iterations", "type": "integer", "default": 50, "min": 1, "max": 10000, "doc": "solver sweeps"},
    ])
    w = locotest.World("my-engine", iterations=80)

docs/engines.md ("Adding an engine") describes both ways, in Python and as a C++ plugin.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from . import _core


class PythonEngine:
    """The interface an engine written in Python implements (subclassing is optional: any object with these
    methods will do). One instance is one engine world; a World makes one per character unless the world is
    shared. Calls come from C++ with the GIL taken; worlds of a Python engine step one at a time.

    Conventions, as for every engine: SI units, y up, gravity along -y; a body's state is its centre of mass
    and orientation (body to world) in the world frame. A state row has 13 numbers: position (3),
    quaternion w, x, y, z (4), linear velocity (3), angular velocity (3).
    """

    def add_character(self, model: dict, pose: np.ndarray) -> int:
        """Builds a character (``model``: the dict of ``locotest.character_model``; ``pose``: (n_bodies, 13))
        and returns its id, 0, 1, ... in order of addition."""
        raise NotImplementedError

    def fix_root(self, character: int, fixed: bool) -> None:
        """Holds the character's root body (``model["root"]``) fixed in the world, or frees it."""
        raise NotImplementedError

    def set_bodies(self, character: int, states: np.ndarray) -> None:
        """Moves every body to the (n_bodies, 13) states."""
        raise NotImplementedError

    def read_bodies(self, character: int, out: np.ndarray) -> None:
        """Fills ``out`` (n_bodies, 13), in place, with the bodies' states."""
        raise NotImplementedError

    def add_joint_torques(self, character: int, torques: np.ndarray) -> None:
        """Joint torques (n_joints, 3), world frame, for the next step only: +tau on the joint's parent body,
        -tau on its child."""
        raise NotImplementedError

    def add_body_wrench(self, character: int, body: int, force: Sequence[float], torque: Sequence[float]) -> None:
        """A force at the body's centre of mass and a torque, world frame, for the next step only."""
        raise NotImplementedError

    def step(self, dt: float) -> None:
        """Advances one step of ``dt`` seconds."""
        raise NotImplementedError

    def contacts(self, character: int) -> np.ndarray:
        """The last step's contacts of the character with the ground or the terrain, (k, 7): body index, point
        (3) and the force the ground applied to the body (3), world frame."""
        raise NotImplementedError

    # optional: set_terrain(terrain: dict) -> None: static terrain beside the ground plane, called once before
    # the first character and only for terrain that is not flat. terrain = {"ground_height": float, "boxes":
    # [{"center": (3,), "orientation": (w, x, y, z), "size": (3,) full lengths}], "planes": [{"normal": (3,)
    # unit, "point": (3,)}]} (a plane is the half-space below it). Every piece gets the ground's surface
    # (model["ground"] of the first character), the ground plane moves to y = ground_height, and contacts with
    # any piece are reported by contacts() as ground contacts. An engine without it refuses terrain (ValueError).
    # optional: set_joint_drives(character, drives: (n_joints, 17)) -> None: the engine's own implicit joint PD
    # for the next step only (pd="engine"; Engine::set_joint_drives in cpp/locotest/engine/engine.h gives the
    # law). A row: active (1 or 0), target child-in-parent rotation w, x, y, z, target velocity (3), kp (3),
    # kd (3), torque limit (3), child frame; joint_drive() -> str says what the drive is. An engine without
    # set_joint_drives refuses pd="engine" (ValueError).
    # optional: mass_properties(character) -> ((n,), (n, 3)); degrees_of_freedom(character) -> int;
    # options() -> dict of the options in force


def engines() -> list[str]:
    """Engine names this build can create, e.g. ``['ode', 'ode-quick']`` (the built-in ones and any registered)."""
    return list(_core.engines())


def register_engine(name: str, factory: Callable[[dict], Any], *, options: Sequence[dict] = (),
                    library: str = "", solver: str = "", replace: bool = False) -> None:
    """Registers an engine written in Python.

    Args:
        name: the engine's name, as ``World(engine=name)`` takes it.
        factory: called with the options in force (a dict: every declared option, defaults included) and
            returns a :class:`PythonEngine`-like object; called once per engine world.
        options: declarations, each a dict with ``name``, ``type`` ('number', 'integer', 'flag' or 'word'),
            ``default`` and optionally ``min``, ``max``, ``min_open``, ``max_open``, ``choices`` (words) and
            ``doc``; values given to ``World`` are checked against them as for a C++ engine.
        library: the library and version it runs on, e.g. ``"mujoco 4.1.0 (Python)"``.
        solver: a few words on its solver.
        replace: replace an engine registered earlier at run time under this name.

    Raises:
        ValueError: a bad name or declaration, or the name is taken.
    """
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"an engine needs a non-empty name, got {name!r}")
    _core.register_python_engine(name, factory, [dict(o) for o in options], library, solver, replace)


def unregister_engine(name: str) -> bool:
    """Removes an engine registered at run time (Worlds already made keep working); returns whether one was."""
    return _core.unregister_engine(name)


def load_engine_plugin(path: str | os.PathLike) -> list[str]:
    """Loads a C++ engine plugin (a shared library exporting ``locotest_engine_plugin_register``) and returns
    the names of the engines it registered.

    Raises:
        ValueError: the file cannot be loaded, is not a plugin, or was built for another plugin ABI.
    """
    return list(_core.load_engine_plugin(os.fspath(path)))


def engine_options(engine: str) -> list[dict]:
    """The options an engine declares: name, type, default, min, max, choices, accepts and doc."""
    return list(_core.engine_options(engine))


def engine_info(engine: str) -> dict:
    """Library and version, solver, origin ('built in', 'plugin <path>', 'python') and run-time details."""
    return dict(_core.engine_info(engine))


def example_plugin_path() -> Path | None:
    """The example C++ plugin built with the package (the ODE adapter registered as 'ode-plugin'), if any."""
    p = Path(__file__).with_name("plugins") / "liblocotest_example_plugin.so"
    return p if p.exists() else None
