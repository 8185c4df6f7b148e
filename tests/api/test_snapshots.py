"""The study's Fig. 2 strips (plotting.snapshots) draw the terrain a walk was on."""
import matplotlib

matplotlib.use("Agg")
import numpy as np
import pytest

from locotest import plotting
from locotest.experiments import run_walk, walk_config


@pytest.fixture(scope="module")
def stairs_walk():
    # the staircase begins 3 m ahead; the normal walk reaches it at about 4.5 s and falls on it at 5.0 s
    return run_walk(walk_config("ode", "instant", "normal", seconds=6.0, hz=30.0,
                                terrain=dict(kind="staircase", params={})))


def terrain_pixels(result, times):
    fig = plotting.snapshots({"ode": result}, times=times)
    fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)
    grey = round(float(plotting.TERRAIN_COLOUR) * 255)
    matplotlib.pyplot.close(fig)
    return int((np.abs(rgb - grey).max(axis=2) <= 2).sum())


def test_a_staircase_walk_draws_the_steps_under_the_feet(stairs_walk):
    assert stairs_walk["terrain"] is not None
    times = (4.0, 4.5, 4.9)
    on_stairs = terrain_pixels(stairs_walk, times)
    flat = terrain_pixels({**stairs_walk, "terrain": None}, times)
    # on flat ground only the edges of other colours pass near the terrain's grey
    assert on_stairs > 10 * max(flat, 100), (on_stairs, flat)


def test_the_step_boxes_are_drawn_at_their_height_and_clipped_to_each_window(stairs_walk):
    fig = plotting.snapshots({"ode": stairs_walk}, times=(4.9,))
    ax = fig.axes[0]
    greys = [p for p in ax.patches if p.get_facecolor()[:3] == matplotlib.colors.to_rgb(plotting.TERRAIN_COLOUR)]
    assert greys
    tops = sorted({round(float(p.get_xy()[:, 1].max()), 6) for p in greys})
    # the staircase's steps rise 0.1 m each (locotest.terrain.staircase's defaults); at 4.9 s the first three are
    # within 0.6 m of the pelvis
    assert tops == pytest.approx([0.1, 0.2, 0.3]), tops
    # cut to the snapshot's window, 0.6 m either side of the pelvis
    assert all(np.abs(p.get_xy()[:, 0]).max() <= 0.6 + 1e-9 for p in greys)
    matplotlib.pyplot.close(fig)


def test_a_flat_walk_result_without_a_terrain_entry_still_draws():
    # a cached result written before walk results carried their terrain
    r = run_walk(walk_config("ode", "instant", "normal", seconds=1.0, hz=30.0))
    assert r["terrain"] is None
    r.pop("terrain")
    fig = plotting.snapshots({"ode": r}, times=(0.5,))
    assert fig.axes[0].get_ylim() == (-0.2, 1.9)
    matplotlib.pyplot.close(fig)
