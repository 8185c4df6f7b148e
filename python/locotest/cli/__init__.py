"""The ``locotest`` command line: one argparse parser, a subcommand per module of this package.

Each command module has ``HELP``, ``add_arguments(parser)`` and ``run(args)``, and where two arguments must
agree ``check(parser, args)`` (a usage error). :func:`main` parses once and calls the command's ``run``."""
from __future__ import annotations

import argparse
import sys
from importlib import import_module

# the subcommands in the order ``locotest --help`` lists them: name -> module of this package
COMMANDS = {
    "walk": "walk", "compare": "compare", "stability": "stability", "push": "push", "bench": "bench",
    "report": "report", "terrain": "terrain", "make-character": "make_character", "proportions": "proportions",
    "video": "video", "view": "view", "export": "export", "robustness": "robustness", "sensitivity": "sensitivity",
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="locotest", description="One walking controller, many physics engines: "
                                "walk, compare engines and reproduce the LocoTest study.")
    sub = p.add_subparsers(dest="command", required=True)
    for name, module in COMMANDS.items():
        command = import_module(f".{module}", __name__)
        q = sub.add_parser(name, help=command.HELP)
        command.add_arguments(q)
        q.set_defaults(run=command.run, check=getattr(command, "check", None), parser=q)
    return p


def main(argv=None):
    argv = list(argv) if argv is not None else sys.argv[1:]
    args = build_parser().parse_args(argv)
    args.argv = argv
    if args.check is not None:
        args.check(args.parser, args)
    try:
        args.run(args)
    except (ValueError, FileNotFoundError) as e:
        # a user's mistake that only the library could see (a body name, a file's content): its message, no traceback
        print(f"locotest {args.command}: error: {e}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print(f"locotest {args.command}: interrupted", file=sys.stderr)
        sys.exit(130)
