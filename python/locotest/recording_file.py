"""The checked reader of recording files (docs/visualisation.md#recording-files).

``read_recording_file`` opens the NPZ itself (zip entries and ``.npy`` headers read before any data, nothing
unpickled), then checks the metadata, the character model (by the core's own character-file checks) and every
array against them. A file it returns is one every consumer (videos, the viewer, the exports, the analysis) can
take; anything else is a ``ValueError`` that names the file and the field.
"""
from __future__ import annotations

import json
import math
import numbers
import tempfile
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from .terrain import Terrain

FORMAT = "locotest-recording"
VERSION = 1
# the recorded arrays, in the order Recording lists them
FIELDS = ("time", "com_world", "com_root", "orientations", "root_position", "root_orientation",
          "heading", "stance", "phase", "cycle", "grf", "joint_angles")
INT_FIELDS = ("stance", "cycle")
# written by the versions that record them, read when present (a file written before has none)
OPTIONAL_FIELDS = ("grf_mean",)

MAX_FILE_BYTES = 1 << 30        # the file on disk
MAX_ARRAY_BYTES = 2 << 30       # every entry uncompressed, together
MAX_META_CHARS = 16 << 20       # the meta JSON text (a character file's own cap)
MAX_JSON_DEPTH = 32             # arrays and objects nested in the meta JSON, as in a character file
MAX_PUSHES = 1 << 20
MAX_LOAD = 1e9                  # N, N m: the largest push force or torque a World takes
MAX_DT = 0.1                    # s: the longest time step a World takes
MAX_STEPS = 1e12                # the most steps of dt a World's run or push spans: times are below MAX_STEPS * dt
QUAT_TOLERANCE = 1e-4           # | |q| - 1 | of a recorded orientation

REQUIRED_META = ("format", "version", "engine", "dt", "hz", "character", "character_name", "body_names",
                 "joint_names", "height", "start_time", "model", "pushes")
# written by some versions of Recording.save, read by the ones that know them
OPTIONAL_META = ("terrain", "gravity", "terrain_adaptation", "pd")
PUSH_KEYS = ("body", "force", "torque", "start", "duration")


class _Reader:
    def __init__(self, path: Path):
        self.path = path

    def fail(self, field: str | None, problem: str):
        where = f"{self.path}: {field}: " if field else f"{self.path}: "
        raise ValueError(where + problem)

    # --- the NPZ: zip entries and .npy headers, read before the data ------------------------------------------

    def entries(self) -> dict[str, np.ndarray]:
        size = self.path.stat().st_size
        if size == 0:
            self.fail(None, "not an NPZ file (the file is empty)")
        if size > MAX_FILE_BYTES:
            self.fail(None, f"{size} bytes, more than the {MAX_FILE_BYTES} a recording file may hold")
        try:
            zf = zipfile.ZipFile(self.path)
        except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError, NotImplementedError) as e:
            self.fail(None, f"not an NPZ file ({type(e).__name__}: {e})")
        with zf:
            infos = zf.infolist()
            if len(infos) > 4 * (len(FIELDS) + len(OPTIONAL_FIELDS) + 1):
                self.fail(None, f"not a locotest recording: {len(infos)} zip entries")
            names = [i.filename for i in infos]
            for n in names:
                if not n.endswith(".npy"):
                    self.fail(None, f"not an NPZ file: zip entry {n[:80]!r} is not a .npy array")
                if names.count(n) > 1:
                    self.fail(n[:-4][:80], "appears twice in the file")
            keys = [n[:-4] for n in names]
            if "meta" not in keys:
                self.fail(None, "no 'meta' entry; not a locotest recording")
            unknown = [k for k in keys if k != "meta" and k not in FIELDS + OPTIONAL_FIELDS]
            if unknown:
                self.fail(unknown[0][:80], "unknown entry (a recording holds meta and "
                          + ", ".join(FIELDS) + ", and may hold " + ", ".join(OPTIONAL_FIELDS) + ")")
            declared = sum(i.file_size for i in infos)
            if declared > MAX_ARRAY_BYTES:
                self.fail(None, f"its entries hold {declared} bytes uncompressed, more than the "
                          f"{MAX_ARRAY_BYTES} a recording file may hold")
            return {k: self.entry(zf, info, k) for k, info in zip(keys, infos)}

    def entry(self, zf: zipfile.ZipFile, info: zipfile.ZipInfo, key: str) -> np.ndarray:
        fmt = np.lib.format
        try:
            with zf.open(info) as f:
                version = fmt.read_magic(f)
                if version == (1, 0):
                    shape, fortran, dtype = fmt.read_array_header_1_0(f)
                elif version == (2, 0):
                    shape, fortran, dtype = fmt.read_array_header_2_0(f)
                else:
                    self.fail(key, f"a .npy array of format version {version}, expected 1.0 or 2.0")
                if dtype.hasobject:
                    self.fail(key, "an array of Python objects; recording files hold numbers only "
                              "(nothing is unpickled)")
                if dtype.itemsize == 0 and dtype.kind not in "US":
                    self.fail(key, f"an array of {dtype} items of no size")
                if any(n < 0 for n in shape):
                    self.fail(key, f"a .npy header of shape {shape}")
                count = math.prod(shape)
                nbytes = count * dtype.itemsize
                if nbytes > info.file_size:
                    self.fail(key, f"its header declares {nbytes} bytes of data, the entry holds {info.file_size}")
                data = f.read(nbytes)
                if len(data) != nbytes:
                    self.fail(key, f"cut short: {len(data)} of {nbytes} bytes of data")
                # the rest of the entry, so that the zip's CRC is checked
                if f.read(1 << 16):
                    self.fail(key, "bytes after the array data")
        except ValueError as e:
            if str(e).startswith(str(self.path)):
                raise
            self.fail(key, f"not a readable .npy array ({e})")
        except (zipfile.BadZipFile, zlib.error, OSError, EOFError, NotImplementedError, RuntimeError) as e:
            self.fail(key, f"not readable from the zip ({type(e).__name__}: {e})")
        return np.frombuffer(data, dtype=dtype, count=count).reshape(shape, order="F" if fortran else "C")

    # --- meta ---------------------------------------------------------------------------------------------

    def meta(self, entry: np.ndarray) -> dict[str, Any]:
        if entry.shape != () or entry.dtype.kind not in "US":
            self.fail("meta", f"expected a 0-d string array holding JSON, got a {entry.dtype} array of shape "
                      f"{entry.shape}")
        chars = entry.dtype.itemsize // (4 if entry.dtype.kind == "U" else 1)
        if chars > MAX_META_CHARS:
            self.fail("meta", f"{chars} characters of JSON, more than the {MAX_META_CHARS} a recording may hold")
        text = entry[()]
        if isinstance(text, bytes):
            try:
                text = text.decode("utf-8")
            except UnicodeDecodeError as e:
                self.fail("meta", f"not UTF-8 text ({e})")
        text = str(text)

        def constant(name):
            raise ValueError(f"{name} is not a JSON number")
        try:
            meta = json.loads(text, parse_constant=constant)
        except RecursionError:
            self.fail("meta", f"not JSON (nested deeper than {MAX_JSON_DEPTH})")
        except ValueError as e:  # JSONDecodeError, NaN or Infinity, an integer of too many digits
            self.fail("meta", f"not JSON ({e})")
        self.plain(meta, "meta", 0)
        if not isinstance(meta, dict):
            self.fail("meta", f"expected a JSON object, got {type(meta).__name__}")
        if meta.get("format") != FORMAT:
            self.fail(None, f"format is {meta.get('format')!r:.80}, expected {FORMAT!r}")
        if meta.get("version") != VERSION or isinstance(meta.get("version"), bool):
            self.fail(None, f"version {meta.get('version')!r:.80}; this locotest reads version {VERSION}")
        missing = [k for k in REQUIRED_META if k not in meta]
        if missing:
            self.fail("meta", f"missing field(s) {', '.join(missing)}")
        unknown = [k for k in meta if k not in REQUIRED_META and k not in OPTIONAL_META]
        if unknown:
            self.fail(f"meta.{unknown[0][:80]}", "unknown field (a recording's meta holds "
                      + ", ".join(REQUIRED_META + OPTIONAL_META) + ")")
        return meta

    def plain(self, x, where: str, depth: int) -> None:
        """JSON values with finite numbers, nested at most MAX_JSON_DEPTH deep (1e999 reads as infinity)."""
        if depth > MAX_JSON_DEPTH:
            self.fail(where, f"nested deeper than {MAX_JSON_DEPTH}")
        if isinstance(x, float) and not math.isfinite(x):
            self.fail(where, f"{x} is not a finite number")
        if isinstance(x, dict):
            for k, v in x.items():
                self.plain(v, f"{where}.{k[:80]}", depth + 1)
        elif isinstance(x, list):
            for i, v in enumerate(x):
                self.plain(v, f"{where}[{i}]", depth + 1)

    def number(self, meta: dict, key: str, lo: float, hi: float, lo_open: bool = False, where: str = "meta") -> float:
        v = meta[key]
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            self.fail(f"{where}.{key}", f"expected a number, got {type(v).__name__}")
        try:
            v = float(v)
        except OverflowError:
            self.fail(f"{where}.{key}", f"{str(v)[:40]}... is outside {'(' if lo_open else '['}{lo:g}, {hi:g}]")
        if not (lo < v if lo_open else lo <= v) or not v <= hi:
            self.fail(f"{where}.{key}", f"{v!r} is outside {'(' if lo_open else '['}{lo:g}, {hi:g}]")
        return v

    def text(self, meta: dict, key: str) -> str:
        v = meta[key]
        if not isinstance(v, str) or not v or len(v) > 256:
            self.fail(f"meta.{key}", f"expected a name of 1 to 256 characters, got {str(v)[:80]!r}")
        if any(ord(ch) < 0x20 or ord(ch) == 0x7F for ch in v):
            self.fail(f"meta.{key}", f"expected a name without control characters, got {v[:80]!r}")
        return v

    def names(self, meta: dict, key: str, want: list[str]) -> list[str]:
        v = meta[key]
        if not isinstance(v, list) or not all(isinstance(n, str) for n in v):
            self.fail(f"meta.{key}", "expected a list of names")
        if v != want:
            self.fail(f"meta.{key}", f"{len(v)} names that are not the model's {len(want)} ({', '.join(want)[:200]})")
        return list(v)

    # --- the model: the character-file checks of the core, and the model they give back --------------------

    def model(self, model: Any) -> dict:
        text = json.dumps(self.character_file(model))
        from . import _core
        with tempfile.TemporaryDirectory(prefix="locotest-model-") as tmp:
            src = Path(tmp) / "model.json"
            src.write_text(text)
            try:
                derived = _core.character_model(str(src))
            except ValueError as e:
                msg = str(e).replace(str(src) + ": ", "").replace(str(src), "the model")
                self.fail("meta.model", f"not a valid character (the character-file checks, names as in "
                          f"docs/character_format.md): {msg}")
        self.same(model, derived, "meta.model")
        return derived

    def character_file(self, m: Any) -> dict:
        """The model as the character file it was loaded from (body and joint references by name)."""
        def obj(x, where, keys):
            if not isinstance(x, dict):
                self.fail(where, f"expected an object, got {type(x).__name__}")
            missing = [k for k in keys if k not in x]
            if missing:
                self.fail(where, f"missing field(s) {', '.join(missing)}")
            return x
        obj(m, "meta.model", ("name", "root", "height", "bodies", "joints", "ground", "quirks"))
        bodies, joints = m["bodies"], m["joints"]
        if not isinstance(bodies, list) or not isinstance(joints, list):
            self.fail("meta.model", "expected lists of bodies and joints")
        for i, b in enumerate(bodies):
            obj(b, f"meta.model.bodies[{i}]", ("name", "mass", "inertia", "position", "friction", "restitution",
                                                "soft_cfm", "soft_erp", "shapes"))
            if not isinstance(b["shapes"], list):
                self.fail(f"meta.model.bodies[{i}].shapes", "expected a list")
            for k, s in enumerate(b["shapes"]):
                obj(s, f"meta.model.bodies[{i}].shapes[{k}]", ("type",))

        def body_name(v, where):
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < len(bodies):
                self.fail(where, f"expected a body index 0..{len(bodies) - 1}, got {str(v)[:40]}")
            return bodies[v]["name"]

        def surface(x):
            return dict(friction=x["friction"], restitution=x["restitution"], contact_cfm=x["soft_cfm"],
                        contact_erp=x["soft_erp"])
        shape_keys = dict(capsule=("p1", "p2", "radius"), box=("center", "size"), sphere=("center", "radius"))

        def shape(s, where):
            keys = shape_keys.get(s["type"]) if isinstance(s["type"], str) else None
            if keys is None:
                self.fail(f"{where}.type",
                          f"unknown shape type {str(s['type'])[:40]!r}; expected capsule, box or sphere")
            obj(s, where, keys)
            return dict(type=s["type"], **{k: s[k] for k in keys})
        out_bodies = [dict(name=b["name"], mass=b["mass"], inertia=b["inertia"], position=b["position"],
                           **surface(b), shapes=[shape(s, f"meta.model.bodies[{i}].shapes[{k}]")
                                                 for k, s in enumerate(b["shapes"])])
                      for i, b in enumerate(bodies)]
        joint_keys = dict(hinge=dict(axis="axis", limits="limit"),
                          universal=dict(axis_a="axis_a", axis_b="axis_b", limits_a="limit_a", limits_b="limit_b"),
                          ball=dict(swing1_axis="swing1", twist_axis="twist", swing1_limits="limit_swing1",
                                    swing2_limits="limit_swing2", twist_limits="limit_twist", limit_cfm="limit_cfm",
                                    limit_erp="limit_erp"))
        out_joints = []
        for j, jt in enumerate(joints):
            where = f"meta.model.joints[{j}]"
            obj(jt, where, ("name", "type", "parent", "child", "anchor_parent", "anchor_child"))
            keys = joint_keys.get(jt["type"]) if isinstance(jt["type"], str) else None
            if keys is None:
                self.fail(f"{where}.type",
                          f"unknown joint type {str(jt['type'])[:40]!r}; expected ball, hinge or universal")
            obj(jt, where, tuple(keys.values()))
            out_joints.append(dict(name=jt["name"], type=jt["type"], parent=body_name(jt["parent"], f"{where}.parent"),
                                   child=body_name(jt["child"], f"{where}.child"), anchor_parent=jt["anchor_parent"],
                                   anchor_child=jt["anchor_child"], **{k: jt[v] for k, v in keys.items()}))
        obj(m["ground"], "meta.model.ground", ("friction", "restitution", "soft_cfm", "soft_erp"))
        root = body_name(m["root"], "meta.model.root") if bodies else m["root"]
        return dict(format="locotest-character", version=1, name=m["name"], root=root, height=m["height"],
                    quirks=m["quirks"], ground=surface(m["ground"]), bodies=out_bodies, joints=out_joints)

    def same(self, got: Any, want: Any, where: str) -> None:
        """The recorded model is the one the core derives from it: the same keys, types and values."""
        if isinstance(want, dict):
            if not isinstance(got, dict) or set(got) != set(want):
                extra = sorted(set(got) - set(want)) if isinstance(got, dict) else []
                self.fail(where, f"expected the fields {', '.join(sorted(want))}"
                          + (f"; unknown: {', '.join(k[:40] for k in extra)}" if extra else ""))
            for k in want:
                self.same(got[k], want[k], f"{where}.{k}")
        elif isinstance(want, list):
            if not isinstance(got, list) or len(got) != len(want):
                self.fail(where, f"expected a list of {len(want)}")
            for i, (g, w) in enumerate(zip(got, want)):
                self.same(g, w, f"{where}[{i}]")
        elif isinstance(want, bool) or isinstance(got, bool):
            if got is not want:
                self.fail(where, f"{got!r:.60} disagrees with the character it describes ({want!r})")
        elif isinstance(want, numbers.Real):
            if not isinstance(got, numbers.Real) or got != want:
                self.fail(where, f"{got!r:.60} disagrees with the character it describes ({want!r})")
        elif got != want:
            self.fail(where, f"{got!r:.60} disagrees with the character it describes ({want!r:.60})")

    # --- the arrays -----------------------------------------------------------------------------------------

    def arrays(self, data: dict[str, np.ndarray], nb: int, nj: int, dt: float) -> dict[str, np.ndarray]:
        missing = [k for k in FIELDS if k not in data]
        if missing:
            self.fail(None, f"missing field(s) {', '.join(missing)}")
        t = data["time"]
        if t.ndim != 1:
            self.fail("time", f"has shape {t.shape}, expected (frames,)")
        frames = len(t)
        if frames == 0:
            self.fail("time", "no frames (a recording holds at least the frame of its start)")
        shapes = dict(time=(frames,), com_world=(frames, nb, 3), com_root=(frames, nb, 3),
                      orientations=(frames, nb, 4), root_position=(frames, 3), root_orientation=(frames, 4),
                      heading=(frames,), stance=(frames,), phase=(frames,), cycle=(frames,), grf=(frames, 2, 3),
                      joint_angles=(frames, nj, 3), grf_mean=(frames, 2, 3))
        out = {}
        for k, shape in shapes.items():
            if k not in data:  # an optional field the file does not hold
                continue
            a = data[k]
            if k in INT_FIELDS:
                if a.dtype.kind not in "iu":
                    self.fail(k, f"an array of {a.dtype}, expected integers")
            elif a.dtype.kind != "f":
                self.fail(k, f"an array of {a.dtype}, expected floating-point numbers")
            if a.shape != shape:
                self.fail(k, f"has shape {a.shape}, expected {shape}")
            if k in INT_FIELDS:
                out[k] = a.astype(np.int64)
            else:
                out[k] = a.astype(np.float64)
                if not np.isfinite(out[k]).all():
                    i = int(np.argwhere(~np.isfinite(out[k]))[0][0])
                    self.fail(k, f"not finite at frame {i}")
        if out["time"][0] < 0 or out["time"][-1] > MAX_STEPS * dt:
            self.fail("time", f"expected times in [0, {MAX_STEPS:g} dt = {MAX_STEPS * dt:g}] s, got "
                      f"{out['time'][0]!r} to {out['time'][-1]!r}")
        steps = np.diff(out["time"])
        if (steps <= 0).any():
            i = int(np.argmax(steps <= 0))
            self.fail("time", f"not strictly increasing: frame {i + 1} at {out['time'][i + 1]!r} s after "
                      f"frame {i} at {out['time'][i]!r} s")
        for k in ("orientations", "root_orientation"):
            off = np.abs(np.linalg.norm(out[k], axis=-1) - 1.0)
            if (off > QUAT_TOLERANCE).any():
                i = int(np.argwhere(off > QUAT_TOLERANCE)[0][0])
                self.fail(k, f"a quaternion of norm {np.linalg.norm(out[k], axis=-1).ravel()[np.argmax(off)]:.6g} "
                          f"at frame {i}; expected unit quaternions (within {QUAT_TOLERANCE:g})")
        if not np.isin(out["stance"], (-1, 0, 1)).all():
            self.fail("stance", "expected 0 (left), 1 (right) or -1 (no controller) in every frame")
        if (out["cycle"] < 0).any() or (out["cycle"] >= 2 ** 31).any():
            self.fail("cycle", "expected a count of completed steps in 0..2^31-1 in every frame")
        out["stance"] = out["stance"].astype(np.int32)
        out["cycle"] = out["cycle"].astype(np.int32)
        return out

    def pushes(self, pushes: Any, body_names: list[str], dt: float) -> list[dict]:
        if not isinstance(pushes, list) or len(pushes) > MAX_PUSHES:
            self.fail("meta.pushes", f"expected a list of at most {MAX_PUSHES} pushes")
        out = []
        for i, p in enumerate(pushes):
            where = f"meta.pushes[{i}]"
            if not isinstance(p, dict) or sorted(p) != sorted(PUSH_KEYS):
                self.fail(where, f"expected an object of {', '.join(PUSH_KEYS)}")
            if p["body"] not in body_names:
                self.fail(f"{where}.body", f"names no body of the character: {str(p['body'])[:80]!r}")
            for k in ("force", "torque"):
                v = p[k]
                if (not isinstance(v, list) or len(v) != 3
                        or not all(isinstance(x, numbers.Real) and not isinstance(x, bool) and abs(x) <= MAX_LOAD
                                   for x in v)):
                    self.fail(f"{where}.{k}", f"expected three numbers of magnitude at most {MAX_LOAD:g}")
            start = self.number(p, "start", 0.0, MAX_STEPS * dt, where=where)
            duration = self.number(p, "duration", 0.0, MAX_STEPS * dt, lo_open=True, where=where)
            out.append(dict(body=p["body"], force=[float(x) for x in p["force"]],
                            torque=[float(x) for x in p["torque"]], start=start, duration=duration))
        return out


def read_recording_file(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The checked arrays and metadata of a recording file (``locotest.load_recording`` builds the Recording).

    Raises:
        ValueError: naming the file and the field, for anything docs/visualisation.md#recording-files does not
            allow.
    """
    r = _Reader(Path(path))
    data = r.entries()
    meta = r.meta(data.pop("meta"))
    model = r.model(meta["model"])
    body_names = r.names(meta, "body_names", [b["name"] for b in model["bodies"]])
    joint_names = r.names(meta, "joint_names", [j["name"] for j in model["joints"]])
    dt = r.number(meta, "dt", 0.0, MAX_DT, lo_open=True)
    hz = r.number(meta, "hz", 0.0, 1.0 / dt, lo_open=True)
    height = r.number(meta, "height", 0.0, math.inf, lo_open=True)
    if height != model["height"]:
        r.fail("meta.height", f"{height!r}, the model's height is {model['height']!r}")
    start_time = r.number(meta, "start_time", 0.0, MAX_STEPS * dt)
    character = meta["character"]
    if isinstance(character, bool) or not isinstance(character, int) or not 0 <= character < 2 ** 31:
        r.fail("meta.character", f"expected a character index (an integer >= 0), got {str(character)[:40]}")
    engine = r.text(meta, "engine")
    character_name = meta["character_name"]
    if not isinstance(character_name, str) or character_name != model["name"]:
        r.fail("meta.character_name", f"{str(character_name)[:80]!r}, the model's name is {model['name']!r}")
    arrays = r.arrays(data, len(body_names), len(joint_names), dt)
    if start_time > arrays["time"][0]:
        r.fail("meta.start_time", f"{start_time!r} s, after the first frame ({arrays['time'][0]!r} s)")
    pushes = r.pushes(meta["pushes"], body_names, dt)
    checked = dict(character=character, hz=hz, engine=engine, dt=dt, body_names=body_names,
                   joint_names=joint_names, height=height, character_name=character_name, model=model,
                   start_time=start_time, pushes=pushes)
    if meta.get("terrain") is not None:
        try:
            checked["terrain"] = Terrain.from_dict(meta["terrain"], where="meta.terrain").to_dict()
        except ValueError as e:
            r.fail(None, str(e))
    gravity = meta.get("gravity")
    if gravity is not None:
        if not (isinstance(gravity, list) and len(gravity) == 3 and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in gravity)):
            r.fail("meta.gravity", f"expected 3 finite numbers (m/s^2), got {str(gravity)[:60]}")
        checked["gravity"] = [float(x) for x in gravity]
    adaptation = meta.get("terrain_adaptation")
    if adaptation is not None:
        if not isinstance(adaptation, str) or not adaptation.isidentifier() or len(adaptation) > 40:
            r.fail("meta.terrain_adaptation", f"expected a name such as 'off', got {str(adaptation)[:60]}")
        checked["terrain_adaptation"] = adaptation
    pd = meta.get("pd")  # World.add_character's pd mode
    if pd is not None:
        if not isinstance(pd, str) or not pd.isidentifier() or len(pd) > 40:
            r.fail("meta.pd", f"expected a name such as 'explicit', got {str(pd)[:60]}")
        checked["pd"] = pd
    return arrays, checked
