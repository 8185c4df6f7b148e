"""The text of the terrain experiment (:mod:`locotest.experiments.terrain`): the outcome table as Markdown,
where the walk stops working in sentences, and the ``terrain`` section of a results file."""
from __future__ import annotations

import pandas as pd

from .. import build_info
from ..results import machine, markdown_table, stamp


def markdown(df: pd.DataFrame) -> str:
    """The outcome table as Markdown (one row per engine and terrain)."""
    d = df.drop(columns=["angle_deg", "walks"]).rename(columns={"step_height": "step_height (m)", "progress": "progress (m)",
                                                         "fall_time": "fall_time (s)", "wall_s": "wall (s)"})
    return markdown_table(d, spec=".3g")


def summary(df: pd.DataFrame) -> str:
    """Where the walk stops working, per engine, in sentences computed from the table."""
    lines = []
    for e, g in df.groupby("engine", sort=False):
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
        st = g[g["angle_deg"].isna()]
        parts += [f"stairs at step height +{h:g} m {o} ({where})"
                  for h, o, where in zip(st["step_height"], st["outcome"], st["where"])]
        lines.append(f"- {e}: " + "; ".join(parts) + ".")
    return "\n".join(lines)


DESCRIPTION = ("instant, normal walk, style unchanged; dt 0.5 ms. Slopes: flat ground to 1 m ahead, then a 10 m "
               "ramp at the angle (up: onto a plateau; down: from a plateau at 0 m to the ground below), 6 m wide. "
               "Stairs: the editor's start-up scene, four steps of 0.1 m rise and 0.3 m run from 3 m ahead, climbed "
               "with the style's swing height and with a higher requested step height (the controller's "
               "`step_height`). A walk stops at a fall: a body other than the feet touching the ground or the "
               "terrain, or the root under 0.35 m above the terrain under it. 'stalls': no fall, but less than half "
               "the progress of the flat walk in the same time. 'where': the root's position along "
               "the slope at the fall or the end; for the stairs, the highest step a loaded foot stood on. "
               "'progress': the root's displacement along the heading. 'wall': the run's wall time on one core.")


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
        "The controller's swing-foot heights are world heights (docs/controller.md, swing-ankle target): it plans "
        "every step as if the ground were at y = 0. The original adds 1.5 x the terrain height ahead of the swing "
        "foot to them, which this controller leaves out (0 on flat ground); only the requestable parameters "
        "(speed, step height, step width) adapt it here.", ""])


def agreement(df: pd.DataFrame) -> str:
    """Whether the outcome of each terrain depends on the engine, in a sentence computed from the table."""
    keys = ["terrain", "step_height"]
    same, differ = [], []
    for (name, h), g in df.groupby(keys, sort=False):
        label = name + (f" (step height +{h:g} m)" if name.startswith("stairs") else "")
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
