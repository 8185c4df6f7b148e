"""Writes (or checks) the stored state hashes of a few short walks on every engine.

The stored hashes pin each engine's trajectories to the last bit: a change that moves them is a deliberate
act, made by running this tool and reviewing the diff of tests/data/state_hashes.json.

    .venv/bin/python tools/refresh_hashes.py          # rewrite the file for the engines this build has
    .venv/bin/python tools/refresh_hashes.py --check  # compare only; exit 1 on a difference
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HASH_FILE = Path(__file__).resolve().parents[1] / "tests" / "data" / "state_hashes.json"

# (name, character, style, seconds, push): short enough for the fast test tier, long enough to take steps
WALKS = [
    ("instant-normal", "instant", "normal", 2.0, None),
    ("bipv3-normal", "bipv3", "normal", 2.0, None),
    ("instant-happy-push", "instant", "happy", 2.0, (150.0, 0.0, -250.0)),
]


def walk_hash(engine: str, character: str, style: str, seconds: float, push) -> str:
    import locotest

    w = locotest.World(engine=engine, dt=0.0005, threads=1)
    c = w.add_character(character, controller=style)
    if push is None:
        w.run(seconds)
    else:
        w.run(seconds / 2)
        w.push(c, body="torso", force=push, duration=0.2)
        w.run(seconds / 2)
    return f"{w.state_hash():#018x}"


def compute(engines) -> dict:
    return {e: {name: walk_hash(e, *rest) for name, *rest in WALKS} for e in engines}


def main(argv=None) -> int:
    import locotest

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="compare with the stored file instead of writing it")
    p.add_argument("--engines", default=",".join(locotest.engines()))
    args = p.parse_args(argv)
    engines = [e for e in args.engines.split(",") if e]
    got = compute(engines)
    stored = json.loads(HASH_FILE.read_text()) if HASH_FILE.exists() else {"engines": {}}
    if args.check:
        bad = [(e, n, stored["engines"].get(e, {}).get(n), h)
               for e, walks in got.items() for n, h in walks.items() if stored["engines"].get(e, {}).get(n) != h]
        for e, n, old, new in bad:
            print(f"{e} {n}: stored {old}, now {new}")
        compared = sum(len(w) for w in got.values())
        if not compared:
            print("no walk compared: no engine given")
            return 1
        print(f"hashes match ({compared} walks on {', '.join(got)})" if not bad else f"{len(bad)} hashes differ")
        return 1 if bad else 0
    stored.setdefault("engines", {}).update(got)
    stored["walks"] = {name: {"character": ch, "style": st, "seconds": s, "push": pu}
                       for name, ch, st, s, pu in WALKS}
    info = locotest.build_info()
    # the library versions the hashes belong to (a new MuJoCo, say, moves them)
    stored["build"] = {"version": info["version"], "engines": info["engines"], "libraries": info["libraries"]}
    HASH_FILE.write_text(json.dumps(stored, indent=2, sort_keys=True) + "\n")
    print(f"wrote {HASH_FILE} for {', '.join(engines)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
