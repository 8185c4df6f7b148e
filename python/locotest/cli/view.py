"""``locotest view``: an interactive 3D page of recordings (or fresh walks) served on localhost."""
from __future__ import annotations

from .args import int_in
from .common import recording_arguments, walk_recordings

HELP = "serve an interactive 3D page of recordings (or fresh walks) on localhost"


def add_arguments(v) -> None:
    recording_arguments(v)
    v.add_argument("--port", type=int_in(0, 65535), default=8080)
    v.add_argument("--host", default="127.0.0.1")
    v.add_argument("--layout", default="side", choices=["side", "overlay"])


def run(a) -> None:
    from ..viewer import view
    view(walk_recordings(a), port=a.port, host=a.host, layout=a.layout, block=True)
