"""The ``locotest`` command line: one argparse parser, a subcommand per module of this package.

Each command module has ``HELP``, ``add_arguments(parser)`` and ``run(args)``, and ``check(parser, args)``
for what an argument's type cannot see (two arguments that must agree, a body of the character, a video span):
a usage error before the run. :func:`main` parses once, checks, connects a ``--scheduler`` (before any work,
for ``--connect-timeout`` seconds) and calls the command's ``run``."""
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


def _message(command: str, module: str, e: BaseException) -> str:
    # the library names the function that refused ("sensitivity: n must be ..."): where that is the command's
    # own name, "locotest sensitivity: error: " says it already
    text = str(e)
    for name in {command, module, command.replace("-", "_")}:
        if text.startswith(name + ": "):
            return text[len(name) + 2:]
    return text


def main(argv=None):
    """Parses ``argv`` (default the process's), checks what the types cannot see, connects a --scheduler, then
    runs the command. Every refusal before the run is a usage error of the subcommand (exit status 2)."""
    argv = list(argv) if argv is not None else sys.argv[1:]
    args, extra = build_parser().parse_known_args(argv)
    args.argv = argv
    if extra:
        # argparse hands a subcommand's unknown options up to the top level, whose usage says nothing of the
        # subcommand's own: its parser reports them
        args.parser.error(f"unrecognized arguments: {' '.join(extra)}")
    from .common import connect_scheduler
    module = COMMANDS[args.command]
    try:
        if args.check is not None:
            args.check(args.parser, args)
        connect_scheduler(args.parser, args)
        args.run(args)
    except (ValueError, FileNotFoundError, ConnectionError) as e:
        # a user's mistake that only the library could see (a body name, a file's content): its message, no traceback
        print(f"locotest {args.command}: error: {_message(args.command, module, e)}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print(f"locotest {args.command}: interrupted", file=sys.stderr)
        sys.exit(130)
    finally:
        if getattr(args, "sweep", None) is not None:
            args.sweep.close()
