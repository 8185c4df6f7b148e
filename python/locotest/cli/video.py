"""``locotest video``: recordings (or fresh walks) rendered to an H.264 MP4 or a GIF."""
from __future__ import annotations

from .args import float_in, int_in, output_file
from .common import MAX_SECONDS, recording_arguments, walk_recordings

HELP = "render recordings (or fresh walks) to an H.264 MP4 or a GIF"


def add_arguments(v) -> None:
    recording_arguments(v)
    v.add_argument("--out", type=output_file, default="out/walk.mp4", help="the .mp4 or .gif to write")
    v.add_argument("--layout", default="side", choices=["side", "overlay"], help="engines side by side or overlaid")
    v.add_argument("--view", default="side", choices=["side", "front", "free"])
    v.add_argument("--fps", type=float_in(0, 240, low_open=True), default=30.0)
    v.add_argument("--width", type=int_in(16, 7680), default=640)
    v.add_argument("--height", type=int_in(16, 4320), default=480)
    v.add_argument("--start", type=float_in(0, MAX_SECONDS), default=None, help="first instant (s)")
    v.add_argument("--end", type=float_in(0, MAX_SECONDS), default=None, help="last instant (s)")
    v.add_argument("--grf", action="store_true", help="draw the ground reaction forces")
    v.add_argument("--no-pushes", dest="no_pushes", action="store_true", help="do not draw pushes")
    v.add_argument("--samples", type=int_in(0, 16), default=0, help="multisampling (0 fastest, 4 smoother)")
    v.add_argument("--quiet", action="store_true")


def run(a) -> None:
    from ..render import render_video
    recs = walk_recordings(a)
    v = render_video(recs, a.out, fps=a.fps, width=a.width, height=a.height, layout=a.layout, view=a.view,
                     start=a.start, end=a.end, grf=a.grf, pushes=not a.no_pushes, samples=a.samples,
                     progress=not a.quiet)
    print(f"video: {v.path} ({v.frames} frames, {v.width}x{v.height}, {v.fps:g} fps, {v.duration:.2f} s)")
