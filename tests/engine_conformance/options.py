"""Each engine option's metadata, and the values the suite tries in place of its default."""
from __future__ import annotations

import math
import re

import locotest


def option_table(engine: str) -> list[dict]:
    """``locotest.engine_options(engine)``: one dict per option (name, type, default, min, max, choices, doc)."""
    if hasattr(locotest, "engine_options"):
        return list(locotest.engine_options(engine))
    # until the option tables land: what the engine reports, the type read off the default, the choices off
    # the error a bad word gets
    out = []
    for name, default in locotest.World(engine=engine).options.items():
        kind = ("flag" if isinstance(default, bool) else "integer" if isinstance(default, int)
                else "number" if isinstance(default, float) else "word")
        choices = None
        if kind == "word":
            try:
                locotest.World(engine=engine, **{name: "\x01"})
            except ValueError as e:
                choices = re.split(r",\s*", str(e).split("one of: ", 1)[1].strip().rstrip("."))
        out.append(dict(name=name, type=kind, default=default, min=None, max=None, choices=choices, doc=""))
    return out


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
