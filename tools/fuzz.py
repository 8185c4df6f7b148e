"""Fuzzing locotest: mutated character files, mutated controller files and hostile numbers at the API, on every
engine, each case in a worker process so that a crash (a signal) or a hang (a timeout) is caught and reported
with its input.

    .venv/bin/python tools/fuzz.py --cases 10000            # `make fuzz`
    .venv/bin/python tools/fuzz.py --cases 300 --kinds character --engines ode,mujoco
    .venv/bin/python tools/fuzz.py --replay character:17:mujoco   # run one case here, in this process

A case is (kind, seed, engine): the seed alone makes the input (a seeded mutator, Python's random.Random seeded
with "kind:seed"), so any case can be rebuilt and replayed; every seed runs on every engine chosen. Workers take
cases in batches and are restarted after a crash or a hang. What counts as a failure:

- a crash (the worker died of a signal or exited) or a hang (no answer within --timeout seconds), any kind;
- a file case that ends in anything but acceptance, ``SimulationDivergedError`` while stepping, or a
  ``ValueError`` whose message names the file (locotest's own message), e.g. a ``UnicodeDecodeError`` or an
  engine's internal ``RuntimeError``;
- a file that one engine accepts and another rejects ("disagreement").

API cases count only crashes and hangs: any Python exception is an acceptable answer to a hostile number.
Exit status 1 on any failure; --out writes every failing input (files as they were fed) and a JSON summary.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import os
import random
import re
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter, defaultdict
from pathlib import Path

KINDS = ("character", "controller", "recording", "api")
HERE = Path(__file__).resolve()

# --- the mutator --------------------------------------------------------------------------------------------

# numbers no file should get through to an engine, and a few harmless ones; a str is written into the text as is
NASTY_NUMBERS = [0, 0.0, -0.0, -1, 1, 0.5, 1e-16, 1e-20, 1e-300, 5e-324, 1e-9, 1e6, 1e16, 1e160, 1e300, 1e308,
                 -1e308, 2 ** 31, 2 ** 63, -(2 ** 63) - 1, 10 ** 30, "1e999", "-1e999", "NaN", "Infinity", "1e-999"]
# figures at and near the ends of the ranges files may hold (docs/character_format.md#limits)
EDGE_NUMBERS = [0, 1e-8, 1.1e-8, 1e-4, 1e-3, 0.01, 0.999, 1, 1.0000001, 2, 99, 100, 999, 1000, 1e4, 1e5, 1e6,
                3.14159, 6.3]
WRONG_TYPES = ["x", None, True, [], {}, [1, 2], {"a": 1}, [[[]]]]


class _Raw:
    """A token written into the JSON text unquoted (1e999, NaN, deep nesting, invalid bytes)."""

    def __init__(self, text: bytes):
        self.text = text


def _paths(doc):
    """(container, key) of every value below doc."""
    out = []

    def walk(x):
        items = x.items() if isinstance(x, dict) else enumerate(x) if isinstance(x, list) else ()
        for k, v in items:
            out.append((x, k))
            walk(v)
    walk(doc)
    return out


def _strings(doc):
    return [c[k] for c, k in _paths(doc) if isinstance(c[k], str)]


def _mutate_tree(doc, rng: random.Random) -> str:
    paths = _paths(doc)
    container, key = rng.choice(paths)
    value = container[key]
    numbers = [(c, k) for c, k in paths if isinstance(c[k], (int, float)) and not isinstance(c[k], bool)]
    if numbers and rng.random() < 0.6:
        # most mutations keep the file well-formed and change figures, so that engines get to see them: near
        # the edge of what is allowed, scaled, or nudged
        container, key = rng.choice(numbers)
        value = container[key]
        pick = rng.randrange(3)
        if pick == 0:
            container[key] = rng.choice(EDGE_NUMBERS) * rng.choice([1, 1, -1])
        elif pick == 1:
            container[key] = value * 10 ** rng.uniform(-4, 4)
        else:
            container[key] = value * (1 + rng.choice([5e-7, -5e-7, 1e-3, -1e-3, 0.5, -2]))
        return f"figure {key!r}: {value} -> {container[key]}"
    op = rng.randrange(12)
    if op <= 2 and isinstance(value, (int, float)) and not isinstance(value, bool):
        choice = rng.choice(NASTY_NUMBERS + ["scale"] * 4)
        if choice == "scale":
            # near misses: 5e-7 off a unit axis, a sign, three orders of magnitude
            f = rng.choice([1 + 5e-7, 1 - 5e-7, 1 + 2e-6, -1, 1e3, 1e-3, 1e6, 1e-6])
            container[key] = value * f
        else:
            container[key] = _Raw(choice.encode()) if isinstance(choice, str) else choice
        return f"number {key!r} -> {container[key] if not isinstance(container[key], _Raw) else container[key].text}"
    if op == 3:
        container[key] = copy.deepcopy(rng.choice(WRONG_TYPES))
        return f"type {key!r}"
    if op == 4 and isinstance(container, dict):
        del container[key]
        return f"delete {key!r}"
    if op == 5 and isinstance(container, dict):
        container[rng.choice(["extra", "mass2", key + "_"])] = 1.0
        return "unknown field"
    if op == 6 and isinstance(value, list) and value:
        n = rng.choice([1, 1, 2, 300, 2000])
        value.extend(copy.deepcopy(rng.choice(value)) for _ in range(n))
        return f"grow {key!r} by {n}"
    if op == 7 and isinstance(value, list) and value:
        del value[rng.randrange(len(value))]
        return f"drop from {key!r}"
    if op == 8 and isinstance(value, str):
        pick = rng.randrange(5)
        if pick == 0:
            container[key] = rng.choice(_strings(doc))
        elif pick == 1:
            container[key] = ""
        elif pick == 2:
            container[key] = _Raw(b'"' + value.encode()[:3] + b"\xff" + value.encode()[3:] + b'"')
        elif pick == 3:
            container[key] = value * 10000
        else:
            container[key] = value + "\u00e9\u0000"
        return f"string {key!r}"
    if op == 9:
        depth = rng.choice([40, 1000, 100_000])
        container[key] = _Raw(b"[" * depth + b"]" * depth)
        return f"nest {depth} at {key!r}"
    if op == 10 and isinstance(value, list) and len(value) == 3 and all(isinstance(v, (int, float)) for v in value):
        i = rng.randrange(3)
        value[i] = value[i] * (1 + rng.choice([5e-7, -5e-7, 1e-12, 1e-3])) + rng.choice([0, 0, 1e-7])
        return f"nudge vector {key!r}"
    # a leaf gets a nasty number whatever it was
    container[key] = rng.choice([v for v in NASTY_NUMBERS if not isinstance(v, str)])
    return f"number anywhere {key!r}"


def _dump(doc) -> bytes:
    raws: list[bytes] = []

    def enc(x):
        if isinstance(x, _Raw):
            raws.append(x.text)
            return f"@@RAW{len(raws) - 1}@@"
        if isinstance(x, dict):
            return {k: enc(v) for k, v in x.items()}
        if isinstance(x, list):
            return [enc(v) for v in x]
        return x
    text = json.dumps(enc(doc), indent=1).encode()
    for i, r in enumerate(raws):
        text = text.replace(f'"@@RAW{i}@@"'.encode(), r)
    return text


def _base(kind: str, rng: random.Random):
    from locotest.data import character_path, controller_path
    if kind == "character":
        return json.loads(Path(character_path(rng.choice(["bipv3", "instant"]))).read_text())
    return json.loads(Path(controller_path(rng.choice(["normal", "jump", "snake", "drunken", "wire"]))).read_text())


def file_case(kind: str, seed: int) -> tuple[bytes, list[str], dict]:
    """The bytes of the mutated file of a seed, what was done to it, and how it is used (the other half of the
    pair, whether a controller drives it)."""
    rng = random.Random(f"{kind}:{seed}")
    doc = _base(kind, rng)
    log = [_mutate_tree(doc, rng) for _ in range(rng.choice([1, 1, 2, 3]))]
    text = _dump(doc)
    textual = rng.randrange(10)
    if textual == 0 and text:
        i = rng.randrange(len(text))
        text = text[:i] + bytes([rng.randrange(256)]) + text[i + 1:]
        log.append(f"byte {i}")
    elif textual == 1 and text:
        i = rng.randrange(len(text))
        text = text[:i]
        log.append(f"truncate at {i}")
    use = {"character": rng.choice(["bipv3", "instant"]),
           "controller": rng.choice([None, "normal"]) if kind == "character" else "file",
           "hold": rng.random() < 0.3}
    return text, log, use


# --- recording files: a saved recording of the case's engine, its bytes, arrays or meta mutated -------------

REC_FIELDS = ("time", "com_world", "com_root", "orientations", "root_position", "root_orientation", "heading",
              "stance", "phase", "cycle", "grf", "joint_angles", "grf_mean")
_bases: dict = {}


def _recording_base(engine: str, character: str, hz: float):
    """(arrays, meta) of a short walk with a push, made once per worker process and reused."""
    key = (engine, character, hz)
    if key not in _bases:
        import locotest
        w = locotest.World(engine)
        c = w.add_character(character, controller="normal")
        rec = w.record(c, hz=hz)
        w.run(0.4)
        w.push(c, "torso", force=(60.0, 0.0, -40.0), duration=0.2)
        w.run(0.8)
        arrays = {k: getattr(rec, k) for k in REC_FIELDS}
        meta = dict(format="locotest-recording", version=1, **rec.metadata())
        _bases[key] = (arrays, json.loads(json.dumps(meta)))
    arrays, meta = _bases[key]
    return {k: v.copy() for k, v in arrays.items()}, copy.deepcopy(meta)


def _mutate_array(arrays: dict, rng: random.Random) -> str:
    import numpy as np
    key = rng.choice(list(arrays))
    a = arrays[key]
    op = rng.randrange(14)
    if op == 0:
        arrays[key] = a.astype(rng.choice(["U8", "S4", "bool", "complex128", "float32", "float16", "int8",
                                           "uint64", "int32", "float64", "V8"]))
        return f"dtype of {key} -> {arrays[key].dtype}"
    if op == 1:
        arrays[key] = np.array([None, {"x": 1}], dtype=object)
        return f"{key} -> an object array"
    if op == 2 and a.ndim and len(a):
        arrays[key] = rng.choice([a[:-1], a[1:], np.concatenate([a, a[-1:]]), a[None], a.reshape(-1), a.T, a[:0]])
        return f"shape of {key} -> {arrays[key].shape}"
    if op == 3 and a.size and a.dtype.kind == "f":
        flat = a.reshape(-1)
        i = rng.randrange(flat.size)
        flat[i] = rng.choice([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 1e30, 0.0, -0.0])
        return f"{key}.flat[{i}] -> {flat[i]}"
    if op == 4 and key in ("orientations", "root_orientation") and a.size:
        f = rng.choice([0.0, 1 + 1e-5, 1 + 2e-4, 0.99, -1.0, 1e-300, 2.0])
        flat = a.reshape(-1, 4)
        flat[rng.randrange(len(flat))] *= f
        return f"a quaternion of {key} scaled by {f}"
    if op == 5 and key == "time" and len(a) > 1:
        i = rng.randrange(1, len(a))
        a[i] = rng.choice([a[i - 1], a[i - 1] - 1e-9, a[0] - 1.0, -a[i], a[i] + 1e-12])
        return f"time[{i}] -> {a[i]}"
    if op == 6:
        other = rng.choice(list(arrays))
        arrays[key], arrays[other] = arrays[other], arrays[key]
        return f"swap {key} and {other}"
    if op == 7:
        del arrays[key]
        return f"drop {key}"
    if op == 8:
        arrays[rng.choice(["extra", key + "_", "meta2"])] = a
        return "an extra entry"
    if op == 9 and a.size:
        arrays[key] = a * rng.choice([1e300, -1.0, 1e-300, 0.0, 1e6]) if a.dtype.kind == "f" else a * 7 - 3
        return f"scale {key}"
    if op == 10 and a.dtype.kind in "iu" and a.size:
        a.reshape(-1)[rng.randrange(a.size)] = rng.choice([-2, 2, 2 ** 31 - 1, -(2 ** 31), 5])
        return f"an integer of {key}"
    if op == 11:
        arrays[key] = np.asfortranarray(a) if a.ndim > 1 else a[::-1].copy()
        return f"layout or order of {key}"
    if op == 12:
        arrays[key] = np.zeros(rng.choice([(), (0,), (1,), (3, 0, 2), (2 ** 16,)]))
        return f"{key} -> zeros {arrays[key].shape}"
    arrays[key] = np.full(a.shape, rng.choice([math.nan, 1e308, 0.5]))
    return f"{key} filled"


def _swap_meta(meta: dict, rng: random.Random) -> str:
    a, b = rng.sample(sorted(meta), 2)
    meta[a], meta[b] = meta[b], meta[a]
    return f"swap meta {a} and {b}"


def recording_case(seed: int, engine: str) -> tuple[bytes, list[str]]:
    """The bytes of the mutated recording file of a seed on an engine, and what was done to it."""
    import io
    import numpy as np
    rng = random.Random(f"recording:{seed}")
    arrays, meta = _recording_base(engine, rng.choice(["instant", "bipv3"]), rng.choice([30.0, 120.0]))
    log = []
    for _ in range(rng.choice([1, 1, 2, 3])):
        where = rng.randrange(10)
        if where < 4:
            log.append("meta " + _mutate_tree(meta, rng))
        elif where == 4:
            log.append(_swap_meta(meta, rng))
        elif where == 5:
            key = rng.choice(sorted(meta))
            meta[key] = copy.deepcopy(rng.choice(WRONG_TYPES + [{}, -5, 0, math.nan, 1e300]))
            log.append(f"meta {key} -> {str(meta[key])[:40]}")
        else:
            log.append(_mutate_array(arrays, rng))
    text = _dump(meta)
    pick = rng.randrange(6)
    if pick == 0:
        meta_entry = np.array(text)  # bytes as a bytes array
    elif pick == 1:
        meta_entry = rng.choice([np.array([text]), np.array(meta, dtype=object), np.array(3.0)])
        log.append("meta not a 0-d string")
    else:
        meta_entry = np.array(text.decode("utf-8", errors="replace"))
    buf = io.BytesIO()
    save = np.savez_compressed if rng.random() < 0.7 else np.savez
    save(buf, meta=meta_entry, **arrays)
    data = buf.getvalue()
    textual = rng.randrange(8)
    if textual == 0:
        i = rng.randrange(len(data))
        data = data[:i]
        log.append(f"truncate at {i}")
    elif textual == 1:
        for _ in range(rng.choice([1, 1, 4, 30])):
            i = rng.randrange(len(data))
            data = data[:i] + bytes([rng.randrange(256)]) + data[i + 1:]
        log.append("bytes flipped")
    elif textual == 2:
        pick = rng.randrange(3)
        if pick == 0:
            data = b""
        elif pick == 1:
            data = bytes(rng.randrange(256) for _ in range(rng.choice([1, 22, 300])))
        else:
            buf = io.BytesIO()
            np.save(buf, arrays.get("time", np.zeros(3)))
            data = buf.getvalue()
        log.append(f"not an npz ({len(data)} bytes)")
    return data, log


# an analysis's own answer to a recording without the steps it reads (analysis._too_short, analysis._step_span)
_TOO_SHORT = re.compile(r"(\w+: )?(the (recording|reference) (has|covers) |first_step=0 needs a recording from)")


def _consume(rec) -> None:
    """Every consumer of a loaded recording: the exports (read back by MuJoCo), the video scene, the viewer's
    sampler, the analysis. An analysis over more steps than the recording holds answers its own ValueError
    ("<function>: the recording covers ..."); any other exception is a defect."""
    import mujoco
    from locotest import analysis, export, gait, render, scene
    repr(rec)
    mujoco.MjModel.from_xml_string(export.model_to_mjcf(rec.model))
    export.model_to_urdf(rec.model)
    export.recording_to_bvh(rec)
    export.joint_positions(rec)
    mujoco.MjModel.from_xml_string(render.scene_xml([rec.model], [scene.colour(0)], 64, 48))
    s = scene.Sampler(rec)
    for t in scene.instants([rec], 30.0, None, None)[:50]:
        s.at(float(t))
    analysis.step_start_times(rec)
    analysis.resample_steps(rec, 0, 1, 10) if analysis.step_clock(rec)[-1] >= 1 else None
    for f in (lambda: analysis.mean_speed(rec), lambda: analysis.mean_speed(rec, 0, 1),
              lambda: analysis.mean_step_duration(rec, 0, 1), lambda: gait.summarize(rec),
              lambda: analysis.gait_measures(rec), lambda: analysis.motion_distance(rec, rec, 0, 1),
              lambda: analysis.joint_curve(rec, rec.joint_names[0], first_step=0, count=1)):
        try:
            f()
        except ValueError as e:
            if not _TOO_SHORT.match(str(e)):
                raise


def run_recording(seed: int, engine: str, tmp: Path) -> str:
    """'accepted', 'rejected <message>' or 'unexpected <type>: <message>' (also for a consumer's failure)."""
    import locotest
    data, _ = recording_case(seed, engine)
    path = tmp / "fuzz_recording.npz"
    path.write_bytes(data)
    stage = "load"
    try:
        rec = locotest.load_recording(path)
        stage = "use"
        _consume(rec)
        return "accepted"
    except ValueError as e:
        msg = str(e)
        if stage == "load" and msg.startswith(str(path) + ": "):
            return "rejected " + msg[len(str(path)):][:200]
        return f"unexpected ValueError at {stage}: {msg[:300]}"
    except Exception as e:  # noqa: BLE001 - every other answer to a file is a defect to report
        return f"unexpected {type(e).__name__} at {stage}: {str(e)[:300]}"


# --- API cases: short programs of hostile numbers -----------------------------------------------------------

API_NUMBERS = [0.0, -0.0, 1.0, -1.0, 0.5, 1e-300, 1e-20, 1e16, -1e16, 1e160, 1e300, -1e300, 1e308, -1e308,
               math.nan, math.inf, -math.inf, 2.0 ** 31, 2.0 ** 63, 5e-324]
DURATIONS = [math.nan, math.inf, -1.0, 0.0, 0.01, 0.05, 1e16, 1e300]
RATES = [math.nan, math.inf, -1.0, 0.0, 30.0, 1e12, 1e300]


def api_program(seed: int, engine: str) -> list:
    """A list of operations, each [name, args...], all plain JSON values (NaN and infinities included)."""
    import locotest
    rng = random.Random(f"api:{seed}")
    num = lambda: rng.choice(API_NUMBERS + [rng.uniform(-10, 10)] * 6)  # noqa: E731
    prog = []
    opts = {}
    if rng.random() < 0.4:
        names = [n for n, v in locotest.World(engine).options.items() if isinstance(v, (int, float))
                 and not isinstance(v, bool)]
        if names:
            opts[rng.choice(names)] = num()
    prog.append(["world", rng.choice([0.0005] * 6 + API_NUMBERS), opts])
    prog.append(["add_character", rng.choice(["bipv3", "instant"]), rng.choice([None, "normal", "normal"]),
                 rng.choice([None, [num(), 0.0, 0.0]]), rng.choice([0.0, 0.0, num()])])
    ops = ["torques", "push", "hold_pose", "set_state", "controller", "record", "setting", "step", "run", "fix_root"]
    for _ in range(rng.randrange(1, 5)):
        op = rng.choice(ops)
        if op == "torques":
            prog.append([op, num()])
        elif op == "push":
            prog.append([op, rng.choice([0, 3, 15, 99, -1]), [num(), num(), num()], rng.choice(DURATIONS),
                         rng.choice([[0.0, 0.0, 0.0], [num(), num(), num()]])])
        elif op == "hold_pose":
            prog.append([op, rng.choice([30.0, num()]), rng.choice([1.0, num()])])
        elif op == "set_state":
            prog.append([op, rng.randrange(16), rng.randrange(13), rng.choice([num(), "zero_quaternion"])])
        elif op == "controller":
            prog.append([op, rng.choice(["speed", "step_width", "cycle_duration", "heading"]), num()])
        elif op == "record":
            prog.append([op, rng.choice(RATES)])
        elif op == "setting":
            prog.append([op, rng.choice(["max_speed", "fall_height"]), num()])
        elif op == "step":
            prog.append([op, rng.choice([-1, 0, 1, 50, 200])])
        elif op == "run":
            prog.append([op, rng.choice(DURATIONS)])
        else:
            prog.append([op])
    prog.append(["step", 100])
    return prog


def run_api(prog: list, engine: str) -> str:
    import numpy as np
    import locotest
    w = c = None
    answers = []
    for op, *args in prog:
        try:
            if op == "world":
                w = locotest.World(engine, dt=args[0], **args[1])
            elif w is None:
                continue
            elif op == "add_character":
                c = w.add_character(args[0], controller=args[1], offset=args[2], heading=args[3])
            elif c is None:
                continue
            elif op == "torques":
                w.set_joint_torques(c, np.full((len(w.joint_names(c)), 3), args[0]))
            elif op == "push":
                w.push(c, body=args[0], force=args[1], duration=args[2], torque=args[3])
            elif op == "hold_pose":
                w.hold_pose(c, frequency=args[0], damping_ratio=args[1])
            elif op == "set_state":
                st = np.array(w.body_states(c), dtype=float, copy=True)
                b = args[0] % len(st)
                if args[2] == "zero_quaternion":
                    st[b, 3:7] = 0.0
                else:
                    st[b, args[1]] = args[2]
                w.set_state(c, st)
            elif op == "controller":
                setattr(w.controller(c), args[0], args[1])
            elif op == "record":
                w.record(c, hz=args[0])
            elif op == "setting":
                setattr(w, args[0], args[1])
            elif op == "step":
                w.step(args[0])
            elif op == "run":
                w.run(args[0])
            elif op == "fix_root":
                w.fix_root(c)
            answers.append("ok")
        except Exception as e:  # noqa: BLE001 - any exception is an answer; only a crash or a hang is not
            answers.append(type(e).__name__)
    return "api " + ",".join(answers)


# --- one case, in this process ------------------------------------------------------------------------------

def run_file(kind: str, seed: int, engine: str, tmp: Path) -> str:
    """'accepted', 'diverged', 'rejected <message>' or 'unexpected <type>: <message>'."""
    import locotest
    text, _, use = file_case(kind, seed)
    path = tmp / f"fuzz_{kind}.json"
    path.write_bytes(text)
    stage = "load"
    try:
        w = locotest.World(engine)
        if kind == "character":
            c = w.add_character(str(path), controller=use["controller"])
        else:
            c = w.add_character(use["character"], controller=str(path))
        stage = "step"
        if use["hold"] and kind == "character" and use["controller"] is None:
            w.hold_pose(c)
        w.step(200)
        w.body_positions(c)
        return "accepted"
    except locotest.SimulationDivergedError:
        return "accepted diverged" if stage == "step" else "unexpected diverged at load"
    except ValueError as e:
        msg = str(e)
        if stage == "load" and str(path) in msg:
            return "rejected " + msg[len(str(path)):][:200]
        return f"unexpected ValueError at {stage}: {msg[:300]}"
    except Exception as e:  # noqa: BLE001 - every other answer to a file is a defect to report
        return f"unexpected {type(e).__name__} at {stage}: {str(e)[:300]}"


def run_one(case, tmp: Path) -> str:
    kind, seed, engine = case
    # the driver's own check: a case that crashes, and one that hangs, must be reported as such (an abort, as ODE's
    # assertions end the process; a sanitizer run would count a SIGSEGV as a report of its own)
    if kind == "selftest-crash":
        os.abort()
    if kind == "selftest-hang":
        time.sleep(3600)
    if kind == "api":
        return run_api(api_program(seed, engine), engine)
    if kind == "recording":
        return run_recording(seed, engine, tmp)
    return run_file(kind, seed, engine, tmp)


def worker(case_file: str, start: int, end: int) -> None:
    cases = json.loads(Path(case_file).read_text())
    out = sys.stdout
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(start, end):
            out.write(f"start {i}\n")
            out.flush()
            r = run_one(cases[i], Path(tmp))
            out.write(f"done {i} {json.dumps(r)}\n")
            out.flush()


# --- the driver: workers in processes, restarted after a crash or a hang --------------------------------------

class _Lines:
    def __init__(self, fd: int):
        self.fd, self.buf = fd, b""

    def get(self, timeout: float):
        """The next line, None on timeout, b'' at the end of the stream."""
        deadline = time.monotonic() + timeout
        while b"\n" not in self.buf:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.fd], [], [], left)[0]:
                return None
            chunk = os.read(self.fd, 65536)
            if not chunk:
                return b""
            self.buf += chunk
        line, self.buf = self.buf.split(b"\n", 1)
        return line


def _drive(case_file: str, start: int, end: int, timeout: float, results: dict, failures: list, log: Path,
           tick) -> None:
    i = start
    while i < end:
        with open(log, "wb") as err:
            proc = subprocess.Popen([sys.executable, str(HERE), "--worker", case_file, str(i), str(end)],
                                    stdout=subprocess.PIPE, stderr=err, stdin=subprocess.DEVNULL)
        lines = _Lines(proc.stdout.fileno())
        current = None
        startup = 120.0  # importing locotest on a loaded machine
        while True:
            line = lines.get(timeout if current is not None else startup)
            if line is None:
                proc.kill()
                proc.wait()
                failures.append(dict(case=current if current is not None else i, what="hang",
                                     detail=f"no answer in {timeout:g} s", stderr=_tail(log)))
                if current is not None:
                    results[current] = "hang"
                    tick()
                i = (current if current is not None else i) + 1
                break
            if line == b"":
                rc = proc.wait()
                if current is not None:
                    sig = -rc if rc < 0 else None
                    what = f"signal {signal.Signals(sig).name}" if sig else f"exit status {rc}"
                    failures.append(dict(case=current, what="crash", detail=what, stderr=_tail(log)))
                    results[current] = "crash"
                    tick()
                    i = current + 1
                elif rc != 0:
                    failures.append(dict(case=i, what="crash", detail=f"worker exit {rc} before the case",
                                         stderr=_tail(log)))
                    i += 1
                else:
                    i = end
                break
            word, _, rest = line.decode().partition(" ")
            if word == "start":
                current = int(rest)
            elif word == "done":
                idx, _, answer = rest.partition(" ")
                results[int(idx)] = json.loads(answer)
                current = None
                tick()
                i = int(idx) + 1
        proc.stdout.close()


def _tail(path: Path, n: int = 2000) -> str:
    try:
        return path.read_bytes()[-n:].decode(errors="replace")
    except OSError:
        return ""


def make_cases(n: int, kinds, engines, seed0: int = 0) -> list:
    """About n cases: seeds of each kind in turn, every seed on every engine."""
    per = max(1, n // (len(kinds) * len(engines)))
    return [[k, seed0 + s, e] for s in range(per) for k in kinds for e in engines]


def fuzz(cases: list, workers: int = 2, timeout: float = 60.0, progress: bool = True) -> dict:
    """Runs the cases; returns the summary (see main)."""
    results: dict[int, str] = {}
    failures: list[dict] = []
    done = [0]
    lock = threading.Lock()
    t0 = time.monotonic()

    def tick():
        with lock:
            done[0] += 1
            if progress and (done[0] % 100 == 0 or done[0] == len(cases)):
                print(f"  {done[0]}/{len(cases)} cases, {time.monotonic() - t0:.0f} s", file=sys.stderr, flush=True)

    with tempfile.TemporaryDirectory() as tmp:
        case_file = str(Path(tmp) / "cases.json")
        Path(case_file).write_text(json.dumps(cases))
        workers = max(1, min(workers, len(cases)))
        bounds = [(len(cases) * k // workers, len(cases) * (k + 1) // workers) for k in range(workers)]
        threads = [threading.Thread(target=_drive, args=(case_file, a, b, timeout, results, failures,
                                                         Path(tmp) / f"worker{k}.log", tick))
                   for k, (a, b) in enumerate(bounds)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    # answers that are defects, and files the engines disagree on
    for i, r in results.items():
        if r.startswith("unexpected"):
            failures.append(dict(case=i, what="unexpected", detail=r))
    by_file = defaultdict(dict)
    for i, r in results.items():
        kind, seed, engine = cases[i]
        # a recording case's file is of its own engine's walk: no two engines read the same file
        if kind not in ("api", "recording") and r not in ("crash", "hang"):
            by_file[kind, seed][engine] = r.split(" ")[0]
    for (kind, seed), per in by_file.items():
        if len(set(per.values())) > 1:
            first = next(i for i, c in enumerate(cases) if c[0] == kind and c[1] == seed)
            failures.append(dict(case=first, what="disagreement",
                                 detail=", ".join(f"{e}: {results[j]}" for j, c in enumerate(cases)
                                                  if c[0] == kind and c[1] == seed for e in [c[2]])[:600]))
    count = Counter()
    per_engine = defaultdict(Counter)
    for i, c in enumerate(cases):
        per_engine[c[2]][c[0]] += 1
        r = results.get(i, "missing")
        count[r.split(" ")[0] if not r.startswith("api") else "api"] += 1
    kinds_of = Counter(f["what"] for f in failures)
    return dict(cases=len(cases), seconds=round(time.monotonic() - t0, 1), answers=dict(count),
                per_engine={e: dict(v) for e, v in per_engine.items()},
                crashes=kinds_of["crash"], hangs=kinds_of["hang"], unexpected=kinds_of["unexpected"],
                disagreements=kinds_of["disagreement"],
                failures=[dict(f, input=cases[f["case"]]) for f in failures])


def describe(case) -> str:
    kind, seed, engine = case
    return f"{kind}:{seed}:{engine}"


def save_inputs(summary: dict, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for f in summary["failures"]:
        kind, seed, engine = f["input"]
        name = f"{f['what']}-{kind}-{seed}-{engine}"
        if kind == "api":
            (out / f"{name}.json").write_text(json.dumps(api_program(seed, engine)))
        elif kind == "recording":
            data, log = recording_case(seed, engine)
            (out / f"{name}.npz").write_bytes(data)
            (out / f"{name}.txt").write_text(f"{f}\nmutations: {log}\n")
        else:
            text, log, use = file_case(kind, seed)
            (out / f"{name}.json").write_bytes(text)
            (out / f"{name}.txt").write_text(f"{f}\nmutations: {log}\nused as: {use}\n")
    (out / "summary.json").write_text(json.dumps(summary, indent=1))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", type=int, default=1000, help="about this many cases, split over kinds and engines")
    p.add_argument("--seed", type=int, default=0, help="first seed of each kind")
    p.add_argument("--kinds", default=",".join(KINDS))
    p.add_argument("--engines", default="all")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--timeout", type=float, default=60.0, help="seconds a case may take before it is a hang")
    p.add_argument("--out", default=None, help="folder for failing inputs and summary.json")
    p.add_argument("--replay", default=None, metavar="KIND:SEED:ENGINE", help="run one case in this process")
    p.add_argument("--worker", nargs=3, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.worker:
        worker(a.worker[0], int(a.worker[1]), int(a.worker[2]))
        return 0
    import locotest
    if a.replay:
        kind, seed, engine = a.replay.split(":")
        if kind == "recording":
            data, log = recording_case(int(seed), engine)
            print(f"mutations: {log}; {len(data)} bytes")
        elif kind != "api":
            text, log, use = file_case(kind, int(seed))
            print(f"mutations: {log}; used as {use}; {len(text)} bytes")
        else:
            print(json.dumps(api_program(int(seed), engine)))
        with tempfile.TemporaryDirectory() as tmp:
            print(run_one([kind, int(seed), engine], Path(tmp)))
        return 0
    engines = locotest.engines() if a.engines == "all" else a.engines.split(",")
    kinds = a.kinds.split(",")
    cases = make_cases(a.cases, kinds, engines, a.seed)
    print(f"fuzz: {len(cases)} cases ({', '.join(kinds)}) on {', '.join(engines)}, {a.workers} workers",
          file=sys.stderr)
    s = fuzz(cases, workers=a.workers, timeout=a.timeout)
    print(f"cases: {s['cases']} in {s['seconds']} s; per engine: "
          + "; ".join(f"{e} {sum(v.values())} ({', '.join(f'{k} {n}' for k, n in v.items())})"
                      for e, v in s["per_engine"].items()))
    print(f"answers: {s['answers']}")
    print(f"crashes: {s['crashes']}, hangs: {s['hangs']}, unexpected errors: {s['unexpected']}, "
          f"disagreements: {s['disagreements']}")
    for f in s["failures"]:
        print(f"  {f['what']}: {describe(f['input'])} ({f['detail']})  replay: python tools/fuzz.py --replay "
              f"{describe(f['input'])}")
        if f.get("stderr"):
            print("    stderr: " + f["stderr"].strip().replace("\n", "\n    ")[-600:])
    if a.out:
        save_inputs(s, Path(a.out))
        print(f"inputs and summary: {a.out}")
    return 1 if s["failures"] else 0


if __name__ == "__main__":
    sys.exit(main())
