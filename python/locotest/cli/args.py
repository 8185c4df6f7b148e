"""Argument types for the ``locotest`` command line, in one place for every subcommand.

Each is an argparse ``type=``: it turns the text into a value or raises ``argparse.ArgumentTypeError``, which
argparse prints as a usage error (exit status 2) naming the option, the value and what is allowed::

    p.add_argument("--seconds", type=positive_float, default=20.0)
    p.add_argument("--dt", type=float_in(0.0, 0.1, low_open=True), default=0.0005)
    p.add_argument("--engine", type=engine_name, default="ode")
    p.add_argument("--characters", type=int_list(1, 10_000), default="1,10,100")
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Callable

ArgumentTypeError = argparse.ArgumentTypeError


def _float(s: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise ArgumentTypeError(f"expected a number, got {s!r}") from None
    if not math.isfinite(v):
        raise ArgumentTypeError(f"expected a finite number, got {s!r}")
    return v


def _int(s: str) -> int:
    try:
        return int(s)
    except ValueError:
        raise ArgumentTypeError(f"expected a whole number, got {s!r}") from None


def _named(fn: Callable, name: str) -> Callable:
    fn.__name__ = name  # argparse names the type in some messages
    return fn


def finite_float(s: str) -> float:
    """Any finite number."""
    return _float(s)


def positive_float(s: str) -> float:
    """A finite number > 0."""
    v = _float(s)
    if not v > 0:
        raise ArgumentTypeError(f"expected a number > 0, got {s}")
    return v


def non_negative_float(s: str) -> float:
    """A finite number >= 0."""
    v = _float(s)
    if not v >= 0:
        raise ArgumentTypeError(f"expected a number >= 0, got {s}")
    return v


def positive_int(s: str) -> int:
    """A whole number >= 1."""
    v = _int(s)
    if v < 1:
        raise ArgumentTypeError(f"expected a whole number >= 1, got {s}")
    return v


def non_negative_int(s: str) -> int:
    """A whole number >= 0."""
    v = _int(s)
    if v < 0:
        raise ArgumentTypeError(f"expected a whole number >= 0, got {s}")
    return v


def power_of_two(low: int, high: int) -> Callable[[str], int]:
    """A power of 2 in [low, high]."""
    def parse(s: str) -> int:
        v = _int(s)
        if not low <= v <= high or v & (v - 1):
            raise ArgumentTypeError(f"expected a power of 2 in [{low}, {high}], got {s}")
        return v
    return _named(parse, f"power of 2 in [{low}, {high}]")


def float_in(low: float, high: float, low_open: bool = False, high_open: bool = False) -> Callable[[str], float]:
    """A finite number in [low, high]; an open end leaves that bound out (float_in(0, 0.1, low_open=True): (0, 0.1])."""
    interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"

    def parse(s: str) -> float:
        v = _float(s)
        if v < low or v > high or (low_open and v == low) or (high_open and v == high):
            raise ArgumentTypeError(f"expected a number in {interval}, got {s}")
        return v
    return _named(parse, f"number in {interval}")


def int_in(low: int, high: int) -> Callable[[str], int]:
    """A whole number in [low, high]."""
    def parse(s: str) -> int:
        v = _int(s)
        if not low <= v <= high:
            raise ArgumentTypeError(f"expected a whole number in [{low}, {high}], got {s}")
        return v
    return _named(parse, f"whole number in [{low}, {high}]")


def int_list(low: int, high: int, allow_all: bool = False) -> Callable[[str], list]:
    """Comma-separated whole numbers, each in [low, high]; with allow_all, 'all' may stand for one of them (it is
    kept as the string 'all' for the command to resolve)."""
    one = int_in(low, high)

    def parse(s: str) -> list:
        parts = [p.strip() for p in s.split(",")]
        if not parts or any(not p for p in parts):
            raise ArgumentTypeError(f"expected comma-separated whole numbers in [{low}, {high}], got {s!r}")
        return [p if (allow_all and p == "all") else one(p) for p in parts]
    return _named(parse, "list of whole numbers")


def float_list(low: float, high: float) -> Callable[[str], list]:
    """Comma-separated finite numbers, each in [low, high]."""
    one = float_in(low, high)

    def parse(s: str) -> list:
        parts = [p.strip() for p in s.split(",")]
        if not parts or any(not p for p in parts):
            raise ArgumentTypeError(f"expected comma-separated numbers in [{low:g}, {high:g}], got {s!r}")
        try:
            return [one(p) for p in parts]
        except ArgumentTypeError as e:
            raise ArgumentTypeError(f"{e} (in {s!r})") from None
    return _named(parse, "list of numbers")


def engine_name(s: str) -> str:
    """One engine this build has (locotest.engines())."""
    import locotest
    if s not in locotest.engines():
        raise ArgumentTypeError(f"unknown engine {s!r}; available: {', '.join(locotest.engines())}")
    return s


def engine_list(s: str) -> list[str]:
    """Comma-separated engine names, or 'all' (or nothing) for every engine this build has."""
    import locotest
    if not s or s == "all":
        return locotest.engines()
    names = [e.strip() for e in s.split(",") if e.strip()]
    unknown = [e for e in names if e not in locotest.engines()]
    if unknown or not names:
        raise ArgumentTypeError(f"unknown engine(s) {', '.join(unknown) or repr(s)}; available: "
                                f"{', '.join(locotest.engines())} or all")
    return names


def _file_or(names: list[str], kind: str, s: str, extra: tuple[str, ...] = ()) -> str:
    if s in names or s in extra:
        return s
    if s.endswith(".json") or "/" in s:
        if not Path(s).is_file():
            raise ArgumentTypeError(f"no {kind} file {s!r}")
        return s
    allowed = ", ".join(list(names) + list(extra))
    raise ArgumentTypeError(f"unknown {kind} {s!r}; expected one of {allowed}, or a {kind} file (.json)")


def style_name(s: str) -> str:
    """A shipped walking style (locotest.styles()) or a controller file."""
    import locotest
    return _file_or(locotest.styles(), "style", s)


def style_or_none(s: str) -> str:
    """A style_name, or 'none' for a ragdoll without a controller."""
    import locotest
    return _file_or(locotest.styles(), "style", s, extra=("none",))


def style_list(s: str) -> list[str]:
    """Comma-separated style names (or controller files)."""
    parts = [p.strip() for p in s.split(",")]
    if not parts or any(not p for p in parts):
        raise ArgumentTypeError(f"expected comma-separated styles, got {s!r}")
    return [style_name(p) for p in parts]


def character_name(s: str) -> str:
    """A shipped character (locotest.characters()) or a character file."""
    import locotest
    return _file_or(locotest.characters(), "character", s)


def output_file(s: str) -> str:
    """A file to write: its folder must exist (checked before a long run, not after it)."""
    parent = Path(s).expanduser().parent
    if s == "" or Path(s).is_dir():
        raise ArgumentTypeError(f"expected a file name, got {s!r}")
    if not parent.is_dir():
        raise ArgumentTypeError(f"no folder {str(parent)!r} to write {s!r} into")
    return s


def output_folder(s: str) -> str:
    """A folder to write into (made when missing), or '' for none: not an existing file."""
    if s and Path(s).expanduser().exists() and not Path(s).expanduser().is_dir():
        raise ArgumentTypeError(f"expected a folder, got the file {s!r}")
    return s


def even_int_in(low: int, high: int) -> Callable[[str], int]:
    """An even whole number in [low, high] (a video's size: H.264 takes even sizes only)."""
    def parse(s: str) -> int:
        v = _int(s)
        if not low <= v <= high or v % 2:
            raise ArgumentTypeError(f"expected an even whole number in [{low}, {high}], got {s}")
        return v
    return _named(parse, f"even whole number in [{low}, {high}]")


def input_file(s: str) -> str:
    """A file that exists."""
    if not Path(s).expanduser().is_file():
        raise ArgumentTypeError(f"no file {s!r}")
    return s


def scheduler_address(s: str) -> str:
    """A Dask scheduler's address: [PROTOCOL://]HOST:PORT (tcp://host:8786, tls://host:8786, host:8786); that
    one answers there is checked by connecting, before the run."""
    import re
    m = re.fullmatch(r"(?:([a-z][a-z0-9+.-]*)://)?(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})", s.strip())
    if not m or not 1 <= int(m.group(3)) <= 65535:
        raise ArgumentTypeError(f"expected an address such as tcp://host:8786, got {s!r}")
    if m.group(1) not in (None, "tcp", "tls", "inproc", "ucx", "ws", "wss"):
        raise ArgumentTypeError(f"unknown protocol {m.group(1)!r} in {s!r}; expected tcp://, tls://, ws://, wss:// "
                                "or ucx://")
    return s.strip()


# seconds the command waits for a --scheduler to answer: it connects before any work, and a scheduler that does
# not answer in that time is a usage error
CONNECT_TIMEOUT = 2.0


def add_cluster_arguments(p) -> None:
    """--scheduler ADDRESS / --workers N: where a sweep runs (a running Dask scheduler, or a LocalCluster of N
    processes here); neither: the local process pool."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--scheduler", type=scheduler_address, default=None, metavar="ADDRESS",
                   help="run the sweep on this Dask scheduler (e.g. tcp://host:8786; workers from `dask worker`)")
    g.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="run the sweep on a Dask LocalCluster of N worker processes on this machine")
    p.add_argument("--connect-timeout", dest="connect_timeout", type=float_in(0, 3600, low_open=True),
                   default=CONNECT_TIMEOUT, metavar="SECONDS",
                   help=f"how long to wait for --scheduler to answer, before any work (default {CONNECT_TIMEOUT:g} s)")
