"""Every engine's short walks end in the stored state, bit for bit (tools/refresh_hashes.py writes it)."""
import json
from pathlib import Path

import pytest

import locotest
from helpers import load_tool

ROOT = Path(__file__).resolve().parents[2]
STORED = json.loads((ROOT / "tests" / "data" / "state_hashes.json").read_text())
refresh = load_tool("refresh_hashes")
ENGINES = locotest.engines()


@pytest.mark.parametrize("walk", [w[0] for w in refresh.WALKS])
def test_walk_ends_in_stored_state(engine, walk):
    if engine not in STORED["engines"]:
        pytest.skip(f"no stored hashes for {engine}: run tools/refresh_hashes.py --engines {engine}")
    if engine in refresh.SHORT_WALKS:
        pytest.skip(f"{engine} walks the short walks of test_short_walk_ends_in_stored_state")
    name, *rest = next(w for w in refresh.WALKS if w[0] == walk)
    got = refresh.walk_hash(engine, *rest)
    assert got == STORED["engines"][engine][walk], (
        f"{engine} {walk}: the trajectory changed ({STORED['engines'][engine][walk]} -> {got}); if that is "
        "deliberate, run tools/refresh_hashes.py and commit the new hashes with the reason")


@pytest.mark.parametrize("engine,walk", [(e, w[0]) for e, ws in refresh.SHORT_WALKS.items() for w in ws])
def test_short_walk_ends_in_stored_state(engine, walk):
    # an engine too slow per step for the walks above (refresh.SHORT_WALKS says why)
    if engine not in ENGINES:
        pytest.skip(f"{engine} is not available here")
    assert engine in STORED["engines"], f"no stored hashes for {engine}: run tools/refresh_hashes.py --engines {engine}"
    name, *rest = next(w for w in refresh.SHORT_WALKS[engine] if w[0] == walk)
    got = refresh.walk_hash(engine, *rest)
    assert got == STORED["engines"][engine][walk], (
        f"{engine} {walk}: the trajectory changed ({STORED['engines'][engine][walk]} -> {got}); if that is "
        "deliberate, run tools/refresh_hashes.py --engines {engine} and commit the new hashes with the reason")


def test_the_stored_walks_are_the_walks_the_tool_makes():
    # a walk added to or changed in tools/refresh_hashes.py without refreshing the file fails here, by name
    described = {name: {"character": ch, "style": st, "seconds": s, "push": list(pu) if pu else None, "terrain": te}
                 for name, ch, st, s, pu, te in refresh.WALKS}
    assert STORED["walks"] == described, "run tools/refresh_hashes.py: the stored walks are not the tool's"
    for engine in STORED["build"]["engines"]:
        if engine not in refresh.SHORT_WALKS:
            assert set(STORED["engines"][engine]) == set(described), f"{engine}: stored walks differ from the tool's"
    assert STORED["short_walks"] == {e: refresh.described(w) for e, w in refresh.SHORT_WALKS.items()}
    for engine in refresh.SHORT_WALKS:
        if engine in STORED["engines"]:
            assert set(STORED["engines"][engine]) == set(STORED["short_walks"][engine]), engine


def test_every_style_and_character_has_a_walk():
    walked = {(ch, st) for _, ch, st, *_ in refresh.WALKS}
    assert walked >= {(ch, st) for ch in refresh.CHARACTERS for st in refresh.STYLES}
    assert any(w[4] for w in refresh.WALKS) and any(w[5] for w in refresh.WALKS), "pushes and terrain walks"
