"""The README's tour and the docs' examples run as written; the README holds no run history."""
import re
from pathlib import Path

import pytest

import locotest

ROOT = Path(__file__).resolve().parents[2]


def python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), re.S)


def run_block(code: str, where: Path, monkeypatch):
    monkeypatch.chdir(where)
    exec(compile(code, "<doc block>", "exec"), {"__name__": "__doc_block__"})


@pytest.mark.skipif(not {"ode", "ode-quick"} <= set(locotest.engines()), reason="the tour uses ode and ode-quick")
def test_readme_tour_runs_as_written(tmp_path, monkeypatch, capsys):
    blocks = python_blocks(ROOT / "README.md")
    assert len(blocks) == 1, "the README has one Python tour"
    run_block(blocks[0], tmp_path, monkeypatch)
    out = capsys.readouterr().out
    assert "{} 40000" in out, out


@pytest.mark.parametrize("doc", ["controller_format.md"])
def test_doc_examples_run_as_written(doc, tmp_path, monkeypatch):
    blocks = python_blocks(ROOT / "docs" / doc)
    assert blocks
    for b in blocks:
        assert "_core" not in b, f"{doc} teaches a private function"
        run_block(b, tmp_path, monkeypatch)


def test_readme_holds_no_run_history():
    text = (ROOT / "README.md").read_text()
    assert not re.search(r"\b\d{1,2}:\d{2}\b", text), "a clock time in the README"
    assert not re.search(r"\b[0-9a-f]{7,40}\b", text), "a commit hash in the README"
    assert "this morning" not in text and "benchmarks/results/20" not in text
