"""``locotest push``: Table 7, push recovery of the normal walk."""
from __future__ import annotations

from .args import float_in, int_in
from .common import add_sweep_arguments, engines_arg, make_sweep, save_runs, show

HELP = "Table 7: push recovery of the normal walk"


def add_arguments(u) -> None:
    add_sweep_arguments(u)
    u.add_argument("--back", type=float_in(-1e5, 1e5), default=250.0, help="backward force (N)")
    u.add_argument("--sideways", type=float_in(-1e5, 1e5), default=150.0, help="force to the character's left (N)")
    u.add_argument("--body", default="torso")
    u.add_argument("--cycle", type=int_in(3, 1000), default=10,
                   help="cycle (counted from 1) at whose start the push begins; at least 3, since the two before "
                   "it are the reference")
    u.add_argument("--duration", type=float_in(0, 60, low_open=True), default=0.2, help="push duration (s)")


def body_names(character: str) -> list[str]:
    import locotest
    return [b["name"] for b in locotest._core.character_model(locotest.character_path(character))["bodies"]]


def check(p, a) -> None:
    check_body(p, a)


def check_body(p, a) -> None:
    """--body names a body of --character (a usage error otherwise)."""
    try:
        names = body_names(a.character)
    except ValueError as e:
        p.error(f"argument --character: {e}")
    if a.body not in names:
        p.error(f"argument --body: unknown body {a.body!r}; {a.character} has: {', '.join(names)}")


def run(a) -> None:
    from .. import experiments as ex
    with make_sweep(a) as sweep:
        df = ex.push_recovery(a.character, engines_arg(a.engines), force=(a.sideways, 0.0, -a.back), body=a.body,
                              cycle=a.cycle, duration=a.duration, sweep=sweep)
        save_runs(sweep, a)
    show(df, a)
