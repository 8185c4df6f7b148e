"""Rendering cost: frames per second of ``locotest.render`` at 640x480 for one and for four characters,
rendering only and rendering with H.264 encoding, every row measured in this one run (docs/results.md,
section 'render').

    .venv/bin/python benchmarks/render.py                   # print the table
    .venv/bin/python benchmarks/render.py --markdown        # also write it into docs/results.md
"""
import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import locotest
from locotest import render, results


def walks(engines, seconds):
    recs = []
    for e in engines:
        w = locotest.World(e)
        c = w.add_character("instant", controller="normal")
        rec = w.record(c, hz=30)
        w.run(seconds)
        recs.append(rec)
    return recs


def rate(fn, frames, repeats):
    """Median frames per second over the repeats."""
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(frames / (time.perf_counter() - t))
    return statistics.median(out)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=60, help="frames per timed render")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--markdown", nargs="?", const="docs/results.md", default=None, metavar="FILE",
                   help="also write the table into the 'render' section of this results file")
    a = p.parse_args(argv)
    engines = locotest.engines()
    four = (engines * 4)[:4]
    fps = 30.0
    span = a.frames / fps
    recs = walks(sorted(set(four)), 1.0 + span)
    by_engine = {r.engine: r for r in recs}
    one = [by_engine["ode" if "ode" in by_engine else four[0]]]
    quad = [by_engine[e] for e in four]
    cases = [("1 character", one, "side"), ("4 characters, one scene", quad, "overlay"),
             ("4 characters, 4 panels", quad, "side")]
    kw = dict(width=a.width, height=a.height, fps=fps, start=1.0, end=1.0 + span)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, rs, layout in cases:
            draw = lambda: sum(1 for _ in render.render_frames(rs, layout=layout, **kw))  # noqa: E731
            enc = lambda: render.render_video(rs, Path(tmp) / "v.mp4", layout=layout, **kw)  # noqa: E731
            draw()  # warm: scene compilation, shader set-up
            rows.append((name, layout, rate(draw, a.frames, a.repeats), rate(enc, a.frames, a.repeats)))
    base = rows[0][2]
    gl = os.environ.get("MUJOCO_GL", "egl")
    lines = [results.stamp(locotest.build_info(), results.machine()), "",
             f"Rendering at {a.width}x{a.height} (`locotest.render`, MuJoCo {_mujoco_version()} over MUJOCO_GL={gl}, "
             f"Mesa's software rasteriser, no multisampling, shadows on), {a.frames} frames a run, median of "
             f"{a.repeats} runs; the four characters are {', '.join(four)}. Measured by "
             "`.venv/bin/python benchmarks/render.py --markdown`.", "",
             "| picture | layout | frames/s, rendered | frames/s, rendered + H.264 | x 1 character |",
             "|---|---|---:|---:|---:|"]
    for name, layout, r, e in rows:
        lines.append(f"| {name} | {layout} | {r:.1f} | {e:.1f} | {r / base:.2f} |")
    table = "\n".join(lines) + "\n"
    print(table)
    if a.markdown:
        path = results.write_section("render", table, a.markdown)
        print(f"results: {path} (section 'render')", file=sys.stderr)


def _mujoco_version():
    import mujoco
    return mujoco.__version__


if __name__ == "__main__":
    main()
