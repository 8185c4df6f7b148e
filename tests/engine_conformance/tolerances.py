"""The conformance suite's per-engine tolerances, in one table, each with its reason.

``TOLERANCES[check][engine]`` is ``(value, reason)``; an engine the check does not list gets
``TOLERANCES[check]["default"]``, so a newly registered engine is held to the default of every check.
Loosen a figure for one engine only with the reason it cannot do better.
"""
from __future__ import annotations

TOLERANCES: dict[str, dict[str, tuple[object, str]]] = {
    "fix_root_drift": {
        "default": (1e-5, "m the held root may move in 0.5 s under gravity: a fixed joint is a constraint "
                          "whose error the solver corrects each step (measured: ode 1e-10, bullet 6e-8, "
                          "ode-quick 2.4e-7 after its 20 sweeps; mujoco welds the root, 0)"),
    },
}


def tol(check: str, engine: str):
    """The tolerance of ``check`` for ``engine`` (its own entry, else the check's default)."""
    table = TOLERANCES[check]
    return (table[engine] if engine in table else table["default"])[0]
