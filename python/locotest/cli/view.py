"""``locotest view``: an interactive 3D page of recordings (or fresh walks) served on localhost."""
from __future__ import annotations

from .args import int_in
from .common import recording_arguments, walk_recordings

HELP = "serve an interactive 3D page of recordings (or fresh walks) on localhost"


def add_arguments(v) -> None:
    recording_arguments(v)
    v.add_argument("--port", type=int_in(0, 65535), default=8080,
                   help="port to serve on (default 8080); a busy one moves on to the next free one, and the "
                   "address printed is the real one; 0: one the system picks")
    v.add_argument("--host", default="127.0.0.1",
                   help="address or name of this machine to listen on (default 127.0.0.1; 0.0.0.0: every "
                   "interface, reachable from the network)")
    v.add_argument("--layout", default="side", choices=["side", "overlay"])


def check(parser, a) -> None:
    # the address before any walk: a host that does not resolve or is not this machine's is a usage error now
    from ..viewer import listen_port
    try:
        listen_port(a.host, a.port)
    except ValueError as e:
        parser.error(str(e))


def run(a) -> None:
    from ..viewer import view
    view(walk_recordings(a), port=a.port, host=a.host, layout=a.layout, block=True)
