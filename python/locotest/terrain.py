"""Ground that is not flat: slopes, a staircase, boxes, inclined planes, rough ground, a single step and stepping
stones, on every engine.

Each function returns a :class:`TerrainPiece`; give one or a list to ``World(..., terrain=...)`` or to
``World.add_terrain`` before the first character::

    from locotest import terrain
    w = locotest.World("ode", terrain=terrain.staircase(steps=4, rise=0.1, run=0.3, distance=3.0))
    c = w.add_character("instant", controller="normal")

Every piece is static geometry with the ground's surface (the friction, restitution and contact softness of
the character file's ``ground``). Contacts with it are ground contacts: the controller reads them the same
way, and a body other than the feet and toes touching any piece is a fall. The fall height counts from the
terrain under the root. Distances are along the heading: heading 0 faces +z, the way a character at heading 0
walks; a piece's ``distance`` is where it begins, measured from the origin (the character's start).
docs/simulation.md ("Terrain") has the details.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

MAX_SLOPE_DEG = 60.0
# the pieces' kinds (TerrainPiece.kind)
KINDS = ("slope", "staircase", "box", "plane", "rough", "single_step", "stepping_stones", "flat")
_RAMP_THICKNESS = 1.0   # m, perpendicular to a ramp's top face
_BEHIND = 10.0          # m of plateau behind the start of a slope down
_BELOW = 1.0            # m a plateau or a step reaches below the lowest ground it meets


@dataclass(frozen=True)
class TerrainPiece:
    """Static geometry in the engine's primitives.

    Attributes:
        kind: one of :data:`KINDS`: 'slope', 'staircase', 'box', 'plane', 'rough', 'single_step',
            'stepping_stones' or 'flat'.
        params: the arguments it was made from.
        boxes: each (center (3,), orientation (w, x, y, z), size (3,) full lengths), world frame, m.
        planes: each (normal (3,) unit, point (3,)); the half-space below the plane is solid.
        ground_height: where the ground plane lies (m); below 0 for a slope down.
    """

    kind: str
    params: dict
    boxes: tuple = ()
    planes: tuple = ()
    ground_height: float = 0.0

    def height_at(self, x: float, z: float) -> float:
        """The top of this piece and the ground at (x, z), m."""
        return Terrain([self]).height_at(x, z)


@dataclass
class Terrain:
    """Several pieces together, as a World holds them (the lowest ground height of any piece wins)."""

    pieces: list = field(default_factory=list)

    @property
    def ground_height(self) -> float:
        return min([0.0] + [p.ground_height for p in self.pieces])

    @property
    def boxes(self) -> list:
        return [b for p in self.pieces for b in p.boxes]

    @property
    def planes(self) -> list:
        return [q for p in self.pieces for q in p.planes]

    def core_args(self) -> tuple:
        """(ground_height, boxes, planes) as _core.World.set_terrain takes them."""
        return (self.ground_height, [[list(c), list(q), list(s)] for c, q, s in self.boxes],
                [[list(n), list(p)] for n, p in self.planes])

    def height_at(self, x: float, z: float) -> float:
        from . import _core
        return _core.terrain_height(*self.core_args(), float(x), float(z))

    def __bool__(self) -> bool:
        return bool(self.boxes or self.planes or self.ground_height != 0.0)

    def to_dict(self) -> dict:
        """A JSON-able description of the pieces (what a recording file keeps; :meth:`from_dict` reads it)."""
        return dict(pieces=[_piece_dict(p) for p in self.pieces])

    @classmethod
    def from_dict(cls, data, where: str = "terrain") -> "Terrain":
        """The terrain :meth:`to_dict` described: each piece's boxes and planes as they were, not rebuilt from
        its params.

        Raises:
            ValueError: a field is missing or malformed (the message names it, after `where`).
        """
        if not isinstance(data, dict) or not isinstance(data.get("pieces"), list):
            raise ValueError(f"{where}: expected an object with a list 'pieces', got {_short(data)}")
        return cls([_piece_from(d, f"{where}.pieces[{i}]") for i, d in enumerate(data["pieces"])])


def _floats(values) -> list:
    return [float(x) for x in values]


def _piece_dict(p: TerrainPiece) -> dict:
    params = {k: (_floats(v) if isinstance(v, (list, tuple, np.ndarray)) else
                  v if isinstance(v, (bool, int, str)) or v is None else float(v)) for k, v in p.params.items()}
    return dict(kind=p.kind, params=params, ground_height=float(p.ground_height),
                boxes=[dict(center=_floats(c), orientation=_floats(q), size=_floats(s)) for c, q, s in p.boxes],
                planes=[dict(normal=_floats(n), point=_floats(q)) for n, q in p.planes])


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _numbers(d: dict, key: str, n: int, where: str) -> tuple:
    v = d.get(key) if isinstance(d, dict) else None
    if (not isinstance(v, list) or len(v) != n
            or not all(isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(x) for x in v)):
        raise ValueError(f"{where}.{key}: expected {n} finite numbers, got {_short(v)}")
    return tuple(float(x) for x in v)


def _piece_from(d, where: str) -> TerrainPiece:
    if not isinstance(d, dict):
        raise ValueError(f"{where}: expected an object, got {_short(d)}")
    kind, params, gh = d.get("kind"), d.get("params", {}), d.get("ground_height", 0.0)
    if kind not in KINDS:
        raise ValueError(f"{where}.kind: expected {', '.join(KINDS[:-1])} or {KINDS[-1]}, got {_short(kind)}")
    if not isinstance(params, dict):
        raise ValueError(f"{where}.params: expected an object, got {_short(params)}")
    if isinstance(gh, bool) or not isinstance(gh, numbers.Real) or not math.isfinite(gh):
        raise ValueError(f"{where}.ground_height: expected a finite number, got {_short(gh)}")
    boxes, planes = d.get("boxes", []), d.get("planes", [])
    for key, v in (("boxes", boxes), ("planes", planes)):
        if not isinstance(v, list):
            raise ValueError(f"{where}.{key}: expected a list, got {_short(v)}")
    out_boxes = []
    for i, b in enumerate(boxes):
        w = f"{where}.boxes[{i}]"
        c, q, s = _numbers(b, "center", 3, w), _numbers(b, "orientation", 4, w), _numbers(b, "size", 3, w)
        if min(s) <= 0:
            raise ValueError(f"{w}.size: every full length must be > 0, got {list(s)}")
        if abs(math.sqrt(sum(x * x for x in q)) - 1.0) > 1e-6:
            raise ValueError(f"{w}.orientation: expected a unit quaternion (w, x, y, z), got {list(q)}")
        out_boxes.append((c, q, s))
    out_planes = []
    for i, p in enumerate(planes):
        w = f"{where}.planes[{i}]"
        n, at = _numbers(p, "normal", 3, w), _numbers(p, "point", 3, w)
        if abs(math.sqrt(sum(x * x for x in n)) - 1.0) > 1e-6:
            raise ValueError(f"{w}.normal: expected a unit vector, got {list(n)}")
        out_planes.append((n, at))
    return TerrainPiece(kind, dict(params), boxes=tuple(out_boxes), planes=tuple(out_planes),
                        ground_height=float(gh))


def _number(value, name: str, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    v = float(value)
    below = v <= lo if lo_open else v < lo
    above = v >= hi if hi_open else v > hi
    if not math.isfinite(v) or below or above:
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        raise ValueError(f"{name} must be a finite number in {rng}, got {value!r}")
    return v


def _vector(value, name: str, lo: float, hi: float, *, lo_open: bool = False) -> np.ndarray:
    try:
        v = [float(x) for x in value]
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be 3 numbers, got {value!r}") from None
    if len(v) != 3:
        raise ValueError(f"{name} must have 3 components, got {len(v)}")
    for k, x in zip("xyz", v):
        _number(x, f"{name}[{k}]", lo, hi, lo_open=lo_open)
    return np.array(v)


def _yaw(heading: float) -> np.ndarray:
    """The rotation about +y by `heading` rad, as (w, x, y, z)."""
    return np.array([math.cos(0.5 * heading), 0.0, math.sin(0.5 * heading), 0.0])


def _qmul(a, b) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _frame(heading: float):
    """Ground-plane axes of a heading: forward (along the heading) and lateral, world frame."""
    fwd = np.array([math.sin(heading), 0.0, math.cos(heading)])
    lat = np.array([math.cos(heading), 0.0, -math.sin(heading)])
    return fwd, lat


def _at(heading: float, s: float, y: float) -> np.ndarray:
    fwd, _ = _frame(heading)
    return s * fwd + np.array([0.0, y, 0.0])


def _box(heading: float, s0: float, s1: float, y0: float, y1: float, width: float) -> tuple:
    """A level box from s0 to s1 along the heading and y0 to y1 in height, `width` wide."""
    c = _at(heading, 0.5 * (s0 + s1), 0.5 * (y0 + y1))
    return (tuple(c), tuple(_yaw(heading)), (width, y1 - y0, s1 - s0))


def slope(angle_deg: float, heading_deg: float = 0.0, distance: float = 1.0, length: float = 10.0,
          width: float = 6.0, plateau: float = 30.0) -> TerrainPiece:
    """A slope: flat ground to `distance`, then a ramp at `angle_deg` over `length` metres (horizontal), then
    flat again.

    Up (angle > 0): the ramp climbs from the ground to a plateau ``length * tan(angle)`` high and `plateau`
    metres long. Down (angle < 0): the character starts on a plateau at height 0 (reaching 10 m behind it);
    the ramp descends to the ground plane, which lies ``length * tan(|angle|)`` below. 0 is flat ground.

    Args:
        angle_deg: the incline, degrees, in [-60, 60]; positive climbs.
        heading_deg: the direction the slope faces (degrees about +y; 0: it rises or falls along +z).
        distance: where the ramp begins, metres along the heading from the origin, in [0, 1000].
        length: the ramp's horizontal length, metres, in (0, 100].
        width: across the heading, metres, in (0, 100].
        plateau: the length of the top plateau of a slope up, metres, in (0, 1000].

    Raises:
        ValueError: a value out of its range (the message names the argument, the value and the range).
    """
    params = dict(angle_deg=angle_deg, heading_deg=heading_deg, distance=distance, length=length, width=width,
                  plateau=plateau)
    a = math.radians(_number(angle_deg, "angle_deg", -MAX_SLOPE_DEG, MAX_SLOPE_DEG))
    psi = math.radians(_number(heading_deg, "heading_deg", -360, 360))
    d = _number(distance, "distance", 0, 1000)
    L = _number(length, "length", 0, 100, lo_open=True)
    W = _number(width, "width", 0, 100, lo_open=True)
    P = _number(plateau, "plateau", 0, 1000, lo_open=True)
    if a == 0.0:
        return TerrainPiece("flat", params)
    rise = L * math.tan(a)
    # the ramp: a box whose top face runs from (d, 0) to (d + L, rise), pitched about the lateral axis
    normal_s, normal_y = -math.sin(a), math.cos(a)
    mid = _at(psi, d + 0.5 * L, 0.5 * rise) - 0.5 * _RAMP_THICKNESS * (
        normal_s * _frame(psi)[0] + np.array([0.0, normal_y, 0.0]))
    pitch = np.array([math.cos(-0.5 * a), math.sin(-0.5 * a), 0.0, 0.0])  # about +x by -a: +z climbs
    ramp = (tuple(mid), tuple(_qmul(_yaw(psi), pitch)), (W, _RAMP_THICKNESS, L / math.cos(a)))
    if a > 0:
        top = _box(psi, d + L, d + L + P, -_BELOW, rise, W)
        return TerrainPiece("slope", params, boxes=(ramp, top))
    start = _box(psi, -_BEHIND, d, rise - _BELOW, 0.0, W)
    return TerrainPiece("slope", params, boxes=(start, ramp), ground_height=rise)


def staircase(steps: int = 4, rise: float = 0.1, run: float = 0.3, distance: float = 3.0, width: float = 2.0,
              heading_deg: float = 0.0, landing: float = 10.0) -> TerrainPiece:
    """A staircase up, as in the original editor's start-up scene: `steps` steps of `rise` and `run` beginning
    `distance` metres in front of the origin, the last one extended into a landing.

    Args:
        steps: how many steps, 1 to 50.
        rise: the height of each step, metres, in (0, 0.5].
        run: the depth of each step, metres, in [0.05, 5].
        distance: where the first step begins, metres along the heading from the origin, in [0, 1000].
        width: across the heading, metres, in (0, 100].
        heading_deg: the direction the stairs climb (degrees about +y; 0: along +z).
        landing: the depth of the top landing beyond the last step's run, metres, in [0, 1000].

    Raises:
        ValueError: a value out of its range, e.g. a negative rise.
    """
    params = dict(steps=steps, rise=rise, run=run, distance=distance, width=width, heading_deg=heading_deg,
                  landing=landing)
    if isinstance(steps, bool) or not isinstance(steps, numbers.Integral):
        raise TypeError(f"steps must be an integer, got {type(steps).__name__}")
    if not 1 <= steps <= 50:
        raise ValueError(f"steps must be in [1, 50], got {steps}")
    h = _number(rise, "rise", 0, 0.5, lo_open=True)
    r = _number(run, "run", 0.05, 5)
    d = _number(distance, "distance", 0, 1000)
    W = _number(width, "width", 0, 100, lo_open=True)
    psi = math.radians(_number(heading_deg, "heading_deg", -360, 360))
    extra = _number(landing, "landing", 0, 1000)
    boxes = []
    for k in range(int(steps)):
        s0 = d + k * r
        s1 = s0 + r + (extra if k == steps - 1 else 0.0)
        boxes.append(_box(psi, s0, s1, -_BELOW, (k + 1) * h, W))
    return TerrainPiece("staircase", params, boxes=tuple(boxes))


def box(size: Sequence[float], position: Sequence[float], heading_deg: float = 0.0) -> TerrainPiece:
    """A static box.

    Args:
        size: full lengths along its own x, y, z, metres, each in (0, 1000].
        position: its centre, world frame, metres.
        heading_deg: its rotation about +y, degrees.
    """
    sz = _vector(size, "size", 0, 1000, lo_open=True)
    pos = _vector(position, "position", -1e4, 1e4)
    psi = math.radians(_number(heading_deg, "heading_deg", -360, 360))
    return TerrainPiece("box", dict(size=list(sz), position=list(pos), heading_deg=heading_deg),
                        boxes=((tuple(pos), tuple(_yaw(psi)), tuple(sz)),))


def plane(angle_deg: float, heading_deg: float = 0.0, distance: float = 1.0) -> TerrainPiece:
    """An infinite inclined plane rising at `angle_deg` from the line `distance` metres ahead of the origin (the
    half-space below it is solid); where it lies below the ground, the ground is the surface.

    Args:
        angle_deg: its incline, degrees, in (0, 60] (a plane falling away would bury the start).
        heading_deg: the direction it climbs (degrees about +y).
        distance: where it meets the ground, metres along the heading, in [0, 1000].
    """
    a = math.radians(_number(angle_deg, "angle_deg", 0, MAX_SLOPE_DEG, lo_open=True))
    psi = math.radians(_number(heading_deg, "heading_deg", -360, 360))
    d = _number(distance, "distance", 0, 1000)
    fwd, _ = _frame(psi)
    n = -math.sin(a) * fwd + np.array([0.0, math.cos(a), 0.0])
    return TerrainPiece("plane", dict(angle_deg=angle_deg, heading_deg=heading_deg, distance=distance),
                        planes=((tuple(n), tuple(d * fwd)),))


def rough(height: float = 0.02, seed: int = 0, distance: float = 1.0, length: float = 10.0, width: float = 1.5,
          cell: float = 0.3, heading_deg: float = 0.0) -> TerrainPiece:
    """Seeded random rough ground: from `distance` ahead, `length` metres of square cells `cell` wide, each a box
    whose top lies at a height drawn uniformly from [-height, +height] (numpy's ``default_rng(seed)``), then
    flat ground at 0 again. The start is a plateau at 0 (reaching 10 m behind the origin); the ground plane lies
    `height` below, so a cell may be lower than the start.

    Args:
        height: the largest step above or below 0, metres, in (0, 0.2].
        seed: the random generator's seed, an integer >= 0; the same seed gives the same ground.
        distance: where the rough cells begin, metres along the heading from the origin, in [0, 1000].
        length: how far they reach, metres, in (0, 100].
        width: across the heading, metres, in (0, 20].
        cell: a cell's side, metres, in [0.05, 5]; at most 4000 cells in all.
        heading_deg: the direction the ground is laid along (degrees about +y).

    Raises:
        ValueError: a value out of its range, or more than 4000 cells.
    """
    params = dict(height=height, seed=seed, distance=distance, length=length, width=width, cell=cell,
                  heading_deg=heading_deg)
    h = _number(height, "height", 0, 0.2, lo_open=True)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    d = _number(distance, "distance", 0, 1000)
    L = _number(length, "length", 0, 100, lo_open=True)
    W = _number(width, "width", 0, 20, lo_open=True)
    c = _number(cell, "cell", 0.05, 5)
    psi = math.radians(_number(heading_deg, "heading_deg", -360, 360))
    rows, cols = max(1, int(math.ceil(L / c - 1e-9))), max(1, int(math.ceil(W / c - 1e-9)))
    if rows * cols > 4000:
        raise ValueError(f"rough: {rows} x {cols} = {rows * cols} cells; at most 4000 (a larger cell or a smaller "
                         "length or width)")
    tops = np.random.default_rng(int(seed)).uniform(-h, h, size=(rows, cols))
    fwd, lat = _frame(psi)
    low = -h - _BELOW
    boxes = [_box(psi, -_BEHIND, d, low, 0.0, W), _box(psi, d + rows * c, d + rows * c + _BEHIND, low, 0.0, W)]
    for i in range(rows):
        for j in range(cols):
            s0 = d + i * c
            centre = (s0 + 0.5 * c) * fwd + (-0.5 * W + (j + 0.5) * (W / cols)) * lat
            centre[1] = 0.5 * (low + tops[i, j])
            boxes.append((tuple(centre), tuple(_yaw(psi)), (W / cols, tops[i, j] - low, c)))
    return TerrainPiece("rough", params, boxes=tuple(boxes), ground_height=-h)


def single_step(rise: float = 0.1, distance: float = 2.0, length: float = 1.5, width: float = 2.0,
                heading_deg: float = 0.0) -> TerrainPiece:
    """One step up and, `length` metres on, one step down: a level block `rise` high from `distance` ahead.

    Args:
        rise: the block's height, metres, in (0, 0.5].
        distance: where it begins, metres along the heading from the origin, in [0, 1000].
        length: its depth along the heading, metres, in [0.05, 100].
        width: across the heading, metres, in (0, 100].
        heading_deg: the direction it faces (degrees about +y).

    Raises:
        ValueError: a value out of its range.
    """
    params = dict(rise=rise, distance=distance, length=length, width=width, heading_deg=heading_deg)
    r = _number(rise, "rise", 0, 0.5, lo_open=True)
    d = _number(distance, "distance", 0, 1000)
    L = _number(length, "length", 0.05, 100)
    W = _number(width, "width", 0, 100, lo_open=True)
    psi = math.radians(_number(heading_deg, "heading_deg", -360, 360))
    return TerrainPiece("single_step", params, boxes=(_box(psi, d, d + L, -_BELOW, r, W),))


def stepping_stones(count: int = 8, size: float = 0.35, gap: float = 0.1, depth: float = 0.3,
                    distance: float = 2.0, width: float = 1.0, heading_deg: float = 0.0,
                    landing: float = 10.0) -> TerrainPiece:
    """Stepping stones with gaps: a plateau at 0 from 10 m behind the origin to `distance`, then `count` stones
    `size` deep (along the heading) and `width` wide with their tops at 0, each `gap` metres after the last, over
    a pit `depth` deep (the ground plane), then a landing at 0 `landing` metres long. The first gap lies between
    the plateau and the first stone.

    Args:
        count: how many stones, 1 to 100.
        size: a stone's depth along the heading, metres, in [0.05, 5].
        gap: the gap between two stones, metres, in (0, 2].
        depth: how far the pit lies below the stones' tops, metres, in (0, 10].
        distance: where the first gap begins, metres along the heading from the origin, in [0, 1000].
        width: the stones' and the plateaus' width, across the heading, metres, in (0, 100].
        heading_deg: the direction the stones lead (degrees about +y).
        landing: the landing's depth beyond the last gap, metres, in (0, 1000].

    Raises:
        ValueError: a value out of its range.
    """
    params = dict(count=count, size=size, gap=gap, depth=depth, distance=distance, width=width,
                  heading_deg=heading_deg, landing=landing)
    if isinstance(count, bool) or not isinstance(count, numbers.Integral):
        raise TypeError(f"count must be an integer, got {type(count).__name__}")
    if not 1 <= count <= 100:
        raise ValueError(f"count must be in [1, 100], got {count}")
    sz = _number(size, "size", 0.05, 5)
    g = _number(gap, "gap", 0, 2, lo_open=True)
    dp = _number(depth, "depth", 0, 10, lo_open=True)
    d = _number(distance, "distance", 0, 1000)
    W = _number(width, "width", 0, 100, lo_open=True)
    psi = math.radians(_number(heading_deg, "heading_deg", -360, 360))
    extra = _number(landing, "landing", 0, 1000, lo_open=True)
    low = -dp - _BELOW
    boxes = [_box(psi, -_BEHIND, d, low, 0.0, W)]
    s0 = d
    for _ in range(int(count)):
        s0 += g
        boxes.append(_box(psi, s0, s0 + sz, low, 0.0, W))
        s0 += sz
    s0 += g
    boxes.append(_box(psi, s0, s0 + extra, low, 0.0, W))
    return TerrainPiece("stepping_stones", params, boxes=tuple(boxes), ground_height=-dp)


def as_terrain(terrain: TerrainPiece | Iterable[TerrainPiece] | Terrain | None) -> Terrain:
    """A Terrain from a piece, a list of pieces, a Terrain or None (flat ground)."""
    if terrain is None:
        return Terrain()
    if isinstance(terrain, Terrain):
        return Terrain(list(terrain.pieces))
    if isinstance(terrain, TerrainPiece):
        return Terrain([terrain])
    try:
        pieces = list(terrain)
    except TypeError:
        raise TypeError("terrain must be a locotest.terrain piece (slope, staircase, box, plane) or a list of "
                        f"them, got {type(terrain).__name__}") from None
    for p in pieces:
        if not isinstance(p, TerrainPiece):
            raise TypeError("terrain must be a locotest.terrain piece (slope, staircase, box, plane) or a list of "
                            f"them; got an item of type {type(p).__name__}")
    return Terrain(pieces)


__all__ = ["TerrainPiece", "Terrain", "slope", "staircase", "box", "plane", "rough", "single_step", "stepping_stones",
           "as_terrain", "MAX_SLOPE_DEG", "KINDS"]
