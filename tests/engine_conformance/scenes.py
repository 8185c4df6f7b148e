"""Characters and small scenes the conformance checks share."""
from __future__ import annotations

import json
from pathlib import Path

import locotest


def description(name: str) -> dict:
    """The character file of a shipped character (or a path), as a dict."""
    return json.loads(Path(locotest.character_path(name)).read_text())


def root_listed_last(tmp_path: Path, name: str = "instant") -> str:
    """A copy of a character file whose bodies are listed with the root last; returns its path."""
    d = description(name)
    root = next(b for b in d["bodies"] if b["name"] == d["root"])
    d["bodies"] = [b for b in d["bodies"] if b is not root] + [root]
    path = tmp_path / f"{name}_root_last.json"
    path.write_text(json.dumps(d))
    return str(path)


def subtree(w: locotest.World, c: int, body: int) -> set[int]:
    """The bodies hanging from ``body`` (itself included)."""
    pairs = w.joint_parents_children(c)
    out, todo = set(), [body]
    while todo:
        b = todo.pop()
        out.add(b)
        todo += [child for parent, child in pairs if parent == b]
    return out
