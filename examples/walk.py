"""Walk a style on an engine for N seconds; print a summary and save a plot of the root path and the
speed of each step. The same as ``locotest walk``:

    python examples/walk.py --engine ode --style normal --character instant --seconds 20 --out out
    python examples/walk.py --style none          # the character as an unactuated ragdoll
"""
import sys

from locotest.cli import main

if __name__ == "__main__":
    main(["walk"] + sys.argv[1:])
