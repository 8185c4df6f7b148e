"""Recordings: ``Recording`` (a character's motion sampled while a World steps, or read back from a file),
``Recording.save`` and ``locotest.load_recording`` (docs/visualisation.md#recording-files).

The file is an NPZ (``numpy.savez_compressed``): one array per recorded field, under the
field's name, and ``meta`` a 0-d string array holding JSON (format name and version, engine, dt, rate,
names, the character model, the pushes, the terrain, the gravity). It loads with ``allow_pickle=False``.

This layer sits just above the core and below the World: it imports neither the World nor the renderer. A
video of a recording is made by the renderer the package registers at import (``register_video_renderer``).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .recording_file import FIELDS, FORMAT, OPTIONAL_FIELDS, VERSION, read_recording_file
from . import terrain as _terrain

# every engine's default gravity (the "gravity" option of the C++ engines' option tables, and of the Python
# engines'): vertical, m/s^2
DEFAULT_GRAVITY = -9.8

_render_video: Callable | None = None


def register_video_renderer(render_video: Callable) -> None:
    """Sets what ``Recording.video`` renders with: ``render_video(recordings, path, **kwargs)``
    (``locotest.render`` registers its own when the package is imported)."""
    global _render_video
    _render_video = render_video


def _video_renderer() -> Callable:
    if _render_video is None:
        raise RuntimeError("no video renderer is registered: import locotest (locotest.render registers it)")
    return _render_video


def _gravity(options: dict) -> list[float]:
    """The gravity vector (y up) of a world with these engine options (the default where it has none)."""
    g = options.get("gravity", DEFAULT_GRAVITY)
    return [0.0, float(g), 0.0]


class Recording:
    """A character's motion sampled at a fixed rate while the world steps.

    Every array is a fresh numpy copy of the frames recorded so far; while another thread steps the world,
    of the frames complete at that moment (every array cut to the same count), so a live plot can follow a run:
    ``time`` (frames,) s; ``com_world`` and ``com_root`` (frames, bodies, 3) m, every link's centre of mass
    in the world and in the character root frame (pelvis position, heading rotation); ``orientations``
    (frames, bodies, 4) wxyz; ``root_position`` (frames, 3); ``root_orientation`` (frames, 4);
    ``heading`` (frames,) rad; ``stance`` (frames,) 0 left / 1 right / -1 no controller; ``phase``
    (frames,); ``cycle`` (frames,) completed steps; ``grf`` (frames, 2, 3) N, ground force on the left
    and right foot (toes included) in the frame's physics step; ``grf_mean`` (frames, 2, 3) N, the same force
    averaged over the physics steps since the previous frame, the frame's own included (the first frame: its own
    step's; at ``hz = 1 / dt`` it is ``grf``, bit for bit; None for a file that does not hold it);
    ``joint_angles`` (frames, joints, 3) rad, as ``World.joint_angles``.

    Beside the frames it carries what a video, the viewer or an export needs: ``engine``, ``dt``, ``hz``,
    ``character_name``, ``model`` (the character as loaded: bodies with masses, inertias and shapes, joints),
    ``pushes``, ``terrain`` (a :class:`locotest.terrain.Terrain`; None for a file that did not keep it) and
    ``gravity`` (m/s^2, world frame, y up; None likewise). ``save(path)`` writes it to a file that
    ``locotest.load_recording`` reads back; in Jupyter it shows itself as a video.
    """

    _FIELDS = FIELDS
    _OPTIONAL_FIELDS = OPTIONAL_FIELDS

    def __init__(self, world: "World", core_id: int, character: int, hz: float):
        self._world = world
        # the core world the recording was made in: after World.reset() it is not the world's current one, and
        # the recording keeps reading (and stopping) its own
        self._core = world._core
        self._id = core_id
        self._frozen: dict[str, np.ndarray] | None = None
        self.character = character
        self.hz = hz
        self.engine = world.engine
        self.dt = world.dt
        self.body_names = world.body_names(character)
        self.joint_names = world.joint_names(character)
        self.height = world.character_height(character)
        self.character_name = world.character_name(character)
        # what a renderer or an exporter needs: the shapes, joints and masses as the world loaded them
        self.model = world._core.character_model(character)
        self.start_time = world.time
        # the ground it walked on and the gravity it fell under, as the world simulated them
        self.terrain = world.terrain
        self.terrain_adaptation = world.terrain_adaptation(character)
        self.gravity = _gravity(world.options)
        # how its controller's PD was integrated (docs/controller.md#pd-modes)
        self.pd = world.pd_mode(character)
        self._cache: dict[str, np.ndarray] | None = None
        self._cache_frames = -1

    @classmethod
    def _from_arrays(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> "Recording":
        """A recording that holds its frames itself (``locotest.load_recording``)."""
        rec = cls.__new__(cls)
        rec._world = None
        rec._frozen = {k: np.asarray(arrays[k]) for k in Recording._FIELDS + Recording._OPTIONAL_FIELDS
                       if k in arrays}
        for k in ("character", "hz", "engine", "dt", "body_names", "joint_names", "height", "character_name",
                  "model", "start_time"):
            setattr(rec, k, meta[k])
        rec._pushes = [dict(p) for p in meta["pushes"]]
        # optional: a file written before they were kept has neither (None: not known; drawn as flat ground)
        rec.terrain = None if meta.get("terrain") is None else _terrain.Terrain.from_dict(meta["terrain"])
        rec.terrain_adaptation = meta.get("terrain_adaptation")  # None: a file written before it was kept
        g = meta.get("gravity")  # checked by the reader: 3 finite numbers
        rec.gravity = None if g is None else [float(x) for x in g]
        rec.pd = meta.get("pd")  # None: a file written before the PD mode was kept
        rec._core, rec._id = None, -1
        rec._cache, rec._cache_frames = None, -1
        return rec

    def _arrays(self) -> dict[str, np.ndarray]:
        if self._frozen is not None:
            return self._frozen
        # frames only ever grow; reading them is safe while another thread steps the world (a snapshot)
        frames = self._core.recording_frames(self._id)
        if self._cache is None or self._cache_frames != frames:
            self._cache = self._core.recording_arrays(self._id)
            self._cache_frames = len(self._cache["time"])
        return self._cache

    def __getattr__(self, name: str) -> np.ndarray:
        if name in Recording._FIELDS:
            return self._arrays()[name]
        if name in Recording._OPTIONAL_FIELDS:
            return self._arrays().get(name)
        raise AttributeError(name)

    @property
    def pushes(self) -> list[dict[str, Any]]:
        """The pushes given to this character through ``World.push`` while it was recorded: dicts of
        ``body`` (name), ``force`` and ``torque`` (N, N m, world frame), ``start`` and ``duration`` (s)."""
        if self._world is None:
            return [dict(p) for p in self._pushes]
        return self._core.recording_pushes(self._id)

    def metadata(self) -> dict[str, Any]:
        """What the frames do not say: engine, dt, rate, names, the character model, the pushes, the terrain
        (``Terrain.to_dict``), the gravity vector (m/s^2, y up), the controller's terrain adaptation
        (``World.add_character(terrain_adaptation=...)``) and its PD mode (``pd``) (JSON-able; terrain, gravity,
        terrain adaptation and pd are None for a file that did not keep them)."""
        pushes = [{k: v for k, v in p.items() if k != "character"} for p in self.pushes]
        return dict(character=self.character, hz=float(self.hz), engine=self.engine, dt=float(self.dt),
                    body_names=list(self.body_names), joint_names=list(self.joint_names), height=float(self.height),
                    character_name=self.character_name, model=self.model, start_time=float(self.start_time),
                    pushes=pushes, terrain=None if self.terrain is None else self.terrain.to_dict(),
                    gravity=None if self.gravity is None else [float(g) for g in self.gravity],
                    terrain_adaptation=self.terrain_adaptation, pd=self.pd)

    def save(self, path) -> "Path":
        """Writes the frames and the metadata to an NPZ file (docs/visualisation.md#recording-files).

        Args:
            path: the file to write; ``.npz`` is appended when it has another suffix.

        Returns:
            The path written.
        """
        return save_recording(self, path)

    def video(self, path=None, **kwargs):
        """Renders this recording to a video (``locotest.render.render_video``; same keywords)."""
        return _video_renderer()([self], path, **kwargs)

    def _repr_mimebundle_(self, include=None, exclude=None):
        # Jupyter: the walk as an inline video, small enough to render in a few seconds
        video = _video_renderer()([self], None, width=320, height=240, fps=15)
        return {"text/html": video._repr_html_(), "text/plain": repr(self)}

    def __repr__(self) -> str:
        try:
            n = len(self)
            t = self.time[-1] if n else 0.0
        except RuntimeError:
            return f"Recording({self.character_name} on {self.engine}, of a world that has been reset)"
        return f"Recording({self.character_name} on {self.engine}, {n} frames at {self.hz:g} Hz, {t:.2f} s)"

    def stop(self) -> None:
        """Stops sampling; the frames so far stay readable. After ``World.reset()`` a recording made before it
        stops itself only (it was already done sampling: its world is gone)."""
        if self._frozen is None:
            self._core.stop_recording(self._id)

    def __len__(self) -> int:
        return len(self._arrays()["time"])

    def as_dict(self) -> dict[str, np.ndarray]:
        return dict(self._arrays())


def save_recording(rec, path) -> Path:
    """Writes a recording to ``path`` (``.npz``); returns the path written."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    if path.parent and not path.parent.is_dir():
        raise ValueError(f"path: folder {path.parent} does not exist")
    meta = dict(format=FORMAT, version=VERSION, **rec.metadata())
    arrays = {k: np.asarray(getattr(rec, k)) for k in Recording._FIELDS}
    # an optional field is written where the recording has it (one loaded from an older file may not)
    arrays.update({k: np.asarray(getattr(rec, k)) for k in Recording._OPTIONAL_FIELDS
                   if getattr(rec, k, None) is not None})
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)
    return path


def load_recording(path):
    """Reads a recording written by ``Recording.save``, checked as docs/visualisation.md#recording-files says.

    Returns:
        A ``locotest.Recording`` that holds its frames itself: every analysis, video, viewer and export
        takes it like a live one.

    Raises:
        FileNotFoundError: no such file.
        ValueError: naming the file and the field: the file is not a locotest recording, is of another format
            or version, is too large, or a field is missing, misshapen, of the wrong type or out of its range
            (the character model included, by the checks a character file gets).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no recording file {path}")
    arrays, meta = read_recording_file(path)
    return Recording._from_arrays(arrays, meta)
