"""The shipped characters and walking styles, and how names resolve to files."""
from __future__ import annotations

import copy
import functools
import json
import os
from pathlib import Path

_HERE = Path(__file__).resolve().parent
CHARACTER_DIR = _HERE / "characters"
CONTROLLER_DIR = _HERE / "controllers"


def characters() -> list[str]:
    """Names of the shipped characters, e.g. ``['bipv3', 'instant']``."""
    return sorted(p.stem for p in CHARACTER_DIR.glob("*.json"))


def styles() -> list[str]:
    """Names of the shipped walking styles (controller files), e.g. ``['chicken', ..., 'wire']``."""
    return sorted(p.stem for p in CONTROLLER_DIR.glob("*.json"))


def _resolve(name: str | os.PathLike, folder: Path, kind: str, names: list[str]) -> str:
    if isinstance(name, os.PathLike) or (isinstance(name, str) and (os.sep in name or name.endswith(".json"))):
        path = Path(name)
        if not path.is_file():
            raise FileNotFoundError(f"{kind} file not found: {path}")
        return str(path)
    if not isinstance(name, str):
        raise TypeError(f"{kind} must be a name or a path, got {type(name).__name__}")
    path = folder / f"{name}.json"
    if not path.is_file():
        raise ValueError(f"unknown {kind} '{name}'; available: {', '.join(names)} (or pass a path to a .json file)")
    return str(path)


def character_path(name: str | os.PathLike) -> str:
    """The file of a shipped character by name, or the given path if it is one.

    Raises:
        ValueError: for an unknown name (the message lists the shipped ones).
        FileNotFoundError: for a path that does not exist.
    """
    return _resolve(name, CHARACTER_DIR, "character", characters())


def controller_path(name: str | os.PathLike) -> str:
    """The file of a shipped walking style by name, or the given path if it is one."""
    return _resolve(name, CONTROLLER_DIR, "controller", styles())


@functools.lru_cache(maxsize=1)
def _original_file() -> dict:
    return json.loads((_HERE / "original.json").read_text())


def original() -> dict:
    """The original implementation's measured figures (and the LocoTest study's published ones), the one
    place every test, report and benchmark reads them from (``data/original.json``).

    Keys: ``styles[character][style]`` (walks, steps in 30 s, speed over steps 5-25, step duration, the
    ode-quick outcome and its distance to ode), ``pushes``, ``push_duration``, ``cost`` (µs and
    instructions per step) and ``study``. Returns a fresh copy: changing it changes nothing else."""
    return copy.deepcopy(_original_file())
