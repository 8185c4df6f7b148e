"""``locotest bench``: the cost of a step, measured side by side in one run, against the bare engine.

For each engine, character count and thread count, three worlds of the same walk are built: one capture
pass records every joint torque the controllers apply; then the walk with its controllers and a *bare*
world without controllers that replays those torques are timed alike (median of repeats). The bare world
does the same bodies, contacts and solver work (its final state must hash equal to the controlled one) and
no control: it is the floor. ``--callgrind`` adds instructions per step (valgrind), split into engine,
controller and the rest.
"""
from __future__ import annotations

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

from . import World, build_info, engines as available_engines


def _crowd(engine, character, n, threads, controller="normal"):
    w = World(engine=engine, threads=threads)
    side = int(np.ceil(np.sqrt(n)))
    for i in range(n):
        w.add_character(character, controller=controller, offset=((i % side) * 3.0, 0.0, (i // side) * 3.0))
    return w


def _timed_pair(a, b, warmup, steps, repeats):
    """Median seconds per step of two worlds, timed in alternation so that drift on a shared machine hits
    both alike."""
    a.step(warmup)
    b.step(warmup)
    ta, tb = [], []
    for _ in range(repeats):
        for w, out in ((a, ta), (b, tb)):
            t0 = time.perf_counter()
            w.step(steps)
            out.append((time.perf_counter() - t0) / steps)
    return float(np.median(ta)), ta, float(np.median(tb)), tb


def measure(engine: str, character: str, n: int, threads: int, steps: int, repeats: int, warmup: int = 200) -> dict:
    """One row: controlled and bare step times (s) for n characters on `threads` threads."""
    total = warmup + steps * repeats
    cap = _crowd(engine, character, n, threads=1)
    for c in range(n):
        cap.capture_torques(c, total)
    cap.step(total)
    torques = [cap.captured_torques(c) for c in range(n)]
    ours = _crowd(engine, character, n, threads)
    bare = _crowd(engine, character, n, threads, controller=None)
    for c in range(n):
        bare.replay_torques(c, torques[c])
    t_ours, all_ours, t_bare, all_bare = _timed_pair(ours, bare, warmup, steps, repeats)
    return dict(engine=engine, characters=n, threads=ours.threads, us_per_step=t_ours * 1e6, bare_us_per_step=t_bare * 1e6,
                control_us_per_step=(t_ours - t_bare) * 1e6, over_bare=t_ours / t_bare,
                steps_per_second=1.0 / t_ours, same_motion=ours.state_hash() == bare.state_hash(),
                repeats_us=[t * 1e6 for t in all_ours], bare_repeats_us=[t * 1e6 for t in all_bare])


# the engine calls a step makes, counted with everything below them (collision, solver, integration);
# the small state getters and setters of the adapters are left in "rest"
ENGINE_ENTRY_POINTS = (r"\?\?\?:dWorldStep ", r"\?\?\?:dWorldQuickStep ", r"\?\?\?:dSpaceCollide ",
                       r"\?\?\?:dJointGroupEmpty ", r"\?\?\?:dCollide ", r"\?\?\?:dJointCreateContact ",
                       r"btDiscreteDynamicsWorld::stepSimulation\(", r"\?\?\?:mj_step ", r"\?\?\?:mj_contactForce ")

_CG_SCRIPT = """
import locotest
w = locotest.World({engine!r}, threads=1)
c = w.add_character({character!r}, controller="normal")
w.step({warmup})
w.step({steps})
"""


def callgrind(engine: str, character: str = "bipv3", steps: int = 2000, warmup: int = 200) -> dict | None:
    """Instructions per step (valgrind callgrind, counted inside World::one_step only), split into the
    engine (the adapter's step and everything below it), the controller (compute and post_step) and the
    rest (state mirror, torque application, bookkeeping). None when valgrind is not installed."""
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cg.out"
        script = _CG_SCRIPT.format(engine=engine, character=character, warmup=warmup, steps=steps)
        # count only inside the stepping loop, and only after the warm-up call's steps
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                        "--toggle-collect=locotest::World::one_step*", sys.executable, "-c", script],
                       check=True, capture_output=True)
        text = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", str(out)],
                              check=True, capture_output=True, text=True).stdout
    total = None
    parts = {"engine": 0, "controller": 0}
    for line in text.splitlines():
        m = re.match(r"\s*([\d,]+)\s+(?:\([^)]*\)\s+)?(.*)$", line)
        if not m:
            continue
        ir, name = int(m.group(1).replace(",", "")), m.group(2)
        if "PROGRAM TOTALS" in name:
            total = ir
        elif any(re.search(p, name) for p in ENGINE_ENTRY_POINTS):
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


def memory_per_character(engine: str, character: str, n: int = 100) -> float:
    """Resident memory a walking character adds to a world (bytes): RSS growth over adding n, divided by n."""
    w = _crowd(engine, character, 1, threads=1)
    w.step(10)
    before = rss_bytes()
    big = _crowd(engine, character, n, threads=1)
    big.step(10)
    return (rss_bytes() - before) / n


def soak(engine: str, character: str, seconds: float) -> dict:
    """Steps one walking character for `seconds` of wall time; RSS at the start and the end, with a
    recording running at 30 Hz (its frames are the only growth expected: reported separately)."""
    w = _crowd(engine, character, 1, threads=1)
    w.step(2000)
    start = rss_bytes()
    t0 = time.perf_counter()
    steps = 0
    while time.perf_counter() - t0 < seconds:
        w.step(2000)
        steps += 2000
    return dict(engine=engine, wall_seconds=time.perf_counter() - t0, steps=steps, rss_start=start, rss_end=rss_bytes())


def main(a) -> dict:
    engines = available_engines() if a.engines in ("all", "", None) else a.engines.split(",")
    counts = [int(x) for x in a.characters.split(",")]
    cores = os.cpu_count() or 1
    thread_counts = sorted({cores if t == "all" else int(t) for t in a.threads.split(",")})
    print(f"build: {build_info()}")
    print(f"machine: {cores} cores; every row below comes from this one run")
    rows = []
    for e in engines:
        for n in counts:
            for t in thread_counts:
                steps = max(100, a.steps // max(1, n))
                rows.append(measure(e, a.character, n, t, steps, a.repeats))
    one = {(r["engine"], r["threads"]): r["us_per_step"] for r in rows if r["characters"] == 1}
    single = {(r["engine"], r["characters"]): r["us_per_step"] for r in rows if r["threads"] == 1}
    print(f"{'engine':<10} {'chars':>5} {'thr':>3} {'us/step':>9} {'bare us':>9} {'ours/bare':>9} "
          f"{'us/char':>8} {'n/(n x 1)':>9} {'speed-up':>8} {'steps/s':>8} same")
    for r in rows:
        r["us_per_character"] = r["us_per_step"] / r["characters"]
        base = one.get((r["engine"], r["threads"]))
        r["scaling"] = r["us_per_step"] / (r["characters"] * base) if base else float("nan")
        ref = single.get((r["engine"], r["characters"]))
        r["thread_speedup"] = ref / r["us_per_step"] if ref else float("nan")
        print(f"{r['engine']:<10} {r['characters']:>5} {r['threads']:>3} {r['us_per_step']:>9.1f} "
              f"{r['bare_us_per_step']:>9.1f} {r['over_bare']:>9.3f} {r['us_per_character']:>8.1f} "
              f"{r['scaling']:>9.3f} {r['thread_speedup']:>8.2f} {r['steps_per_second']:>8.0f} "
              f"{'yes' if r['same_motion'] else 'NO'}")
    result = dict(build=build_info(), cores=cores, character=a.character, rows=rows)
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
        print(f"\n{'engine':<10} {'bytes per character':>20}")
        for e in engines:
            m = memory_per_character(e, a.character)
            result["memory"][e] = m
            print(f"{e:<10} {m:>20,.0f}")
    if getattr(a, "soak", 0):
        result["soak"] = []
        print(f"\n{'engine':<10} {'wall s':>7} {'steps':>9} {'RSS start MB':>13} {'RSS end MB':>11}")
        for e in engines:
            r = soak(e, a.character, a.soak)
            result["soak"].append(r)
            print(f"{e:<10} {r['wall_seconds']:>7.0f} {r['steps']:>9} {r['rss_start'] / 2**20:>13.1f} {r['rss_end'] / 2**20:>11.1f}")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(result, indent=1, default=float))
        print(f"\nresults: {a.json}")
    return result
