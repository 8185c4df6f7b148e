"""The Python face of a simulation: ``World``, its characters, controllers and recordings."""
from __future__ import annotations

import json
import math
import numbers
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from . import _core
from . import terrain as _terrain
from .character_generator import GAIN_RULES, mass_ratio, scale_gains
from .data import character_path, controller_path
from .recording import Recording

DEFAULT_GAIN_RULE = "proportional"
#: the controller's PD modes (docs/controller.md#pd-modes); the first is the original's and the default
PD_MODES = ("explicit", "stable", "engine")

# World.add_character(terrain_adaptation=...): the controller's terrain adaptations by name
# (docs/controller.md#terrain), as the numbers of the core's TerrainAdaptation; "off" is the original controller
TERRAIN_ADAPTATIONS = {
    "off": dict(swing_from_ground=False, lean_per_slope=0.0, slope_force=0.0, toe_margin=0.1, slope_base=0.1),
    "swing": dict(swing_from_ground=True, lean_per_slope=0.0, slope_force=0.0, toe_margin=0.1, slope_base=0.1),
    "full": dict(swing_from_ground=True, lean_per_slope=0.5, slope_force=1.0, toe_margin=0.1, slope_base=0.1),
}

# what World.to_mjcf writes with: locotest.export registers its model_to_mjcf when the package is imported (the
# World sits below the exporters and never imports them)
_mjcf_writer = None


def register_mjcf_writer(model_to_mjcf) -> None:
    """Sets what ``World.to_mjcf`` writes with: ``model_to_mjcf(model, path, up=..., limits=..., dt=...,
    options=...)``."""
    global _mjcf_writer
    _mjcf_writer = model_to_mjcf


def _gain_factor(character_file: str, gain_scale: float | str | None) -> float | None:
    """The factor a style's gains are rescaled by for this character, None to leave them as written (see
    ``World.add_character``)."""
    if gain_scale is None:
        return None
    if gain_scale == "auto":
        spec = json.loads(Path(character_file).read_text())
        return mass_ratio(spec) if "generator" in spec else None
    return float(gain_scale)


class Controller:
    """The walking controller of one character: style parameters (read/write) and FSM state (read-only)."""

    def __init__(self, world: "World", character: int):
        self._world = world
        self._character = character

    def _c(self):
        return self._world._core.controller(self._character)

    def __getattr__(self, name: str):
        return getattr(self._c(), name)

    def __setattr__(self, name: str, value):
        if name.startswith("_"):
            object.__setattr__(self, name, value)
        else:
            setattr(self._c(), name, value)

    def __repr__(self) -> str:
        c = self._c()
        return (f"Controller(speed={c.speed}, cycle_duration={c.cycle_duration}, step_width={c.step_width}, "
                f"heading={c.heading}, stance={c.stance!r}, phase={c.phase:.3f}, cycle={c.cycle})")


@dataclass
class RunResult:
    """What a run did: simulated seconds, physics steps of dt, and which characters fell (and when).

    Gait steps (stance phases) are the controller's count: ``World.controller(c).cycle``."""

    seconds: float
    physics_steps: int
    fell: dict[int, float] = field(default_factory=dict)

    @property
    def any_fell(self) -> bool:
        return bool(self.fell)

    @property
    def steps(self) -> int:
        """Deprecated name of ``physics_steps``."""
        warnings.warn("RunResult.steps is renamed physics_steps (gait steps are controller(c).cycle)",
                      DeprecationWarning, stacklevel=2)
        return self.physics_steps


# the core World's settings that a user may change, kept across a reset
_SETTINGS = ("max_speed", "fall_height")


def _check_adaptation(name, controller) -> None:
    if not isinstance(name, str) or name not in TERRAIN_ADAPTATIONS:
        raise ValueError(f"unknown terrain_adaptation {name!r}; expected one of: {', '.join(TERRAIN_ADAPTATIONS)}")
    if name != "off" and controller is None:
        raise ValueError(f"terrain_adaptation={name!r} needs a controller (a walking style); a ragdoll takes only 'off'")


def _check_int(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{what} must be an integer, got {type(value).__name__}")
    return int(value)


class World:
    """One physics engine with its characters.

    Args:
        engine: an engine name from ``locotest.engines()``, e.g. ``"ode"`` or ``"ode-quick"``.
        dt: the fixed time step in seconds (the original's is 0.0005).
        threads: threads that step the characters, each in an engine world of its own (default: every
            core); the trajectories are bit-identical whatever the count.
        shared_world: put every character in one engine world (one solver call per step, no threads); the
            characters collide with each other there (on every built-in engine; an engine registered at run
            time decides for itself), never a character with itself.
        terrain: ground that is not flat: a piece of :mod:`locotest.terrain` (``slope``, ``staircase``,
            ``box``, ``plane``) or a list of them; default: the flat ground plane only.
        **options: the engine's own settings (``World(...).options`` lists them with their defaults).

    Raises:
        ValueError: an unknown engine (the message lists the available ones), a bad dt, an unknown option or
            one out of its range, threads outside 0..256, terrain the engine cannot build.

    Threads: a World is used by one thread at a time. While ``step`` or ``run`` is under way (they release the
    GIL), a call on the same World from another thread raises :class:`locotest.WorldBusyError`, a
    ``RuntimeError`` ("World is busy stepping ..."), and changes nothing; reading a :class:`Recording` is safe
    from any thread at any time (a snapshot of the frames so far) and never makes the stepping call fail. Give each thread a World of its own, or step many at once with
    :func:`step_worlds`.
    """

    def __init__(self, engine: str = "ode", dt: float = 0.0005, threads: int | None = None,
                 shared_world: bool = False, terrain: Any = None, **options: Any):
        if not isinstance(engine, str):
            raise TypeError(f"engine must be a string, got {type(engine).__name__}")
        if isinstance(dt, bool) or not isinstance(dt, numbers.Real):
            raise TypeError(f"dt must be a number of seconds, got {type(dt).__name__}")
        self._engine = engine
        self._dt = float(dt)
        self._options = dict(options)
        # its range is checked once, by the core ("threads must be in [0, 256] (0 = every core), got ...")
        self._threads = 0 if threads is None else _check_int(threads, "threads")
        self._shared = bool(shared_world)
        self._terrain = _terrain.Terrain()
        self._adaptations: dict[int, str] = {}  # per character, add_character's terrain_adaptation
        self._core = _core.World(self._engine, self._dt, self._options, self._threads, self._shared)
        if terrain is not None:
            self.add_terrain(terrain)

    # -- terrain ---------------------------------------------------------------------------------------
    def add_terrain(self, *pieces: Any) -> None:
        """Adds terrain pieces (:mod:`locotest.terrain`: ``slope``, ``staircase``, ``box``, ``plane``, or lists
        of them) to the flat ground, before the first character.

        Raises:
            ValueError: a character has been added already, or the engine cannot build terrain.
            TypeError: something that is not a terrain piece.
        """
        # the core refuses terrain once a character exists ("terrain must be added before the first character")
        added = [p for item in pieces for p in _terrain.as_terrain(item).pieces]
        merged = _terrain.Terrain(self._terrain.pieces + added)
        self._core.set_terrain(*merged.core_args())
        self._terrain = merged

    @property
    def terrain(self) -> "_terrain.Terrain":
        """The terrain pieces of this world (empty: the flat ground)."""
        return _terrain.Terrain(list(self._terrain.pieces))

    def terrain_height(self, x: float, z: float) -> float:
        """The top of the terrain (the ground plane included) at (x, z), m."""
        return self._core.terrain_height(float(x), float(z))

    # -- properties ----------------------------------------------------------------------------------
    @property
    def engine(self) -> str:
        return self._core.engine

    @property
    def dt(self) -> float:
        return self._core.dt

    @property
    def time(self) -> float:
        """Simulated seconds since the start (or the last reset)."""
        return self._core.time

    @property
    def steps_taken(self) -> int:
        """Physics steps of dt taken since the start (or the last reset); gait steps are
        ``controller(c).cycle``."""
        return self._core.steps_taken

    @property
    def options(self) -> dict[str, Any]:
        """Every engine option in force, defaults included."""
        return dict(self._core.options)

    @property
    def engine_info(self) -> dict[str, str]:
        return dict(self._core.engine_info)

    @property
    def joint_drive(self) -> str:
        """What the engine's own implicit joint drive is, as ``hold_pose(..., pd="engine")`` uses it, or ``""``
        when it has none (docs/engines.md, "Implicit joint drives")."""
        return self._core.joint_drive

    @property
    def n_characters(self) -> int:
        return self._core.n_characters

    # -- building --------------------------------------------------------------------------------------
    def add_character(self, name: str = "instant", position: Sequence[float] | None = None, heading: float = 0.0,
                      controller: str | None = None, start: str = "default",
                      offset: Sequence[float] | None = None, gain_scale: float | str | None = "auto",
                      gain_rule: str = DEFAULT_GAIN_RULE,
                      terrain_adaptation: str = "off", pd: str = "explicit") -> int:
        """Adds a character and returns its handle.

        Args:
            name: a shipped character (``"instant"``, ``"bipv3"``) or a path to a character file.
            position: where the root's centre of mass goes (m, world); default: the reference pose's own
                place, standing on the ground (bipv3: its recorded walking state; instant: its construction pose).
            heading: rotation about +y (rad); 0 faces +z.
            controller: a walking style (``"normal"``, ...) or a path to a controller file; None for a ragdoll.
            start: ``"default"`` (the character file's start state if it has one) or ``"identity"`` (the
                identity pose, every orientation identity, at rest).
            offset: a translation (m) of the whole start pose, e.g. to place many characters apart.
            gain_scale: rescales the style's PD gains for a character of another mass, as the original editor
                does when it rebuilds its character under a controller: ``"auto"`` uses the mass ratio of a
                generated character (``locotest.make_character``) to ``instant``, on which the styles were
                authored, and leaves every other character's gains as written; a number is the factor
                itself; ``None`` leaves the gains as written.
            gain_rule: how the factor applies (``locotest.character_generator.scale_gains``):
                ``"proportional"`` (kp and kd times the factor) or ``"editor"`` (kp times the factor,
                kd = 2 sqrt(kp)); the root and toe joints are left as written either way.
            terrain_adaptation: what the controller does about terrain beyond the original's unplanned-for
                height (docs/controller.md#terrain): ``"off"`` (the original controller), ``"swing"``
                (swing-foot heights from the ground the foot starts from, passes over and lands on) or ``"full"``
                (``"swing"``, and torso lean and a virtual-force term on slopes). None of it runs on flat
                ground; a recording keeps the setting (``Recording.terrain_adaptation``).
            pd: how the controller's joint PD is integrated (docs/controller.md#pd-modes): ``"explicit"``
                (the original's torques, the default, bit for bit the original's walk), ``"stable"`` (stable PD
                in the controller: the PD at the next state, the same on every engine; it walks at game rates)
                or ``"engine"`` (each joint's PD handed to the engine's own implicit drive,
                ``World.joint_drive`` says which; an engine without one refuses).

        Raises:
            ValueError: unknown character or style, a malformed file (the message names file and field), a
                gain_scale that is not "auto", None or a positive number, an unknown gain_rule or
                terrain_adaptation (or one other than "off" without a controller), an unknown pd mode, or
                pd="engine" on an engine without an implicit joint drive.
        """
        _check_adaptation(terrain_adaptation, controller)
        if pd not in PD_MODES:
            raise ValueError(f"unknown pd mode {pd!r}; expected one of: {', '.join(PD_MODES)}")
        if start not in ("default", "identity"):
            raise ValueError(f"start must be 'default' or 'identity', got {start!r}")
        if not (gain_scale is None or gain_scale == "auto" or (
                isinstance(gain_scale, numbers.Real) and not isinstance(gain_scale, bool)
                and math.isfinite(gain_scale) and gain_scale > 0)):
            raise ValueError(f"gain_scale must be 'auto', None or a positive number, got {gain_scale!r}")
        if gain_rule not in GAIN_RULES:
            raise ValueError(f"unknown gain_rule {gain_rule!r}; expected one of: {', '.join(GAIN_RULES)}")
        position = None if position is None else [float(v) for v in position]
        offset = None if offset is None else [float(v) for v in offset]
        path = character_path(name)
        ctl_path = controller_path(controller) if controller is not None else None
        if pd == "engine" and not self._core.joint_drive:
            raise ValueError(f"pd='engine': engine {self.engine!r} has no implicit joint drive (docs/engines.md); "
                             "use pd='stable' or 'explicit'")
        h = self._core.add_character(path, position, float(heading), start == "default", offset)
        if pd != "explicit":
            self._core.set_pd_mode(h, pd)
        if ctl_path is not None:
            factor = _gain_factor(path, gain_scale)
            # the proportional rule at 1 is the style itself (the editor's rule resets kd even then)
            if factor is None or (factor == 1.0 and gain_rule == "proportional"):
                self._core.set_controller(h, ctl_path)
            else:
                spec = scale_gains(json.loads(Path(ctl_path).read_text()), factor, gain_rule)
                self._core.set_controller_text(h, json.dumps(spec), f"{ctl_path} (gains scaled by {factor:g}, "
                                                                    f"{gain_rule} rule)")
        self._set_adaptation(h, terrain_adaptation)
        return h

    def _set_adaptation(self, character: int, name: str) -> None:
        if name != "off":
            self._core.controller(character)._set_terrain_adaptation(**TERRAIN_ADAPTATIONS[name])
        self._adaptations[character] = name

    def terrain_adaptation(self, character: int) -> str:
        """The terrain adaptation the character's controller was given (``add_character``): ``"off"``,
        ``"swing"`` or ``"full"``; ``"off"`` for a character without a controller."""
        return self._adaptations.get(_check_int(character, "character"), "off")

    def reset(self) -> None:
        """Back to time 0, in the core: fresh engine worlds with the same characters, start poses and
        controllers (those they were last given). Pushes, fixed roots, held poses and constant torques end.

        Recordings taken before the reset stay readable and keep the frames they had; they belong to the
        world before the reset and are written no more, so stopping one does not touch a recording of the new
        world. Controllers taken before are stale (take them anew). The world's settings (``max_speed``,
        ``fall_height``), its terrain and the characters' terrain adaptations are kept."""
        self._core.reset()
        for c, name in self._adaptations.items():
            self._set_adaptation(c, name)

    @property
    def pushes(self) -> list[dict[str, Any]]:
        """The pushes given since the start or the last reset, in order: dicts of ``character``, ``body``
        (name), ``force`` and ``torque`` (N, N m, world frame), ``start`` and ``duration`` (s)."""
        return self._core.pushes()

    def pd_mode(self, character: int) -> str:
        """The PD mode of a character's controller (``add_character``'s ``pd``)."""
        return self._core.pd_mode(_check_int(character, "character"))

    def controller(self, character: int) -> Controller:
        """The walking controller of a character (ValueError if it has none)."""
        if self._core.controller(_check_int(character, "character")) is None:
            raise ValueError(f"character {character} has no controller")
        return Controller(self, character)

    # -- stepping ----------------------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advances n steps of dt in C++ (the GIL is released; Ctrl-C is honoured every 2000 steps).

        Characters in engine worlds of their own take their steps a block at a time (up to 2000 in a row
        each, on the thread pool); the result is bit-identical to stepping them together step by step.

        Raises:
            ValueError: n < 0 or n > 1e12.
            SimulationDivergedError: a state became non-finite or a body exceeded ``max_speed`` (an engine's
                own internal failure, such as ODE's, included); the world is unusable afterwards.
            WorldBusyError: another thread is using this World.
            KeyboardInterrupt: Ctrl-C, checked every 2000 steps or about every 0.1 s where steps are slow
                (but not under 16 steps in a crowd of characters in worlds of their own).
        """
        self._core.step(_check_int(n, "n"))

    def run(self, seconds: float, stop_on_fall: bool = False, progress: bool = False) -> RunResult:
        """Runs for ``seconds`` of simulated time; says which characters fell.

        Args:
            seconds: simulated duration.
            stop_on_fall: stop at the step where any character falls.
            progress: show a tqdm bar (one tick per simulated second).
        """
        if isinstance(seconds, bool) or not isinstance(seconds, numbers.Real) or not math.isfinite(seconds) \
                or seconds < 0:
            raise ValueError(f"seconds must be a finite number >= 0, got {seconds!r}")
        t0 = self.time
        steps = 0
        if progress:
            from tqdm.auto import tqdm
            whole = int(seconds)
            with tqdm(total=whole + (1 if seconds > whole else 0), unit="s", desc=f"{self.engine} run") as bar:
                remaining = float(seconds)
                while remaining > 1e-12:
                    chunk = min(1.0, remaining)
                    steps += self._core.run(chunk, stop_on_fall)
                    remaining -= chunk
                    bar.update(1)
                    if stop_on_fall and any(self.fallen(c) for c in range(self.n_characters)):
                        break
        else:
            steps = self._core.run(float(seconds), stop_on_fall)
        fell = {c: self.fall_time(c) for c in range(self.n_characters) if self.fallen(c)}
        return RunResult(seconds=self.time - t0, physics_steps=steps, fell=fell)

    # -- perturbations and recording ------------------------------------------------------------------
    def push(self, character: int, body: str | int = "torso", force: Sequence[float] = (0, 0, 0),
             duration: float = 0.2, torque: Sequence[float] = (0, 0, 0)) -> None:
        """A constant force (N, world frame) at a body's centre of mass, from now for ``duration`` seconds.

        Force and torque components are finite and at most 1e9 in magnitude, ``duration`` in (0, 1e12 dt]; a
        character has at most 64 pushes under way. Raises ValueError otherwise, IndexError for a body index
        outside the character's bodies (the message gives the range)."""
        index = self._body_index(character, body)
        # the core logs it for the world and for the character's recordings (a video draws it as an arrow)
        self._core.push(character, index, [float(v) for v in force], [float(v) for v in torque], float(duration))

    def record(self, character: int, hz: float = 30.0) -> Recording:
        """Starts recording a character at ``hz`` frames per second (the first frame is now); ``hz`` is in
        (0, 1/dt]: at most one frame a step."""
        rid = self._core.record(_check_int(character, "character"), float(hz))
        return Recording(self, rid, character, float(hz))

    def to_mjcf(self, character: int, path=None, up: str = "z") -> str:
        """The character as MJCF that MuJoCo loads: bodies, inertias, shapes, joints with limits, the ground,
        and this World's time step and gravity with the ``mujoco`` engine's solver and contact rules (on a
        ``mujoco`` World all of its options; on another engine its ``gravity`` and ``friction``, the rest the
        ``mujoco`` defaults).

        Args:
            character: the character's handle.
            path: also write the XML to this file.
            up: ``"z"`` (MuJoCo's convention, for its viewer) or ``"y"`` (locotest's own world frame).

        Returns:
            The XML text.
        """
        if _mjcf_writer is None:
            raise RuntimeError("no MJCF writer is registered: import locotest (locotest.export registers it)")
        c = _check_int(character, "character")
        options = self.options
        if self.engine != "mujoco":
            # the settings every built-in engine shares, with the same meaning
            options = {k: options[k] for k in ("gravity", "friction") if k in options}
        return _mjcf_writer(self._core.character_model(c), path, up=up, limits=self.joint_limits(c), dt=self.dt,
                            options=options)

    def fallen(self, character: int) -> bool:
        """Whether the character has fallen: its root CM went below ``fall_height`` (0.35 m) above the
        terrain under it (the ground, on flat ground) or a body other than the feet and toes touched the
        ground or the terrain (the criterion of the original's measurements)."""
        return self._core.fallen(character)

    def fall_time(self, character: int) -> float | None:
        """Simulated time of the fall, or None if the character has not fallen."""
        t = self._core.fall_time(character)
        return None if t < 0 else t

    # -- state access ----------------------------------------------------------------------------------
    def _body_index(self, character: int, body: str | int) -> int:
        names = self.body_names(character)
        if isinstance(body, str):
            if body not in names:
                raise ValueError(f"unknown body '{body}'; this character has: {', '.join(names)}")
            return names.index(body)
        return _check_int(body, "body")

    def root_body(self, character: int) -> int:
        """Index of the character's root body (the one no joint has as its child) in its body arrays.

        The root is the body the file names as ``root``; it is not necessarily the first one listed."""
        children = {child for _, child in self._core.joint_parents_children(_check_int(character, "character"))}
        return next(b for b in range(len(self.body_names(character))) if b not in children)

    def __getattr__(self, name: str):
        # state accessors and settings of the core (body_positions, joint_angles, max_speed, ...)
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self._core, name)

    def __setattr__(self, name: str, value):
        if name in _SETTINGS:
            setattr(self._core, name, value)
        else:
            object.__setattr__(self, name, value)

    @property
    def threads(self) -> int:
        return self._core.threads

    def __repr__(self) -> str:
        return f"World(engine={self.engine!r}, dt={self.dt}, characters={self.n_characters}, time={self.time:.4f})"


def step_worlds(worlds: Sequence[World], n: int, threads: int | None = None) -> None:
    """Steps independent worlds n steps each, in C++ on up to ``threads`` threads (default every core).

    Each world ends exactly as if it had been stepped alone. Every world is held for the call: one given twice
    is a ``ValueError``, one another thread is using a :class:`locotest.WorldBusyError` (before any steps).
    Ctrl-C is honoured every 2000 steps, every world left at a completed step."""
    _core.step_worlds([w._core for w in worlds], _check_int(n, "n"), 0 if threads is None else _check_int(threads, "threads"))
