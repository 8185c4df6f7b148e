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

def _styles() -> list[str]:
    from locotest.data import original
    return list(original()["styles"]["instant"])


# the nine styles of the original, in its order (python/locotest/data/original.json)
STYLES = _styles()
CHARACTERS = ["instant", "bipv3"]
# terrain a 2 s walk reaches: the first step or the ramp begins 0.4 m ahead of the root
TERRAIN = {
    "staircase": lambda t: t.staircase(steps=4, rise=0.1, run=0.3, distance=0.4),
    "slope": lambda t: t.slope(10.0, distance=0.4),
    # down: the character starts on the plateau, a terrain box, so a short walk stands on terrain from the start
    "slope-down": lambda t: t.slope(-10.0, distance=0.4),
}

# (name, character, style, seconds, push, terrain): 2 s walks, short enough for `make test`, long enough for three
# steps. Every style on both characters, pushes from behind, the side and the front, and walks onto terrain.
WALKS = ([(f"{ch}-{st}", ch, st, 2.0, None, None) for ch in CHARACTERS for st in STYLES]
         + [("instant-happy-push", "instant", "happy", 2.0, (150.0, 0.0, -250.0), None),
            ("instant-normal-push-front", "instant", "normal", 2.0, (-200.0, 0.0, 0.0), None),
            ("bipv3-normal-push-side", "bipv3", "normal", 2.0, (0.0, 0.0, 300.0), None),
            ("instant-normal-staircase", "instant", "normal", 2.0, None, "staircase"),
            ("bipv3-normal-slope", "bipv3", "normal", 2.0, None, "slope")])

# An engine slower per step than make test affords the walks above walks fewer and shorter ones, named apart:
# drake steps in Python at about 1.2 ms of CPU a step (docs/engines.md, ## drake), so its stored walks are 0.5 s each,
# one per character, a push and one on terrain (the plateau of a slope down: a terrain box underfoot);
# its long walks are the study tier's (tests/study/test_walking.py).
SHORT_WALKS = {
    "drake": [("instant-normal-0.5s", "instant", "normal", 0.5, None, None),
              ("bipv3-normal-0.5s", "bipv3", "normal", 0.5, None, None),
              ("instant-happy-push-0.5s", "instant", "happy", 0.5, (150.0, 0.0, -250.0), None),
              ("instant-normal-slope-down-0.5s", "instant", "normal", 0.5, None, "slope-down")],
}


def walks(engine: str) -> list:
    """The walks stored for an engine: WALKS, or its SHORT_WALKS."""
    return SHORT_WALKS.get(engine, WALKS)


def described(walk_list) -> dict:
    return {name: {"character": ch, "style": st, "seconds": s, "push": list(pu) if pu else None, "terrain": te}
            for name, ch, st, s, pu, te in walk_list}


def walk_hash(engine: str, character: str, style: str, seconds: float, push, terrain=None) -> str:
    import locotest
    from locotest import terrain as terrains

    w = locotest.World(engine=engine, dt=0.0005, threads=1,
                       terrain=TERRAIN[terrain](terrains) if terrain else None)
    c = w.add_character(character, controller=style)
    if push is None:
        w.run(seconds)
    else:
        w.run(seconds / 2)
        w.push(c, body="torso", force=push, duration=0.2)
        w.run(seconds / 2)
    return f"{w.state_hash():#018x}"


def compute(engines) -> dict:
    return {e: {name: walk_hash(e, *rest) for name, *rest in walks(e)} for e in engines}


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
    stored["walks"] = described(WALKS)
    stored["short_walks"] = {e: described(w) for e, w in SHORT_WALKS.items()}
    info = locotest.build_info()
    # the library versions the hashes belong to (a new MuJoCo, say, moves them); an engine of the package written
    # in Python (drake) is not in the build's list: its library is taken from the engine
    libraries = dict(info["libraries"])
    for e in stored["engines"]:
        if e not in libraries and e in locotest.engines():
            libraries[e] = locotest.engine_info(e)["library"]
    stored["build"] = {"version": info["version"], "engines": info["engines"], "libraries": libraries}
    HASH_FILE.write_text(json.dumps(stored, indent=2, sort_keys=True) + "\n")
    print(f"wrote {HASH_FILE} for {', '.join(engines)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
