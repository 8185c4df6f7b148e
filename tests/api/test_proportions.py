"""locotest.experiments.proportions: the grid of generated characters, the tables, the figure; its note and section
(locotest.report.proportions)."""
import math

import pandas as pd
import pytest

from locotest.experiments import Sweep, proportions as prop
from locotest.report import proportions as text


def test_the_grid_spans_the_heights_and_legs():
    grid = prop.character_grid()
    assert len(grid) == len(prop.HEIGHTS) * len(prop.LEGS)
    assert {(c["height_factor"], c["leg"]) for c in grid} == {(h, l) for h in prop.HEIGHTS for l in prop.LEGS}
    one = next(c for c in grid if c["height_factor"] == 1.0 and c["leg"] == 1.0)
    assert one["params"] == dict(height=prop.INSTANT_HEIGHT, thigh=1.0, shin=1.0)
    quick = {(c["height_factor"], c["leg"]) for c in prop.quick_grid()}
    assert quick == {(0.7, 1.0), (1.3, 1.0), (1.0, 0.85), (1.0, 1.15)}


def test_a_small_grid_on_ode_gives_one_row_per_walk(tmp_path):
    grid = prop.character_grid((1.0, 1.3), (1.0,))
    df = prop.proportions(["ode"], ("normal",), grid, seconds=3.0, first_step=1, last_step=4,
                          sweep=Sweep(cache_dir=None, processes=1, progress=False))
    assert list(df["height_factor"]) == [1.0, 1.3] and set(df["engine"]) == {"ode"}
    inst = df.iloc[0]
    assert inst["walks"] and math.isfinite(inst["speed"]) and inst["step_duration"] == pytest.approx(0.6, abs=0.02)
    assert df.iloc[1]["mass"] == pytest.approx(1.3 ** 3 * inst["mass"], rel=1e-9)
    assert df.iloc[1]["height"] == pytest.approx(1.3 * inst["height"], rel=1e-9)
    table = prop.walk_map(df)
    assert list(table.columns) == ["ode"] and "m/s" in table.loc[(1.0, 1.0), "ode"]
    lines = text.section(df, "test", 3.0, 1, 4, 1.0)
    assert any("| 1 | 1 | 1.76 | 50.4 |" in line for line in lines)
    prop.figure(df).savefig(tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 5000


def _frame(outcomes):
    rows = [dict(engine=e, style="normal", height_factor=h, leg=1.0, walks=w, fall_time=float("nan") if w else 1.0,
                 diverged=False, speed=0.7 if w else float("nan"), step_duration=0.6 if w else float("nan"),
                 height=1.0, mass=1.0, wall_seconds=1.0)
            for e, per in outcomes.items() for h, w in per.items()]
    return pd.DataFrame(rows)


def test_the_note_says_whether_the_edge_depends_on_the_engine():
    same = _frame({"a": {0.7: False, 1.0: True}, "b": {0.7: False, 1.0: True}})
    note = text.edge_note(same)
    assert "1 of 2 characters walk on every engine" in note and "falls on every engine: 0.7x height" in note
    assert "the edge is the same on every engine" in note
    split = _frame({"a": {0.7: True, 1.0: True}, "b": {0.7: False, 1.0: True}})
    assert "the edge depends on the engine: 0.7x / 1x walks on a only" in text.edge_note(split)
    assert prop.walk_map(split).loc[(0.7, 1.0), "b"] == "falls at 1.0 s"


def test_the_note_names_walks_that_hardly_advance():
    df = _frame({"a": {0.85: True, 1.0: True}})
    df.loc[df["height_factor"] == 0.85, "speed"] = -0.02
    assert "stays up but makes under 25% of the best walk's speed the way the style asks: 0.85x / 1x on a " \
        "(-0.02 m/s)" in text.edge_note(df)
    assert "stays up but" not in text.edge_note(_frame({"a": {1.0: True}}))
    # wire asks to walk backwards: a steady backward walk is not slow; inplace asks for no speed at all
    back = _frame({"a": {0.85: True, 1.0: True}}).assign(style="wire", speed=-0.4)
    assert "stays up but" not in text.edge_note(back)
    assert "stays up but" not in text.edge_note(df.assign(style="inplace"))
    assert text.edge_note(_frame({"a": {1.0: True}})).startswith("**normal**: 1 of 1 characters walk on a.")
