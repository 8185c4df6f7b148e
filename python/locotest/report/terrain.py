"""The text of the terrain experiment (:mod:`locotest.experiments.terrain`): the outcome table as Markdown,
where the walk stops working in sentences, and the ``terrain`` section of a results file."""
from __future__ import annotations

import pandas as pd

from .. import build_info
from ..results import machine, markdown_table, stamp


def _adaptations(df: pd.DataFrame) -> list:
    return list(dict.fromkeys(df["adaptation"])) if "adaptation" in df else ["off"]


def _cell(r) -> str:
    if r["outcome"] == "falls":
        return f"falls {r['fall_time']:.1f} s ({r['where']})"
    return f"{r['outcome']} {r['progress']:.1f} m ({r['where']})"


def markdown(df: pd.DataFrame) -> str:
    """The outcome table as Markdown: one row per engine and terrain; with one terrain adaptation its columns
    (outcome, fall time, where, progress, ...), with several a column per adaptation (outcome, then the fall
    time or the progress, and where)."""
    if len(_adaptations(df)) > 1:
        keys = ["engine", "terrain", "step_height"]
        rows = []
        for key, g in df.groupby(keys, sort=False):
            row = dict(zip(keys, key))
            for _, r in g.iterrows():
                row[f"adaptation {r['adaptation']}"] = _cell(r)
            rows.append(row)
        return markdown_table(pd.DataFrame(rows).rename(columns={"step_height": "step_height (m)"}), spec=".3g")
    d = df.drop(columns=["angle_deg", "walks"] + (["adaptation"] if "adaptation" in df else [])).rename(columns={"step_height": "step_height (m)", "progress": "progress (m)",
                                                         "fall_time": "fall_time (s)", "wall_s": "wall (s)"})
    return markdown_table(d, spec=".3g")


def summary(df: pd.DataFrame) -> str:
    """Where the walk stops working, per engine, in sentences computed from the table."""
    lines = []
    several = len(_adaptations(df)) > 1
    keys = ["engine", "adaptation"] if "adaptation" in df else ["engine"]
    for key, g in df.groupby(keys, sort=False):
        e = f"{key[0]}, adaptation {key[1]}" if several else (key[0] if isinstance(key, tuple) else key)
        s = g[g["angle_deg"].notna() & (g["angle_deg"] != 0)]
        parts = []
        for sign, part in (("up", s[s["angle_deg"] > 0]), ("down", s[s["angle_deg"] < 0])):
            if not len(part):
                continue
            part = part.assign(a=part["angle_deg"].abs()).sort_values("a")
            parts.append(f"{sign} " + ", ".join(f"{a:g} deg {o}" for a, o in zip(part["a"], part["outcome"])))
        flat = g[g["angle_deg"] == 0]
        if len(flat):
            parts.insert(0, f"flat {flat['outcome'].iloc[0]} ({flat['progress'].iloc[0]:.1f} m)")
        st = g[g["terrain"].str.startswith("stairs")]
        parts += [f"{name} at step height +{h:g} m {o} ({where})"
                  for name, h, o, where in zip(st["terrain"], st["step_height"], st["outcome"], st["where"])]
        other = g[g["angle_deg"].isna() & ~g["terrain"].str.startswith("stairs")]
        parts += [f"{name} {o} ({where})" for name, o, where in zip(other["terrain"], other["outcome"], other["where"])]
        lines.append(f"- {e}: " + "; ".join(parts) + ".")
    return "\n".join(lines)


DESCRIPTION = ("instant, normal walk, style unchanged; dt 0.5 ms. Slopes: flat ground to 1 m ahead, then a 10 m "
               "ramp at the angle (up: onto a plateau; down: from a plateau at 0 m to the ground below), 6 m wide. "
               "Stairs: the editor's start-up scene, four steps of 0.1 m rise and 0.3 m run from 3 m ahead (6 m wide), climbed "
               "with the style's swing height and with a higher requested step height (the controller's "
               "`step_height`). A walk stops at a fall: a body other than the feet touching the ground or the "
               "terrain, or the root under 0.35 m above the terrain under it. 'stalls': no fall, but less than half "
               "the progress of the flat walk in the same time. 'where': the root's position along "
               "the slope at the fall or the end; for the stairs, the highest step a loaded foot stood on. "
               "'progress': the root's displacement along the heading. 'wall': the run's wall time on one core. "
               "Also: more staircases of other rises; 'rough +-2 cm': `terrain.rough(0.02, seed=0)`, 10 m of 0.3 m "
               "cells from 1 m ahead; 'single step 0.1 m': up onto a 1.5 m block 2 m ahead and down; 'stepping "
               "stones': eight 0.35 m stones 0.1 m apart over a 0.3 m pit from 2 m ahead.")


def section(df: pd.DataFrame, command: str, seconds: float) -> str:
    """The body of the ``terrain`` results section: what ran, the build stamp, the table, the summary."""
    total = df["wall_s"].sum()
    return "\n".join([
        "## The normal walk on slopes and stairs", "",
        f"Written by `{command}`. {DESCRIPTION} Walks of {seconds:g} s; {len(df)} runs, "
        f"{total:.0f} s of wall time in all.", "",
        stamp(build_info(), machine()), "",
        markdown(df), "",
        summary(df), "",
        agreement(df), "",
        ADAPTATION_TEXT, ""])


ADAPTATION_TEXT = (
    "The controller adds the original's unplanned-for height to its swing-foot target: 1.5 x the terrain height "
    "0.1 s ahead of the swing foot (docs/controller.md, Terrain). Its swing heights are otherwise world heights, "
    "as if the ground were at y = 0. Adaptation 'off' is that, the original controller; 'swing' measures the "
    "swing heights from the ground under the swing start and the predicted foothold; 'full' also leans the torso "
    "with the slope and adds gravity's pull along it to the virtual force (World.add_character(..., "
    "terrain_adaptation=...)).")


LIMITS_SECTION = "terrain-limits"


def limits_markdown(df: pd.DataFrame) -> str:
    """The terrain limits as Markdown: one row per engine, a column per edge and adaptation."""
    rows = []
    for e, g in df.groupby("engine", sort=False):
        row = dict(engine=e)
        for _, r in g.iterrows():
            v = f"{r['survived']:g}" + ("+" if r["capped"] else "")
            row[f"{r['edge']} ({r['unit']}), {r['adaptation']}"] = v
        rows.append(row)
    return markdown_table(pd.DataFrame(rows))


def limits_section(df: pd.DataFrame, command: str, seconds: float, bisections: int) -> str:
    """The body of the ``terrain-limits`` results section."""
    from ..experiments.terrain import LIMIT_GRIDS, SLOPE, STAIRS

    grids = "; ".join(f"{k} {', '.join(f'{v:g}' for v in g)}" for k, g in LIMIT_GRIDS.items())
    return "\n".join([
        "## Terrain limits: the largest slope and stair rise the normal walk crosses", "",
        f"Written by `{command}`. instant, normal walk, dt 0.5 ms, walks of {seconds:g} s. A walk crosses a slope "
        f"(flat ground to {SLOPE['distance']:g} m ahead, then a {SLOPE['length']:g} m ramp) when it does not fall "
        f"and its root gets at least half-way along the ramp (a walk that stalls at its foot does not); a staircase (the editor's: {STAIRS['steps']} steps of "
        f"{STAIRS['run']:g} m run from {STAIRS['distance']:g} m ahead, of the rise tried) when it does not fall and "
        "a loaded foot stands on the top step. Values go up the grid to the first that is not crossed, then "
        f"{bisections} bisection(s): the figure is the largest tried value below which every tried value was "
        "crossed (0: the first grid value fails; '+': the whole grid crossed). Grids: " + grids + ". "
        f"{len(df)} searches, {int(df['probes'].sum())} walks.", "",
        stamp(build_info(), machine()), "",
        limits_markdown(df), "",
        ADAPTATION_TEXT, ""])


def agreement(df: pd.DataFrame) -> str:
    """Whether the outcome of each terrain depends on the engine, in a sentence computed from the table."""
    several = len(_adaptations(df)) > 1
    keys = ["terrain", "step_height"] + (["adaptation"] if several else [])
    same, differ = [], []
    for key, g in df.groupby(keys, sort=False):
        name, h = key[0], key[1]
        label = name + (f" (step height +{h:g} m)" if name.startswith("stairs") else "") + (
            f" [{key[2]}]" if several else "")
        outcomes = dict(zip(g["engine"], g["outcome"]))
        if len(set(outcomes.values())) == 1:
            same.append(f"{label}: {next(iter(outcomes.values()))}")
        else:
            differ.append(f"{label}: " + ", ".join(f"{e} {o}" for e, o in outcomes.items()))
    n = df["engine"].nunique()
    text = f"Same outcome on all {n} engines: " + ("; ".join(same) if same else "none") + "."
    if differ:
        text += " The engine decides the outcome on: " + "; ".join(differ) + "."
    return text
