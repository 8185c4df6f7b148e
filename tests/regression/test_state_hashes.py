"""Every engine's short walks end in the stored state, bit for bit (tools/refresh_hashes.py writes it)."""
import importlib.util
import json
from pathlib import Path

import pytest

import locotest

ROOT = Path(__file__).resolve().parents[2]
STORED = json.loads((ROOT / "tests" / "data" / "state_hashes.json").read_text())
_spec = importlib.util.spec_from_file_location("refresh_hashes", ROOT / "tools" / "refresh_hashes.py")
refresh = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(refresh)


@pytest.mark.parametrize("walk", [w[0] for w in refresh.WALKS])
def test_walk_ends_in_stored_state(engine, walk):
    if engine not in STORED["engines"]:
        pytest.skip(f"no stored hashes for {engine}: run tools/refresh_hashes.py --engines {engine}")
    name, *rest = next(w for w in refresh.WALKS if w[0] == walk)
    got = refresh.walk_hash(engine, *rest)
    assert got == STORED["engines"][engine][walk], (
        f"{engine} {walk}: the trajectory changed ({STORED['engines'][engine][walk]} -> {got}); if that is "
        "deliberate, run tools/refresh_hashes.py and commit the new hashes with the reason")
