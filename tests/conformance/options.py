"""Each engine option's metadata, and the values the suite tries in place of its default."""
from __future__ import annotations

import math

import locotest


def option_table(engine: str) -> list[dict]:
    """``locotest.engine_options(engine)``: one dict per option (name, type, default, min, max, choices, doc)."""
    return list(locotest.engine_options(engine))


def _inside(opt: dict, v) -> bool:
    return (opt.get("min") is None or v >= opt["min"]) and (opt.get("max") is None or v <= opt["max"])


def other_values(opt: dict) -> list:
    """Valid-looking values other than the default, most telling first (the engine has the last word)."""
    d = opt["default"]
    if opt["type"] == "flag":
        return [not d]
    if opt["type"] == "word":
        return [c for c in opt["choices"] if c != d]
    if opt["type"] == "integer":
        cands = [d * 2, d // 2, d + 1, d - 1, 1, 2]
    else:
        # a negative default is often a sentinel ("the character's own value"): try non-negative values first
        cands = [-d * 0.5, -d, 0.5, 0.1] if d < 0 else []
        cands += [d * 10, d * 0.1, 0.5, d * 2, d * 0.5, 0.1, 1.0, 1e-3, d + 0.1, d - 0.1]
        cands = [c for c in cands if math.isfinite(c)]
    return [c for c in dict.fromkeys(cands) if c != d and _inside(opt, c)]
