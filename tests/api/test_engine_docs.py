"""docs/engines.md shows every engine's options as the engine declares them (tools/engine_docs.py)."""
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("engine_docs", ROOT / "tools" / "engine_docs.py")
engine_docs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(engine_docs)


def test_option_tables_match_the_declarations():
    assert engine_docs.main(["--check"]) == 0, "run .venv/bin/python tools/engine_docs.py and commit docs/engines.md"


def test_a_changed_declaration_is_caught(monkeypatch):
    import locotest

    real = locotest.engine_options

    def changed(engine):
        opts = real(engine)
        opts[0] = {**opts[0], "doc": opts[0]["doc"] + " (changed)"}
        return opts

    monkeypatch.setattr(locotest, "engine_options", changed)
    assert engine_docs.main(["--check"]) == 1
