"""What the renderer and the viewer share: colours, recordings resampled at common instants, and the
coordinate change from locotest's y-up world to the z-up one of MuJoCo's renderer."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

# one colour per recording, in order (RGB 0-1): distinct hues that survive shading and video compression
PALETTE = [
    (0.90, 0.35, 0.10),  # orange
    (0.15, 0.45, 0.90),  # blue
    (0.20, 0.70, 0.25),  # green
    (0.80, 0.20, 0.65),  # magenta
    (0.95, 0.80, 0.10),  # yellow
    (0.10, 0.75, 0.80),  # cyan
    (0.55, 0.35, 0.20),  # brown
    (0.45, 0.45, 0.50),  # grey
]

# locotest (x left, y up, z forward) -> MuJoCo's camera world (X forward, Y left, Z up): a proper rotation
Y_UP_TO_Z_UP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def colour(i: int) -> tuple[float, float, float]:
    """The colour of the i-th recording of a picture (RGB in 0..1)."""
    return PALETTE[i % len(PALETTE)]


def check_recordings(recordings) -> list:
    """One recording or a list of them, each a ``locotest.Recording`` with frames."""
    from .recording import Recording
    recs = [recordings] if isinstance(recordings, Recording) else list(recordings)
    if not recs:
        raise ValueError("recordings: got none; pass a Recording or a list of them")
    for i, r in enumerate(recs):
        if not isinstance(r, Recording):
            raise TypeError(f"recordings[{i}] is a {type(r).__name__}, expected a locotest.Recording")
        if len(r) == 0:
            raise ValueError(f"recordings[{i}] ({r.engine}) has no frames; step the world after World.record")
    return recs


def to_z_up(v: np.ndarray) -> np.ndarray:
    """Points (..., 3) from locotest's frame to the z-up frame."""
    return np.asarray(v) @ Y_UP_TO_Z_UP.T


def quat_to_z_up(q: np.ndarray) -> np.ndarray:
    """Orientations (..., 4) wxyz from locotest's frame to the z-up frame (the vector part turns)."""
    q = np.asarray(q)
    out = np.empty_like(q)
    out[..., 0] = q[..., 0]
    out[..., 1:] = q[..., 1:] @ Y_UP_TO_Z_UP.T
    return out


# the interval (s) before an instant whose mean ground force a frame draws, unless told otherwise: one frame at
# 30 Hz (a single physics step's force chatters from step to step: docs/engines.md#ground-forces-per-physics-step)
GRF_WINDOW = 1.0 / 30.0


@dataclass
class Frame:
    """A recording at one instant: body CM positions (bodies, 3), orientations (bodies, 4) wxyz, ground
    forces (2, 3) on the left and right foot, heading (rad), completed steps, and which pushes act."""

    time: float
    positions: np.ndarray
    orientations: np.ndarray
    grf: np.ndarray
    heading: float
    cycle: int
    pushes: list


class Sampler:
    """Poses of one recording at any instant of its span: positions interpolated linearly, orientations
    by normalised linear interpolation (sign-aligned), held at the ends.

    Ground forces are the mean over the ``grf_window`` (s) before the instant, the frame's interval, of the
    recording's ``grf_mean`` (each frame's holds the mean over the physics steps since the previous one): a
    recording at the window's rate draws the mean of each frame's steps, one made every step the mean of the steps
    in the window, and one sparser than the window the mean over the recorded interval that holds it. A recording
    without ``grf_mean`` (a file that does not hold it) draws its ``grf`` interpolated between frames, as a mean
    when it was made every step (then the two are the same). A force too large to integrate in floating point is
    NaN (drawn as no arrow)."""

    def __init__(self, rec, grf_window: float = GRF_WINDOW):
        if (isinstance(grf_window, bool) or not isinstance(grf_window, (int, float)) or not np.isfinite(grf_window)
                or not grf_window > 0):
            raise ValueError(f"grf_window must be a number of seconds > 0, got {grf_window!r}")
        self.rec = rec
        self.time = np.asarray(rec.time, float)
        self.com = np.asarray(rec.com_world, float)
        self.quat = np.asarray(rec.orientations, float)
        self.grf = np.asarray(rec.grf, float)
        self.grf_window = float(grf_window)
        mean = getattr(rec, "grf_mean", None)
        if mean is None and abs(float(getattr(rec, "hz", 0.0)) * float(getattr(rec, "dt", 0.0)) - 1.0) < 1e-9:
            mean = self.grf
        # the mean force as a step function of time: frame i's over (time[i-1], time[i]], the first frame's before
        # it, the last frame's after it; `_integral[i]` is its integral from time[0] to time[i]
        self.grf_mean = None if mean is None else np.asarray(mean, float)
        if self.grf_mean is not None:
            # (a file may hold forces near the float range: their integral overflows, and mean_grf answers NaN)
            with np.errstate(over="ignore", invalid="ignore"):
                steps = np.diff(self.time)[:, None, None] * self.grf_mean[1:]
                self._integral = np.concatenate([np.zeros((1, 2, 3)), np.cumsum(steps, axis=0)])
        self.cycle = np.asarray(rec.cycle)
        self.heading = np.unwrap(np.asarray(rec.heading, float))
        self.pushes = rec.pushes
        self.names = list(rec.body_names)

    def at(self, t: float) -> Frame:
        ts = self.time
        if t <= ts[0] or len(ts) == 1:
            i, a = 0, 0.0
        elif t >= ts[-1]:
            i, a = len(ts) - 2, 1.0
        else:
            i = int(np.searchsorted(ts, t, side="right")) - 1
            a = (t - ts[i]) / (ts[i + 1] - ts[i])
        j = min(i + 1, len(ts) - 1)
        pos = (1 - a) * self.com[i] + a * self.com[j]
        q0, q1 = self.quat[i], self.quat[j]
        sign = np.where(np.sum(q0 * q1, axis=1) < 0, -1.0, 1.0)[:, None]
        q = (1 - a) * q0 + a * sign * q1
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        grf = (1 - a) * self.grf[i] + a * self.grf[j] if self.grf_mean is None else self.mean_grf(t)
        cyc = int(self.cycle[i] if a < 1 else self.cycle[j])
        active = [p for p in self.pushes if p["start"] <= t < p["start"] + p["duration"]]
        heading = float((1 - a) * self.heading[i] + a * self.heading[j])
        return Frame(float(t), pos, q, grf, heading, cyc, active)

    def _grf_integral(self, t: float) -> np.ndarray:
        # the integral of the mean ground force (a step function of time) from time[0] to t, N s
        ts, m = self.time, self.grf_mean
        if t <= ts[0]:
            return m[0] * (t - ts[0])
        if t >= ts[-1]:
            return self._integral[-1] + m[-1] * (t - ts[-1])
        i = int(np.searchsorted(ts, t, side="left"))  # ts[i - 1] < t <= ts[i]
        return self._integral[i - 1] + m[i] * (t - ts[i - 1])

    def mean_grf(self, t: float) -> np.ndarray:
        """(2, 3) N: each foot's ground force averaged over the ``grf_window`` before t (needs ``grf_mean``)."""
        w = self.grf_window
        with np.errstate(over="ignore", invalid="ignore"):
            out = (self._grf_integral(t) - self._grf_integral(t - w)) / w
        out[~np.isfinite(out)] = np.nan
        return out


def instants(recordings: Sequence, fps: float, start: float | None, end: float | None) -> np.ndarray:
    """The common instants of a picture: from ``start`` (default the earliest first frame) to ``end``
    (default the latest last frame), ``fps`` a second."""
    if not (isinstance(fps, (int, float)) and np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a number > 0, got {fps!r}")
    t0 = min(float(r.time[0]) for r in recordings) if start is None else float(start)
    t1 = max(float(r.time[-1]) for r in recordings) if end is None else float(end)
    if not t1 >= t0:
        raise ValueError(f"end ({t1}) must not be before start ({t0})")
    n = max(1, int(np.floor((t1 - t0) * fps + 1e-9)) + (0 if end is not None else 1))
    return t0 + np.arange(n) / fps


# the terrain's colour in every picture (RGB 0-1): sandstone, apart from every recording's hue and the grey ground
TERRAIN_RGB = (0.76, 0.66, 0.50)


def terrain_of(rec):
    """The terrain a recording walked on (flat ground for a file that did not keep it)."""
    from .terrain import Terrain
    t = getattr(rec, "terrain", None)
    return Terrain() if t is None else t


def distinct_terrains(recordings: Sequence) -> list:
    """The recordings' terrains, each one once (recordings of one world share theirs), flat ground left out."""
    out, seen = [], []
    for r in recordings:
        t = terrain_of(r)
        key = t.to_dict()
        if (t.boxes or t.planes) and key not in seen:
            seen.append(key)
            out.append(t)
    return out


def ground_height(recordings: Sequence) -> float:
    """Where the ground plane of a picture of these recordings lies (the lowest of theirs), m."""
    return min(terrain_of(r).ground_height for r in recordings)


def quat_from_to(a, b) -> np.ndarray:
    """The shortest rotation (w, x, y, z) taking direction a onto direction b."""
    a = np.asarray(a, float) / np.linalg.norm(a)
    b = np.asarray(b, float) / np.linalg.norm(b)
    c = float(np.dot(a, b))
    if c < -1 + 1e-12:
        # opposite: half a turn about any axis normal to a
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return np.r_[0.0, axis / np.linalg.norm(axis)]
    q = np.r_[1.0 + c, np.cross(a, b)]
    return q / np.linalg.norm(q)
