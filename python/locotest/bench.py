"""``locotest bench``: the cost of a step, measured side by side in one run, against the bare engine.

For each engine, character count and thread count, three worlds of the same walk are built: one capture
pass records every joint torque the controllers apply; then the walk with its controllers and a *bare*
world without controllers that replays those torques. The bare world does the same bodies, contacts and
solver work (its final state must hash equal to the controlled one) and no control: it is the floor. All
the worlds of an engine are timed in turns, a slice each per round, so that drift on a shared machine hits
every row alike; ratios are medians of per-round ratios. ``--callgrind`` adds instructions per step
(valgrind), split into engine, controller and the rest. The command line is :mod:`locotest.cli.bench`, the
tables and the results section :mod:`locotest.report.bench`; the performance issues' targets are checked
against a stored run by ``benchmarks/targets.py``.
"""
from __future__ import annotations

import gc
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import World, _core


def _crowd(engine, character, n, threads, controller="normal", dt=0.0005):
    """A world of n walking characters 3 m apart on a square grid (they never touch)."""
    w = World(engine=engine, dt=dt, threads=threads)
    side = int(np.ceil(np.sqrt(n)))
    for i in range(n):
        w.add_character(character, controller=controller, offset=((i % side) * 3.0, 0.0, (i // side) * 3.0))
    return w


def _time(w, steps: int, cpu: list | None = None) -> float:
    """Wall seconds per step of `steps` steps; the process's CPU seconds per step go to `cpu` when given."""
    c0, t0 = time.process_time(), time.perf_counter()
    w.step(steps)
    t = (time.perf_counter() - t0) / steps
    if cpu is not None:
        cpu.append((time.process_time() - c0) / steps)
    return t


PD_COST_POINTS = (("explicit", 0.0005), ("stable", 0.0005), ("stable", 0.002), ("stable", 1 / 240), ("stable", 1 / 120),
                  ("engine", 0.0005), ("engine", 1 / 240), ("engine", 1 / 120))


def pd_cost(engine: str, character: str = "instant", seconds: float = 2.0, repeats: int = 3,
            points=PD_COST_POINTS) -> list[dict]:
    """The cost per simulated second of each PD mode and time step (docs/controller.md#pd-modes), side by side
    in one run on one core: the normal walk of one character, the median of ``repeats`` timings of
    ``seconds`` simulated seconds after a warm-up. Each row: wall seconds per simulated second, µs per physics
    step (controller and stable PD included), the characters that would run in real time on one core at that
    cost (1 / the cost; NaN where the walk fell or blew up before the timing ended, since a fallen walk's steps
    cost less), and the ratio to explicit at 0.5 ms. A mode the engine refuses gets no row."""
    rows = []
    for pd, dt in points:
        try:
            w = World(engine=engine, dt=dt, threads=1)
            w.add_character(character, controller="normal", pd=pd)
        except ValueError:
            continue
        walked = True
        times = []
        try:
            w.step(max(1, int(round(0.2 / dt))))
            n = max(1, int(round(seconds / dt)))
            for _ in range(repeats):
                times.append(_time(w, n))
            walked = not w.fallen(0)
        except _core.SimulationDivergedError:
            walked = False
        per_step = float(np.median(times)) if times else float("nan")
        per_second = per_step / dt
        rows.append(dict(engine=engine, pd=pd, dt=dt, us_per_step=per_step * 1e6, wall_per_simulated_second=per_second,
                         walked=walked, realtime_characters=(1.0 / per_second) if walked and per_second > 0
                         else float("nan")))
    base = next((r for r in rows if r["pd"] == "explicit" and r["dt"] == 0.0005), None)
    for r in rows:
        r["over_explicit"] = (r["wall_per_simulated_second"] / base["wall_per_simulated_second"]) if base else float("nan")
    return rows


def steps_per_slice(n: int, steps: int) -> int:
    """Steps per timed slice for n characters: `steps` for one, fewer for many, never under 100 (a world
    steps each character a block of steps in a row; a block that short would measure something else)."""
    return max(100, steps // max(1, n))


def measure_engine(engine: str, character: str, counts, thread_counts, steps: int, repeats: int,
                   warmup: int = 200, style: str = "normal", dt: float = 0.0005) -> list[dict]:
    """Rows for one engine: for every (characters, threads), our step and the bare engine's (seconds).

    All the worlds are built first and then timed in turns, one slice each per round, for `repeats`
    rounds (ours and bare in alternating order): drift on a shared machine then hits every row alike, and
    each ratio (ours / bare, n / (n x 1), the threaded speed-up) is the median of ratios within a round.

    A step's cost changes along the walk (contacts come and go: PhysX's step costs 79 to 98 us at different
    moments of the same bipv3 walk), and a crowd's slices are shorter than one character's, so n / (n x 1)
    compares each crowd with a one-character world of its own that is stepped over the same steps of the
    walk, in the same round, just after it."""
    worlds = {}
    for n in counts:
        per = steps_per_slice(n, steps)
        total = warmup + per * repeats
        cap = _crowd(engine, character, n, threads=1, controller=style, dt=dt)
        for c in range(n):
            cap.capture_torques(c, total)
        cap.step(total)
        torques = [cap.captured_torques(c) for c in range(n)]
        del cap
        for t in thread_counts:
            ours = _crowd(engine, character, n, t, controller=style, dt=dt)
            # the crowd's one-character match: the same walk, stepped over the same steps
            ref = _crowd(engine, character, 1, 1, controller=style, dt=dt) if n > 1 else None
            try:
                bare = _crowd(engine, character, n, t, controller=None, dt=dt)
            except RuntimeError as e:
                # PhysX: a process holds at most about 1,000 scenes (a pthread key each), so a crowd of 1,000
                # in worlds of their own has no bare twin beside it; the row keeps its other figures
                if "thread-local key" not in str(e):
                    raise
                bare = None
            if bare is None:
                gc.collect()  # the worlds of the twin made before the refusal
            for c in range(n if bare is not None else 0):
                bare.replay_torques(c, torques[c])
            for w in (ours, bare, ref):
                if w is not None:
                    w.step(warmup)
            worlds[n, t] = (ours, bare, ref, per)
    times = {key: ([], [], []) for key in worlds}
    cpu = {key: ([], []) for key in worlds}  # CPU seconds per step of ours and of its one-character match
    for r in range(repeats):
        for key, (ours, bare, ref, per) in worlds.items():
            # which of the pair goes first alternates, so that neither is always timed just after the other
            pair = ((ours, times[key][0]), (bare, times[key][1]))
            for w, out in (pair if r % 2 == 0 else pair[::-1]):
                if w is None:
                    out.append(float("nan"))
                    continue
                out.append(_time(w, per, cpu[key][0] if w is ours else None))
                if w is ours and ref is not None:
                    times[key][2].append(_time(ref, per, cpu[key][1]))
    rows = []
    for (n, t), (ours, bare, ref, per) in worlds.items():
        to, tb = np.array(times[n, t][0]), np.array(times[n, t][1])
        row = dict(engine=engine, characters=n, threads=ours.threads, steps_per_slice=per,
                   us_per_step=float(np.median(to)) * 1e6, bare_us_per_step=float(np.median(tb)) * 1e6,
                   over_bare=float(np.median(to / tb)),
                   same_motion=None if bare is None else ours.state_hash() == bare.state_hash(),
                   repeats_us=(to * 1e6).tolist(), bare_repeats_us=(tb * 1e6).tolist())
        row["control_us_per_step"] = row["us_per_step"] - row["bare_us_per_step"]
        row["steps_per_second"] = 1e6 / row["us_per_step"]
        row["us_per_character"] = row["us_per_step"] / n
        # per round: this row against its one character over the same steps, and against one thread
        if ref is not None:
            # in CPU time: a crowd's slice lasts seconds and its match's milliseconds, and on a shared machine
            # the short one often gets a whole core where the long one gets its share (wall-time ratios of 2.0
            # with a third process running); the wall-time ratio is kept beside it
            tr = np.array(times[n, t][2])
            co, cr = np.array(cpu[n, t][0]), np.array(cpu[n, t][1])
            row["one_us_per_step"] = float(np.median(tr)) * 1e6
            row["scaling"] = float(np.median(co / (n * cr)))
            row["scaling_wall"] = float(np.median(to / (n * tr)))
        else:
            row["one_us_per_step"] = row["us_per_step"]
            row["scaling"] = row["scaling_wall"] = 1.0
        row["thread_speedup"] = float(np.median(np.array(times[n, 1][0]) / to)) if (n, 1) in times else float("nan")
        rows.append(row)
    return rows


def python_engine_class(engine: str):
    """The engine class and option declarations of an engine written in Python that offers a bare library loop
    (``start_recording`` / ``bare_replay``): drake (the package's) and mujoco-python (the repository's example,
    registered by ``--with-registered``); None for any other engine."""
    if engine == "drake":
        from .drake_engine import OPTIONS, DrakeEngine
        return DrakeEngine, OPTIONS
    if engine == "mujoco-python":
        import importlib.util
        # the repository's example (cli.terrain names the same file for its runs)
        PYTHON_ENGINE = Path("examples") / "python_engine" / "mujoco_python.py"
        mod = sys.modules.get("locotest_mujoco_python")
        if mod is None:
            if not PYTHON_ENGINE.is_file():
                return None  # the example lives in the repository: run from its root
            spec = importlib.util.spec_from_file_location("locotest_mujoco_python", PYTHON_ENGINE)
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)
            sys.modules["locotest_mujoco_python"] = mod
        return mod.MujocoPythonEngine, mod.OPTIONS
    return None


def python_share(engine: str, character: str = "bipv3", steps: int = 500, repeats: int = 5, warmup: int = 200,
                 style: str = "normal", dt: float = 0.0005) -> dict | None:
    """Where the step of an engine written in Python goes: one walking character, timed in rounds of `steps`.

    Each round times our step (``World.step``: controller, the C++ side of the engine interface and the
    engine's Python methods), the time spent inside the engine's interface methods (``add_joint_torques``,
    ``step``, ``read_bodies``, ``contacts``: its Python and the library calls it makes) and then the *bare
    library loop* over the same steps (``bare_replay``: the library stepped again from the round's first state
    with the recorded forces alone, e.g. pydrake's discrete update per step, no read-out; it must end in the
    same state). ``python_share`` = (interface time - bare loop) / our step: the part of a step that is the
    engine's Python and its conversions, not the library's work nor the controller. Medians over the rounds.
    None for an engine without a bare loop (:func:`python_engine_class`)."""
    found = python_engine_class(engine)
    if found is None:
        return None
    cls, options = found
    from .registry import register_engine, unregister_engine
    made = []
    methods = ("add_joint_torques", "step", "read_bodies", "contacts")

    class Timed(cls):
        interface_s = 0.0

    for m in methods:
        def wrap(self, *a, _orig=getattr(cls, m)):
            t0 = time.perf_counter()
            try:
                return _orig(self, *a)
            finally:
                self.interface_s += time.perf_counter() - t0
        setattr(Timed, m, wrap)

    def factory(o):
        made.append(Timed(o))
        return made[-1]

    name = f"scratch-{engine}-python-share"
    register_engine(name, factory, options=options, replace=True)
    try:
        w = World(engine=name, dt=dt, threads=1)
        w.add_character(character, controller=style)
        w.step(warmup)
        eng = made[-1]
        ours, inside, bare, same = [], [], [], []
        for _ in range(repeats):
            eng.start_recording()
            i0 = eng.interface_s
            t0 = time.perf_counter()
            w.step(steps)
            ours.append((time.perf_counter() - t0) / steps)
            inside.append((eng.interface_s - i0) / steps)
            b, ok = eng.bare_replay()
            bare.append(b)
            same.append(ok)
        ours, inside, bare = np.array(ours), np.array(inside), np.array(bare)
        return dict(engine=engine, character=character, steps=steps, repeats=repeats,
                    us_per_step=float(np.median(ours)) * 1e6, interface_us_per_step=float(np.median(inside)) * 1e6,
                    bare_loop_us_per_step=float(np.median(bare)) * 1e6,
                    over_bare_loop=float(np.median(ours / bare)),
                    python_share=float(np.median((inside - bare) / ours)),
                    same_motion=all(same))
    finally:
        unregister_engine(name)


_HOST_SCRIPT = """
import sys, time
from locotest import bench
w = bench._crowd({engine!r}, {character!r}, 1, 1)
w.step(200)
print("ready", flush=True)
sys.stdin.readline()
t0 = time.perf_counter()
w.step({steps})
print(time.perf_counter() - t0, flush=True)
"""


def _processes_time(engine: str, character: str, steps: int, k: int) -> list[float]:
    """k processes, each stepping one character `steps` steps, started together: each one's stepping time."""
    script = _HOST_SCRIPT.format(engine=engine, character=character, steps=steps)
    procs = [subprocess.Popen([sys.executable, "-c", script], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              text=True) for _ in range(k)]
    try:
        for p in procs:
            if p.stdout.readline().strip() != "ready":
                raise RuntimeError(f"bench: a host-baseline process for {engine!r} did not start")
        for p in procs:
            p.stdin.write("go\n")
            p.stdin.flush()
        times = [float(p.stdout.readline()) for p in procs]
        for p in procs:
            p.wait(timeout=60)
        return times
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()


def host_speedup(engine: str, character: str = "bipv3", steps: int = 4000, k: int = 2) -> float:
    """What the host gives k plain processes at this moment: k processes each stepping the same one-character
    walk as one process alone, started together; k x (time alone) / (mean time of the k). A thread speed-up
    is read against this figure (on a shared machine it is often well under k)."""
    alone = _processes_time(engine, character, steps, 1)[0]
    together = _processes_time(engine, character, steps, k)
    return float(k * alone / np.mean(together))


# the engine calls a step makes, counted with everything below them (collision, solver, integration), as
# each engine declares them (engine_info()["profile_entry_points"]); the small state getters and setters of
# the adapters are left in "rest"
def engine_entry_points(engines) -> tuple[str, ...]:
    names = sorted({f for e in engines for f in _core.engine_info(e)["profile_entry_points"]})
    # callgrind prints a C function as "???:name " and a C++ method as "Class::name(args)"
    return tuple(rf"\?\?\?:{re.escape(n)} " if "::" not in n else rf"{re.escape(n)}\(" for n in names)


_CG_SCRIPT = """
import locotest
w = locotest.World({engine!r}, threads=1)
c = w.add_character({character!r}, controller="normal")
w.step({warmup})
w.step({steps})
"""


def callgrind(engine: str, character: str = "bipv3", steps: int = 2000, warmup: int = 200) -> dict | None:
    """Instructions per step (valgrind callgrind, counted inside World::advance only), split into the
    engine (the adapter's step and everything below it), the controller (compute and post_step) and the
    rest (state mirror, torque application, bookkeeping). None when valgrind is not installed."""
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cg.out"
        script = _CG_SCRIPT.format(engine=engine, character=character, warmup=warmup, steps=steps)
        # count only inside the stepping loop, and only after the warm-up call's steps
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                        "--toggle-collect=locotest::World::advance(*", sys.executable, "-c", script],
                       check=True, capture_output=True)
        text = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", str(out)],
                              check=True, capture_output=True, text=True).stdout
    total = None
    parts = {"engine": 0, "controller": 0}
    entry_points = engine_entry_points([engine])
    for line in text.splitlines():
        m = re.match(r"\s*([\d,]+)\s+(?:\([^)]*\)\s+)?(.*)$", line)
        if not m:
            continue
        ir, name = int(m.group(1).replace(",", "")), m.group(2)
        if "PROGRAM TOTALS" in name:
            total = ir
        elif any(re.search(p, name) for p in entry_points):
            parts["engine"] += ir
        elif "WalkController::compute(" in name or "WalkController::post_step(" in name:
            parts["controller"] += ir
    if total is None:
        return None
    n = warmup + steps
    per = {k: v / n for k, v in parts.items()}
    per["total"] = total / n
    per["rest"] = per["total"] - per["engine"] - per["controller"]
    return per


def rss_bytes() -> int:
    """Resident set size of this process (Linux /proc), bytes."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def virtual_bytes() -> int:
    """Virtual memory size of this process (Linux /proc), bytes: every mapping, touched or not."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")


def heap_in_use() -> int | None:
    """Bytes the C allocator has handed out and not taken back (glibc mallinfo2, every arena); None
    where that call is missing. Unlike RSS it does not hide reuse of memory freed earlier."""
    import ctypes

    class MallInfo2(ctypes.Structure):
        _fields_ = [(name, ctypes.c_size_t) for name in
                    ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks",
                     "keepcost")]

    try:
        f = ctypes.CDLL(None).mallinfo2
    except (OSError, AttributeError):
        return None
    f.restype = MallInfo2
    m = f()
    return int(m.uordblks + m.hblkhd)


_MEMORY_SCRIPT = """
import json, sys
from locotest import bench
print(json.dumps(bench._memory_here({engine!r}, {character!r}, {n})))
"""


def _memory_here(engine: str, character: str, n: int) -> dict:
    w = _crowd(engine, character, 1, threads=1)
    w.step(10)
    rss, heap, vm = rss_bytes(), heap_in_use(), virtual_bytes()
    big = _crowd(engine, character, n, threads=1)
    big.step(10)
    out = dict(rss_per_character=(rss_bytes() - rss) / n, virtual_per_character=(virtual_bytes() - vm) / n)
    if heap is not None:
        out["heap_per_character"] = (heap_in_use() - heap) / n
    del big
    # a crowd in one engine world (shared_world=True): what each further character adds there
    rss, heap = rss_bytes(), heap_in_use()
    crowd = World(engine=engine, dt=0.0005, shared_world=True)
    side = int(np.ceil(np.sqrt(n)))
    for i in range(n):
        crowd.add_character(character, controller="normal", offset=((i % side) * 3.0, 0.0, (i // side) * 3.0))
    crowd.step(10)
    out["shared_rss_per_character"] = (rss_bytes() - rss) / n
    if heap is not None:
        out["shared_heap_per_character"] = (heap_in_use() - heap) / n
    return out


def memory_per_character(engine: str, character: str, n: int = 100) -> dict:
    """Memory a walking character adds to a world (bytes), over adding n of them in a fresh process (so
    that memory freed by earlier runs cannot hide it): RSS growth / n, allocator bytes in use / n (every
    block handed out, touched or not: what an engine allocates) and virtual size growth / n."""
    script = _MEMORY_SCRIPT.format(engine=engine, character=character, n=n)
    out = subprocess.run([sys.executable, "-c", script], check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def soak(engine: str, character: str, seconds: float) -> dict:
    """Steps one walking character for `seconds` of wall time; RSS and allocator bytes in use at the start
    and the end (no recording runs, so nothing is expected to grow)."""
    w = _crowd(engine, character, 1, threads=1)
    w.step(2000)
    start, heap_start = rss_bytes(), heap_in_use()
    t0 = time.perf_counter()
    steps = 0
    while time.perf_counter() - t0 < seconds:
        w.step(2000)
        steps += 2000
    return dict(engine=engine, wall_seconds=time.perf_counter() - t0, steps=steps, rss_start=start, rss_end=rss_bytes(),
                heap_start=heap_start, heap_end=heap_in_use(), fallen=w.fallen(0))


def host_text(row: dict) -> str:
    h = row.get("host_speedup", float("nan"))
    return "–" if h != h else f"{h:.2f}"
