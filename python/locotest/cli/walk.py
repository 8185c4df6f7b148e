"""``locotest walk``: one style on one engine, a summary printed, a plot and a video saved."""
from __future__ import annotations

from pathlib import Path

from .args import character_name, engine_name, float_in, output_folder, style_or_none
from .common import MAX_SECONDS

HELP = "walk one style on one engine, print a summary and save a plot"


def add_arguments(w) -> None:
    import locotest
    w.add_argument("--engine", type=engine_name, default="ode", help=f"one of {', '.join(locotest.engines())}")
    w.add_argument("--style", type=style_or_none, default="normal",
                   help=f"one of {', '.join(locotest.styles())}, a controller file, or none")
    w.add_argument("--character", type=character_name, default="instant")
    w.add_argument("--seconds", type=float_in(0, MAX_SECONDS, low_open=True), default=20.0)
    w.add_argument("--dt", type=float_in(0, 0.1, low_open=True), default=0.0005, help="physics step (s), (0, 0.1]")
    w.add_argument("--pd", choices=("explicit", "stable", "engine"), default="explicit",
                   help="how the controller's PD is integrated (docs/controller.md#pd-modes); 'stable' walks at "
                        "larger steps")
    w.add_argument("--speed", type=float_in(-100, 100), default=None,
                   help="desired forward speed (m/s); default the style's")
    w.add_argument("--step-width", dest="step_width", type=float_in(0, 10), default=None)
    w.add_argument("--cycle-duration", dest="cycle_duration", type=float_in(0.01, 100), default=None,
                   help="step duration (s)")
    w.add_argument("--heading", type=float_in(-1000, 1000), default=None, help="requested heading (rad)")
    w.add_argument("--out", type=output_folder, default="out", help="folder for the plot and the video ('' for none)")
    w.add_argument("--video-seconds", dest="video_seconds", type=float_in(0, 3600), default=6.0,
                   help="length of the MP4 written beside the plot (s; 0 for none)")
    w.add_argument("--quiet", action="store_true")


def run(a) -> None:
    import locotest
    from .. import gait
    from .common import analysis_out
    out = analysis_out(a)  # made before the walk, not after it
    w = locotest.World(engine=a.engine, dt=a.dt)
    c = w.add_character(a.character, controller=None if a.style == "none" else a.style, pd=a.pd)
    ctl = w.controller(c) if a.style != "none" else None
    if ctl is not None:
        for k in ("speed", "step_width", "cycle_duration", "heading"):
            v = getattr(a, k)
            if v is not None:
                setattr(ctl, k, v)
    rec = w.record(c, hz=30)
    res = w.run(a.seconds, progress=not a.quiet)
    s = gait.summarize(rec, ctl, fall_time=res.fell.get(c), physics_steps=res.physics_steps)
    # the character's own name (a file's "name"), not the file's: "tall", not "tall.json"
    name = rec.character_name
    print(gait.format_summary(s, engine=a.engine, style=a.style, character=name))
    if out is not None:
        path = out / f"walk_{Path(a.character).stem}_{Path(a.style).stem}_{a.engine}.png"
        gait.plot_walk(rec, s, path, title=f"{name} / {Path(a.style).stem} on {a.engine}")
        print(f"plot: {path}")
        if a.video_seconds > 0:
            _video(rec, path.with_suffix(".mp4"), a.video_seconds, progress=not a.quiet)


def _video(rec, path: Path, seconds: float, progress: bool) -> None:
    from ..render import render_video
    end = min(float(rec.time[-1]), float(rec.time[0]) + seconds)
    v = render_video(rec, path, start=float(rec.time[0]), end=end, grf=True, progress=progress)
    print(f"video: {v.path} ({v.duration:.1f} s, {v.width}x{v.height})")
