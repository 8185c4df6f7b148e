"""The text of the proportions experiment (:mod:`locotest.experiments.proportions`): the note on where the
controller's generalisation breaks, and the ``proportions`` section of a results file."""
from __future__ import annotations

import math

import pandas as pd

from ..experiments.proportions import SLOW, requested_speed, walk_map
from ..results import markdown_table


def _walks(df: pd.DataFrame, engine: str, style: str) -> set[tuple[float, float]]:
    d = df[(df["engine"] == engine) & (df["style"] == style)]
    return {(r.height_factor, r.leg) for r in d.itertuples() if r.walks}


def edge_note(df: pd.DataFrame) -> str:
    """Where the controller's generalisation breaks on the grid, per style, and whether the edge depends on
    the engine (the characters that walk on some engines and fall on others)."""
    lines = []
    for style in dict.fromkeys(df["style"]):
        d = df[df["style"] == style]
        engines = list(dict.fromkeys(d["engine"]))
        chars = sorted({(r.height_factor, r.leg) for r in d.itertuples()})
        walks = {e: _walks(df, e, style) for e in engines}
        everywhere = [c for c in chars if all(c in walks[e] for e in engines)]
        nowhere = [c for c in chars if not any(c in walks[e] for e in engines)]
        split = [c for c in chars if c not in everywhere and c not in nowhere]

        def names(cs):
            return ", ".join(f"{h:g}x height / {leg:g}x legs" for h, leg in cs) or "none"

        if len(engines) == 1:
            part = [f"**{style}**: {len(everywhere)} of {len(chars)} characters walk on {engines[0]}"]
            if nowhere:
                part.append(f"falls: {names(nowhere)}")
        else:
            part = [f"**{style}**: {len(everywhere)} of {len(chars)} characters walk on every engine "
                    f"({', '.join(engines)})"]
            if nowhere:
                part.append(f"falls on every engine: {names(nowhere)}")
            if split:
                per = []
                for c in split:
                    ok = [e for e in engines if c in walks[e]]
                    per.append(f"{c[0]:g}x / {c[1]:g}x walks on {', '.join(ok)} only")
                part.append("the edge depends on the engine: " + "; ".join(per))
            else:
                part.append("the edge is the same on every engine")
        # a walk that stays up but hardly advances the way the style asks (styles that ask for no speed aside)
        direction = math.copysign(1.0, requested_speed(style)) if requested_speed(style) != 0 else 0.0
        ahead = d["speed"] * direction
        best = ahead[d["walks"]].max()
        if direction and math.isfinite(best) and best > 0:
            slow = [f"{r.height_factor:g}x / {r.leg:g}x on {r.engine} ({r.speed:+.2f} m/s)"
                    for r, a in zip(d.itertuples(), ahead) if r.walks and math.isfinite(a) and a < SLOW * best]
            if slow:
                part.append(f"stays up but makes under {SLOW:.0%} of the best walk's speed the way the style asks: "
                            + ", ".join(slow))
        lines.append("; ".join(part) + ".")
    return "\n\n".join(lines)


def _gains_text(gain_scale, gain_rule: str) -> str:
    if gain_scale is None:
        return "the styles unchanged, their PD gains as written (`gain_scale=None`)"
    what = ("kp and kd times the ratio" if gain_rule == "proportional"
            else "kp times the ratio, kd = 2 sqrt(kp), the editor's rule")
    if gain_scale == "auto":
        return (f"the styles unchanged but for their PD gains, rescaled by the mass ratio to instant "
                f"(`gain_scale=\"auto\"`, `gain_rule=\"{gain_rule}\"`: {what})")
    return f"the styles' PD gains times {gain_scale:g} (`gain_rule=\"{gain_rule}\"`: {what})"


def section(df: pd.DataFrame, command: str, seconds: float, first_step: int, last_step: int,
            elapsed: float, heading: str = "##", gain_scale: float | str | None = "auto",
            gain_rule: str = "proportional") -> list[str]:
    """Markdown lines of the experiment: how it was run, the table per style, the closing note."""
    walls = df.groupby("engine")["wall_seconds"].sum()
    lines = [f"{heading} Characters of other proportions", "",
             f"Written by `{command}`. Characters from `locotest.make_character` (the original editor's "
             "construction; 1x height and 1x legs is `instant`), the leg ratio scaling thigh and shin together "
             f"at the same height; {_gains_text(gain_scale, gain_rule)}. Walks of {seconds:g} s at dt 0.5 ms, "
             f"stopped at a fall; speed and step duration over gait steps {first_step}-{last_step}. "
             f"{len(df)} walks in {elapsed:.0f} s of wall time "
             f"({', '.join(f'{e} {walls[e]:.0f} s' for e in dict.fromkeys(df['engine']))} of stepping).", ""]
    for style in dict.fromkeys(df["style"]):
        masses = df[df["style"] == style].drop_duplicates(["height_factor", "leg"]).set_index(
            ["height_factor", "leg"])[["height", "mass"]]
        table = masses.join(walk_map(df, style))
        lines += [f"Style `{style}`: height (m) and mass (kg) of each character; per engine the mean speed and "
                  "step duration of its walk, or when it fell.", "", markdown_table(table, index=True, spec=".3g"), ""]
    lines += [edge_note(df), ""]
    return lines
