"""``locotest bench``: median wall time of one step per engine and character count, printed as a table
of ratios measured side by side in one run, and written to JSON for tracking."""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from . import World, build_info, engines as available_engines


def _world(engine, character, n, style="normal"):
    w = World(engine=engine)
    side = int(np.ceil(np.sqrt(n)))
    for i in range(n):
        w.add_character(character, controller=style, offset=((i % side) * 3.0, 0.0, (i // side) * 3.0))
    return w


def time_steps(engine: str, character: str, n: int, steps: int, repeats: int) -> list[float]:
    w = _world(engine, character, n)
    w.step(200)
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        w.step(steps)
        out.append((time.perf_counter() - t0) / steps)
    return out


def main(a) -> dict:
    engines = available_engines() if a.engines in ("all", "", None) else a.engines.split(",")
    counts = [int(x) for x in a.characters.split(",")]
    print(f"build: {build_info()}")
    rows = []
    for e in engines:
        one = None
        for n in counts:
            t = time_steps(e, a.character, n, max(10, a.steps // max(1, n // 10 or 1)), a.repeats)
            med = float(np.median(t))
            if n == 1:
                one = med
            rows.append(dict(engine=e, characters=n, us_per_step=med * 1e6, us_per_character=med * 1e6 / n,
                             scaling=(med / (n * one)) if one else float("nan"), steps_per_second=1.0 / med))
    print(f"{'engine':<10} {'chars':>5} {'us/step':>10} {'us/char':>9} {'n-char/(n x 1)':>15} {'steps/s':>9}")
    for r in rows:
        print(f"{r['engine']:<10} {r['characters']:>5} {r['us_per_step']:>10.1f} {r['us_per_character']:>9.1f} "
              f"{r['scaling']:>15.3f} {r['steps_per_second']:>9.0f}")
    result = dict(build=build_info(), rows=rows, cores=os.cpu_count())
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(result, indent=1))
    return result
