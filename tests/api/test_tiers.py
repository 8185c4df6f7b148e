"""The tiers: `make test` (the README's command, CI's) runs every tier folder but study, `make test-all` every one."""
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
from conftest import TIERS, tier_of  # noqa: E402


def recipe(target: str) -> str:
    text = (ROOT / "Makefile").read_text()
    m = re.search(rf"^{re.escape(target)}:.*\n((?:\t.*\n)+)", text, re.M)
    assert m, f"no make target {target}"
    # expand the one variable the recipes use
    pytest_cmd = re.search(r"^PYTEST := (.*)$", text, re.M)
    return m.group(1).replace("$(PYTEST)", pytest_cmd.group(1) if pytest_cmd else "")


def test_make_test_leaves_out_the_study_tier_and_test_all_runs_everything():
    assert '-m "not study"' in recipe("test")
    assert '-m ""' in recipe("test-all")
    for target in ("test", "test-all"):
        assert "-n auto" in recipe(target) and "--durations=25" in recipe(target)
    assert "make test" in (ROOT / ".ci" / "run").read_text()


def test_every_tier_folder_has_tests_and_a_declared_marker():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    declared = {m.split(":")[0] for m in cfg["markers"]}
    assert declared == set(TIERS)
    assert "-m 'not study'" in cfg["addopts"]
    for tier in TIERS:
        assert list((ROOT / "tests" / tier).glob("test_*.py")), f"tests/{tier} holds no tests"


def test_no_test_file_stands_outside_a_tier():
    for f in (ROOT / "tests").rglob("test_*.py"):
        assert tier_of(f) in TIERS
    with pytest.raises(pytest.UsageError, match="outside the tier folders"):
        tier_of(ROOT / "tests" / "test_stray.py")


def test_a_plain_pytest_collects_what_make_test_runs():
    # the default addopts deselect the study tier; the collection names every test with its folder
    out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                          str(ROOT / "tests" / "study"), str(ROOT / "tests" / "regression")],
                         capture_output=True, text=True, cwd=ROOT)
    ids = [line for line in out.stdout.splitlines() if "::" in line]
    assert ids and all(i.startswith("tests/regression/") for i in ids), out.stdout[-2000:]
    assert re.search(r"\d+ deselected", out.stdout), out.stdout[-500:]
