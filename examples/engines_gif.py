"""The README's picture in motion: the normal walk on every engine of the registry, side by side, as a GIF.

    .venv/bin/python examples/engines_gif.py                  # docs/images/walk_all_engines.gif
    .venv/bin/python examples/engines_gif.py --engines ode,bullet --out /tmp/two.gif

Engines come from ``locotest.engines()``, so an engine added later (a plugin, a new adapter) is in the
picture when this runs again.
"""
import argparse
from pathlib import Path

import locotest
from locotest.render import render_video


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--engines", default="all", help="comma-separated engines (default: every engine built)")
    p.add_argument("--style", default="normal")
    p.add_argument("--character", default="instant")
    p.add_argument("--start", type=float, default=3.0, help="first instant shown (s)")
    p.add_argument("--seconds", type=float, default=3.0, help="length of the clip (s)")
    p.add_argument("--fps", type=float, default=12.0)
    p.add_argument("--panel", default="240x220", help="size of one engine's panel, WxH")
    p.add_argument("--out", default="docs/images/walk_all_engines.gif")
    a = p.parse_args(argv)
    engines = locotest.engines() if a.engines == "all" else [e.strip() for e in a.engines.split(",") if e.strip()]
    recs = []
    for e in engines:
        w = locotest.World(e)
        c = w.add_character(a.character, controller=a.style)
        rec = w.record(c, hz=30)
        w.run(a.start + a.seconds)
        recs.append(rec)
    pw, ph = (int(v) for v in a.panel.split("x"))
    from locotest.render import _grid
    cols, rows = _grid(len(recs))
    v = render_video(recs, Path(a.out), width=cols * pw, height=rows * ph, fps=a.fps, start=a.start,
                     end=a.start + a.seconds, progress=True)
    size = Path(a.out).stat().st_size
    print(f"gif: {a.out} ({', '.join(engines)}; {v.frames} frames, {v.width}x{v.height}, {size / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
