"""Walk a style on an engine for N seconds; print a summary and save a plot.

    python examples/walk.py --engine ode --style normal --character instant --seconds 20 --out out
    python examples/walk.py --style none          # the character as an unactuated ragdoll
"""
from __future__ import annotations

import argparse
from pathlib import Path

import locotest
from locotest import gait


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--engine", default="ode", help=f"one of {', '.join(locotest.engines())}")
    p.add_argument("--style", default="normal", help=f"one of {', '.join(locotest.styles())}, or 'none'")
    p.add_argument("--character", default="instant", help=f"one of {', '.join(locotest.characters())} or a file")
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--dt", type=float, default=0.0005)
    p.add_argument("--out", default="out", help="folder for the plot")
    a = p.parse_args(argv)

    style = None if a.style == "none" else a.style
    w = locotest.World(engine=a.engine, dt=a.dt)
    c = w.add_character(a.character, controller=style)
    rec = w.record(c, hz=30)
    result = w.run(a.seconds, stop_on_fall=False, progress=True)
    summary = gait.summarize(rec, w.controller(c) if style else None, fall_time=result.fell.get(c))
    print(gait.format_summary(summary, engine=a.engine, style=a.style, character=a.character))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"walk_{a.character}_{a.style}_{a.engine}.png"
    gait.plot_walk(rec, summary, path, title=f"{a.character} / {a.style} on {a.engine}")
    print(f"plot: {path}")


if __name__ == "__main__":
    main()
