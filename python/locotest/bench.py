"""``locotest bench``: the cost of a step, measured side by side in one run, against the bare engine.

For each engine, character count and thread count, three worlds of the same walk are built: one capture
pass records every joint torque the controllers apply; then the walk with its controllers and a *bare*
world without controllers that replays those torques. The bare world does the same bodies, contacts and
solver work (its final state must hash equal to the controlled one) and no control: it is the floor. All
the worlds of an engine are timed in turns, a slice each per round, so that drift on a shared machine hits
every row alike; ratios are medians of per-round ratios. ``--callgrind`` adds instructions per step
(valgrind), split into engine, controller and the rest; the closing summary checks the targets of the
performance issue against this run.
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

from . import World, _core, build_info, engines as available_engines
from .data import original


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


def _original_cost() -> dict:
    # the original implementation's cost per step (data/original.json): wall time and instructions
    return original()["cost"]


def targets(result: dict) -> list[dict]:
    """The performance issue's targets, each with what this run measured."""
    out = []

    def add(target, measured, met, fmt="{:.3f}"):
        out.append(dict(target=target, measured=fmt.format(measured), value=float(measured), met=bool(met)))

    cost = _original_cost()
    rows = result["rows"]
    by = {(r["engine"], r["characters"], r["threads"]): r for r in rows}
    cg = result.get("callgrind") or {}
    if cg:
        worst = max(v["controller"] for v in cg.values() if v)
        # the target: a quarter of the original's controller, rounded to 32,000
        add("controller instructions/step <= 0.25 x original (32,000)", worst, worst <= 32_000, "{:,.0f}")
    for e, limit in (("ode", 600_000), ("ode-quick", 0.9 * cost["instructions_per_step"]["ode-quick"])):
        if cg.get(e):
            add(f"{e}: instructions/step <= {limit:,.0f}", cg[e]["total"], cg[e]["total"] <= limit, "{:,.0f}")
    for e in ("ode",):
        us = cost["us_per_step"][e]
        r = by.get((e, 1, 1))
        if r:
            add(f"{e}: 1 character, us/step <= 0.85 x original's {us} us", r["us_per_step"],
                r["us_per_step"] <= 0.85 * us, "{:.1f}")
    for r in rows:
        if r["characters"] == 1 and r["threads"] == 1:
            add(f"{r['engine']}: ours / bare engine <= 1.10 (1 character)", r["over_bare"], r["over_bare"] <= 1.10)
    counts = sorted({r["characters"] for r in rows})
    top = max([c for c in counts if c < 1000], default=1)
    if top > 1:
        for r in rows:
            if r["characters"] == top and r["threads"] == 1:
                add(f"{r['engine']}: {top} characters / ({top} x one) <= 1.05", r["scaling"], r["scaling"] <= 1.05)
    for r in rows:
        # a crowd of 1,000 and more in one World step: the per-character cost within 1.10 x one character's
        if r["characters"] >= 1000 and r["threads"] == 1:
            add(f"{r['engine']}: {r['characters']} characters / ({r['characters']} x one) <= 1.10", r["scaling"],
                r["scaling"] <= 1.10)
    mem = result.get("memory") or {}
    for e, m in mem.items():
        worst = max(m.get("heap_per_character", 0.0), m.get("virtual_per_character", 0.0), m["rss_per_character"])
        add(f"{e}: bytes per character <= 1 MB (heap, VM, RSS)", worst / 1e6, worst <= 1e6, "{:.3f} MB")
        if "shared_heap_per_character" in m:
            # allocated bytes only: measured after the worlds of their own are freed, resident size reuses pages
            shared = m["shared_heap_per_character"]
            add(f"{e}: bytes per character in a shared world <= 1 MB (allocated)", shared / 1e6, shared <= 1e6,
                "{:.3f} MB")
    if top > 1:
        for r in rows:
            if r["characters"] == top and r["threads"] > 1:
                host = "" if _host_text(r) == "–" else f" (host: {_host_text(r)})"
                add(f"{r['engine']}: {top} characters, {r['threads']} threads speed-up >= 1.8", r["thread_speedup"],
                    r["thread_speedup"] >= 1.8, "{:.2f}" + host)
    return out


def _host_text(row: dict) -> str:
    h = row.get("host_speedup", float("nan"))
    return "–" if h != h else f"{h:.2f}"


def _crowd_target(t: dict) -> bool:
    # "ENGINE: N characters / (N x one) <= 1.10" with N of 1,000 and more
    m = re.match(r"\S+: (\d+) characters / ", t["target"])
    return bool(m) and int(m.group(1)) >= 1000


def to_markdown(result: dict, section: str = "bench") -> str:
    """The run as Markdown tables (cost per step, instructions, memory, soak, targets). In the ``bench-crowd``
    section only the crowds' targets: the single-character rows there are the crowds' references, and the
    single-character targets are Table 8's."""
    lines = ["| engine | characters | threads | µs/step | bare µs/step | ours / bare | µs/character | n / (n × one) "
             "| thread speed-up | host, plain processes | steps/s |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        lines.append(f"| {r['engine']} | {r['characters']} | {r['threads']} | {r['us_per_step']:.1f} | "
                     f"{r['bare_us_per_step']:.1f} | {r['over_bare']:.3f} | {r['us_per_character']:.1f} | "
                     f"{r['scaling']:.3f} | {r['thread_speedup']:.2f} | {_host_text(r)} | "
                     f"{r['steps_per_second']:.0f} |")
    if result.get("callgrind"):
        lines += ["", "| engine | instructions/step | engine | controller | rest |", "|---|---|---|---|---|"]
        for e, cg in result["callgrind"].items():
            if cg:
                lines.append(f"| {e} | {cg['total']:,.0f} | {cg['engine']:,.0f} | {cg['controller']:,.0f} | "
                             f"{cg['rest']:,.0f} |")
    if result.get("memory"):
        lines += ["", "| engine | resident bytes/character | allocated bytes/character | virtual bytes/character "
                  "| shared world: allocated bytes/character |", "|---|---|---|---|---|"]
        for e, m in result["memory"].items():
            lines.append(f"| {e} | {m['rss_per_character']:,.0f} | {m.get('heap_per_character', float('nan')):,.0f} | "
                         f"{m.get('virtual_per_character', float('nan')):,.0f} | "
                         f"{m.get('shared_heap_per_character', float('nan')):,.0f} |")
    if result.get("soak"):
        lines += ["", "| engine | wall s | physics steps | RSS start (B) | RSS end (B) | heap start (B) | heap end (B) |",
                  "|---|---|---|---|---|---|---|"]
        for r in result["soak"]:
            lines.append(f"| {r['engine']} | {r['wall_seconds']:.0f} | {r['steps']:,} | {r['rss_start']:,} | "
                         f"{r['rss_end']:,} | {r['heap_start'] or 0:,} | {r['heap_end'] or 0:,} |")
    shown = [t for t in result.get("targets") or [] if section != "bench-crowd" or _crowd_target(t)]
    if shown:
        lines += ["", "| target | measured | met |", "|---|---|---|"]
        for t in shown:
            lines.append(f"| {t['target']} | {t['measured']} | {'yes' if t['met'] else '**no**'} |")
    return "\n".join(lines) + "\n"


def command_line(result: dict) -> str:
    """The ``locotest bench`` command that makes a run like this one (from the stored run's fields)."""
    rows = result["rows"]
    counts = sorted({r["characters"] for r in rows})
    threads = sorted({r["threads"] for r in rows})
    engines = sorted({r["engine"] for r in rows})
    parts = ["locotest bench"]
    if engines != sorted(result.get("build", {}).get("engines", engines)):
        parts.append("--engines " + ",".join(engines))
    if counts != [1, 10, 100]:
        parts.append("--characters " + ",".join(map(str, counts)))
    cores = result.get("cores")
    if threads != sorted({1, cores}):
        parts.append("--threads " + ",".join(map(str, threads)))
    if result.get("steps", 2000) != 2000:
        parts.append(f"--steps {result['steps']}")
    if result.get("repeats", 15) != 15:
        parts.append(f"--repeats {result['repeats']}")
    if result.get("callgrind"):
        parts.append("--callgrind")
    if result.get("memory"):
        parts.append("--memory")
    if result.get("soak"):
        parts.append(f"--soak {result['soak'][0]['wall_seconds']:.0f}")
    return " ".join(parts)


SECTION_TITLES = {"bench": "Cost per step (Table 8, `locotest bench`)",
                  "bench-crowd": "Cost per step in large crowds (`locotest bench`)"}


def results_section(result: dict, source: str | None = None, section: str = "bench") -> str:
    """The run as a ``bench`` section of docs/results.md: what ran, on which build and machine, the tables."""
    from .results import stamp
    mach = dict(result.get("machine") or {})
    mach.setdefault("cores", result.get("cores"))
    flags = (f" --section {section}" if section != "bench" else "") + (f" --from {source}" if source else "")
    lines = [f"## {SECTION_TITLES[section]}", "",
             f"Written by `locotest bench --markdown{flags}`, from one run of "
             f"`{command_line(result)}`: {result.get('character', 'bipv3')} normal walk, every character in an "
             "engine world of its own. \"bare\" is the same engine stepping the same walk with the controllers' "
             "torques replayed from a buffer (same final state hash), so `ours / bare` is the cost of the "
             "controller; `n / (n × one)` is the per-character CPU time against that of one character stepped "
             "over the same steps of the walk in the same round (the process's CPU time, all threads: on a shared "
             "machine a long slice and a short one get different shares of a core); the speed-up is one thread "
             "against several, beside what the host gave "
             "as many plain processes, each stepping one character, just before and after the engine's rounds (on "
             "a shared machine a thread speed-up means something only beside it). The targets are those of the "
             "performance issues" + ("; here only the crowds': the one-character rows are their references, and "
                                     "the one-character targets are Table 8's." if section == "bench-crowd" else "."),
             "",
             stamp(result.get("build", {}), mach), "", to_markdown(result, section).rstrip(), "",
             original_cost_note()]
    return "\n".join(lines)


def original_cost_note() -> str:
    """The original's and the study's cost per step, in a sentence (data/original.json)."""
    o = original()
    us, per = o["cost"]["us_per_step"], o["cost"]["us_per_character"]["ode"]
    ins = o["cost"]["instructions_per_step"]
    return (f"The original on ODE 0.9: {us['ode']} µs per step for one BipV3 with dWorldStep, {us['ode-quick']} µs "
            f"with dWorldQuickStep, {per['10']} and {per['100']} µs per character with 10 and 100; "
            f"{ins['ode']:,} instructions per step on `ode` ({ins['ode-quick']:,} on `ode-quick`, "
            f"{ins['controller']:,} in its controller), relinked on ODE 0.16. The LocoTest study: "
            f"{o['study']['us_per_step_one_character']['ode']:.0f} µs for one character on ODE, "
            f"{'a' if o['study']['threads_gain'] else 'no'} gain from threads.")


def write_results(result: dict, path, source: str | None = None, section: str = "bench"):
    from .results import write_section
    return write_section(section, results_section(result, source, section), path)


def main(a) -> dict:
    if getattr(a, "from_json", None):
        result = json.loads(Path(a.from_json).read_text())
        section = getattr(a, "section", "bench")
        path = write_results(result, a.markdown or "docs/results.md", source=a.from_json, section=section)
        print(f"tables of {a.from_json}: {path} (section '{section}')")
        return result
    # the command line hands lists (cli_args.engine_list, int_list); a script may hand the strings
    def split(v):
        return v.split(",") if isinstance(v, str) else list(v)
    engines = available_engines() if a.engines in ("all", "", None) else split(a.engines)
    counts = [int(x) for x in split(a.characters)]
    cores = os.cpu_count() or 1
    thread_counts = sorted({cores if t == "all" else int(t) for t in split(a.threads)})
    if not counts or min(counts) < 1 or not thread_counts or min(thread_counts) < 1 or a.repeats < 1 or a.steps < 1:
        raise ValueError(f"bench: character counts, thread counts, steps and repeats must each be >= 1; got "
                         f"characters={counts}, threads={thread_counts}, steps={a.steps}, repeats={a.repeats}")
    print(f"build: {build_info()}")
    print(f"machine: {cores} cores; every row below comes from this one run")
    rows = []
    for e in engines:
        k = max(thread_counts)
        # what the host gives k plain processes, just before and just after this engine's rounds
        host = [host_speedup(e, a.character, k=k)] if k > 1 else []
        measured = measure_engine(e, a.character, counts, thread_counts, a.steps, a.repeats)
        host += [host_speedup(e, a.character, k=k)] if k > 1 else []
        for r in measured:
            r["host_speedup"] = float(np.mean(host)) if host and r["threads"] > 1 else float("nan")
            r["host_speedups"] = host if r["threads"] > 1 else []
        rows += measured
    print(f"{'engine':<10} {'chars':>5} {'thr':>3} {'us/step':>9} {'bare us':>9} {'ours/bare':>9} "
          f"{'us/char':>8} {'n/(n x 1)':>9} {'speed-up':>8} {'host':>5} {'steps/s':>8} same")
    for r in rows:
        print(f"{r['engine']:<10} {r['characters']:>5} {r['threads']:>3} {r['us_per_step']:>9.1f} "
              f"{r['bare_us_per_step']:>9.1f} {r['over_bare']:>9.3f} {r['us_per_character']:>8.1f} "
              f"{r['scaling']:>9.3f} {r['thread_speedup']:>8.2f} {_host_text(r):>5} {r['steps_per_second']:>8.0f} "
              f"{'–' if r['same_motion'] is None else 'yes' if r['same_motion'] else 'NO'}")
    if any(r["threads"] > 1 for r in rows):
        print(f"host: what the machine gave {max(thread_counts)} plain processes stepping one character each, "
              "just before and after the engine's rounds (a thread speed-up is read against it)")
    from .results import machine
    result = dict(build=build_info(), cores=cores, machine=machine(), character=a.character, steps=a.steps,
                  repeats=a.repeats, rows=rows)
    if "ode-quick" in engines:
        result["ode_quickstep_rng"] = _core.engine_info("ode-quick")["details"]["quickstep_rng"]
        print(f"ode-quick quickstep RNG: {result['ode_quickstep_rng']}")
    if getattr(a, "callgrind", False):
        result["callgrind"] = {}
        print(f"\n{'engine':<10} {'instr/step':>11} {'engine':>10} {'controller':>11} {'rest':>9}")
        for e in engines:
            cg = callgrind(e, a.character)
            result["callgrind"][e] = cg
            if cg:
                print(f"{e:<10} {cg['total']:>11,.0f} {cg['engine']:>10,.0f} {cg['controller']:>11,.0f} {cg['rest']:>9,.0f}")
    if getattr(a, "memory", False):
        result["memory"] = {}
        print(f"\n{'engine':<10} {'heap bytes/character':>21} {'RSS bytes/character':>20} {'virtual bytes/char':>19} "
              f"{'shared world heap/char':>23}")
        for e in engines:
            m = memory_per_character(e, a.character)
            result["memory"][e] = m
            print(f"{e:<10} {m.get('heap_per_character', float('nan')):>21,.0f} {m['rss_per_character']:>20,.0f} "
                  f"{m.get('virtual_per_character', float('nan')):>19,.0f} "
                  f"{m.get('shared_heap_per_character', float('nan')):>23,.0f}")
    if getattr(a, "soak", 0):
        result["soak"] = []
        print(f"\n{'engine':<10} {'wall s':>7} {'steps':>9} {'RSS start MB':>13} {'RSS end MB':>11} "
              f"{'heap start B':>13} {'heap end B':>11}")
        for e in engines:
            r = soak(e, a.character, a.soak)
            result["soak"].append(r)
            print(f"{e:<10} {r['wall_seconds']:>7.0f} {r['steps']:>9} {r['rss_start'] / 2**20:>13.1f} "
                  f"{r['rss_end'] / 2**20:>11.1f} {r['heap_start'] or 0:>13,} {r['heap_end'] or 0:>11,}")
    result["targets"] = targets(result)
    print(f"\n{'target':<58} {'measured':>12}  met")
    for t in result["targets"]:
        print(f"{t['target']:<58} {t['measured']:>12}  {'yes' if t['met'] else 'NO'}")
    if getattr(a, "markdown", None):
        section = getattr(a, "section", "bench")
        print(f"tables: {write_results(result, a.markdown, section=section)} (section '{section}')")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(result, indent=1, default=float))
        print(f"\nresults: {a.json}")
    return result
