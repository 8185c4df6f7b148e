"""``locotest video``: recordings (or fresh walks) rendered to an H.264 MP4 or a GIF."""
from __future__ import annotations

from .args import even_int_in, float_in, int_in, output_file
from .common import MAX_SECONDS, recording_arguments, walk_recordings

HELP = "render recordings (or fresh walks) to an H.264 MP4 or a GIF"
DEFAULT_OUT = "out/walk.mp4"


def add_arguments(v) -> None:
    recording_arguments(v)
    v.add_argument("--out", type=output_file, default=None,
                   help=f"the .mp4 or .gif to write (default {DEFAULT_OUT}, its folder made)")
    v.add_argument("--layout", default="side", choices=["side", "overlay"], help="engines side by side or overlaid")
    v.add_argument("--view", default="side", choices=["side", "front", "free"])
    v.add_argument("--fps", type=float_in(0, 240, low_open=True), default=30.0)
    v.add_argument("--width", type=even_int_in(16, 4096), default=640, help="pixels, even (H.264), 16 to 4096")
    v.add_argument("--height", type=even_int_in(16, 4096), default=480, help="pixels, even (H.264), 16 to 4096")
    v.add_argument("--start", type=float_in(0, MAX_SECONDS), default=None, help="first instant (s)")
    v.add_argument("--end", type=float_in(0, MAX_SECONDS), default=None, help="last instant (s)")
    v.add_argument("--grf", action="store_true", help="draw the ground reaction forces")
    v.add_argument("--no-pushes", dest="no_pushes", action="store_true", help="do not draw pushes")
    v.add_argument("--samples", type=int_in(0, 16), default=0, help="multisampling (0 fastest, 4 smoother)")
    v.add_argument("--quiet", action="store_true")


def check(p, a) -> None:
    """What the render would refuse, refused before any walk or file: the output's kind and the span."""
    from pathlib import Path

    from ..render import check_options
    out = a.out or DEFAULT_OUT
    try:
        check_options(path=out if a.out else None, fps=a.fps, width=a.width, height=a.height, layout=a.layout,
                      view=a.view, start=a.start, end=a.end, samples=a.samples)
    except ValueError as e:
        option = next((o for o in ("end", "start", "path", "fps", "width", "height", "layout", "view", "samples")
                       if str(e).startswith(o)), "")
        name = {"path": "--out", "end": "--end"}.get(option, f"--{option}" if option else "")
        p.error(f"argument {name}: {e}" if name else str(e))
    if not a.recordings and a.start is not None and a.start > a.seconds:
        p.error(f"argument --start: expected at most the fresh walk's --seconds ({a.seconds:g}), got {a.start:g}")
    if a.out is None:
        # the default's folder, made once every option is known to be good
        try:
            Path(out).parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            p.error(f"argument --out: cannot make the folder {str(Path(out).parent)!r} for {out}: {e.strerror or e}")
        a.out = out


def run(a) -> None:
    from ..render import render_video
    recs = walk_recordings(a)
    v = render_video(recs, a.out or DEFAULT_OUT, fps=a.fps, width=a.width, height=a.height, layout=a.layout,
                     view=a.view, start=a.start, end=a.end, grf=a.grf, pushes=not a.no_pushes, samples=a.samples,
                     progress=not a.quiet)
    print(f"video: {v.path} ({v.frames} frames, {v.width}x{v.height}, {v.fps:g} fps, {v.duration:.2f} s)")
