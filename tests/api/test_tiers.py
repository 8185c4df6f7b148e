"""Two tiers: `make test` runs the whole suite, `make test-fast` (and a plain pytest) leaves out the slow tests."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def recipe(target: str) -> str:
    m = re.search(rf"^{re.escape(target)}:.*\n((?:\t.*\n)+)", (ROOT / "Makefile").read_text(), re.M)
    assert m, f"no make target {target}"
    return m.group(1)


def test_make_test_runs_every_test_and_test_fast_the_fast_tier():
    assert '-m ""' in recipe("test"), "make test must override the default that leaves slow tests out"
    assert '-m "not slow"' in recipe("test-fast")


def test_the_slow_marker_is_declared():
    text = (ROOT / "pyproject.toml").read_text()
    assert re.search(r'markers = \["slow:', text) and "-m 'not slow'" in text
