"""A recording keeps the world it was made in: the terrain's pieces (poses and full sizes), the gravity and the
time step go into its file and come back; a file without them (written before they were kept) still loads, and
a malformed terrain in a file is refused with the file and the field named."""
import json

import numpy as np
import pytest

import locotest
from locotest import terrain as T


def stairs_walk(**options):
    w = locotest.World("ode", dt=0.001, terrain=[T.staircase(steps=3, distance=1.0), T.plane(20.0, distance=30.0),
                                                 T.box((0.5, 0.2, 0.5), (2.0, 0.1, 0.0), heading_deg=30.0)],
                       **options)
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=30)
    w.run(0.3)
    return w, rec


def rewrite(path, out, edit):
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    meta = json.loads(str(data["meta"]))
    edit(meta)
    np.savez(out, **{**data, "meta": np.array(json.dumps(meta))})
    return out


def test_terrain_gravity_and_dt_round_trip(tmp_path):
    w, rec = stairs_walk(gravity=-9.5)
    assert rec.gravity == [0.0, -9.5, 0.0] and rec.dt == 0.001
    assert rec.terrain.pieces == w.terrain.pieces
    back = locotest.load_recording(rec.save(tmp_path / "stairs.npz"))
    assert back.dt == 0.001 and back.gravity == [0.0, -9.5, 0.0]
    # the pieces as the world built them, not rebuilt from their parameters: every box and plane exactly
    assert [p.kind for p in back.terrain.pieces] == ["staircase", "plane", "box"]
    assert back.terrain.pieces == w.terrain.pieces
    assert back.terrain.core_args() == w.terrain.core_args()
    assert back.terrain.height_at(0.0, 1.65) == pytest.approx(w.terrain_height(0.0, 1.65))
    assert back.metadata()["terrain"] == rec.metadata()["terrain"]


def test_a_world_without_a_gravity_option_records_the_default(tmp_path):
    # every engine has one; the default is the core's option-table default
    w = locotest.World("ode")
    c = w.add_character("instant", controller="normal")
    rec = w.record(c, hz=30)
    w.run(0.1)
    assert rec.gravity == [0.0, w.options["gravity"], 0.0] == [0.0, -9.8, 0.0]
    assert rec.terrain.pieces == [] and rec.metadata()["terrain"] == {"pieces": []}


def test_a_file_without_terrain_or_gravity_loads(tmp_path):
    _, rec = stairs_walk()
    path = rec.save(tmp_path / "new.npz")

    def drop(meta):
        del meta["terrain"], meta["gravity"]
    back = locotest.load_recording(rewrite(path, tmp_path / "old.npz", drop))
    assert back.terrain is None and back.gravity is None
    np.testing.assert_array_equal(back.com_world, rec.com_world)


@pytest.mark.parametrize("edit, field", [
    (lambda m: m["terrain"].update(pieces="x"), "meta.terrain: expected an object with a list 'pieces'"),
    (lambda m: m["terrain"]["pieces"][0]["boxes"][1].update(size=[1, 0, 1]), r"meta.terrain.pieces\[0\].boxes\[1\].size"),
    (lambda m: m["terrain"]["pieces"][1]["planes"][0].update(normal=[0, 2, 0]),
     r"meta.terrain.pieces\[1\].planes\[0\].normal"),
    (lambda m: m["terrain"]["pieces"][2]["boxes"][0].update(center=[0, "a", 0]),
     r"meta.terrain.pieces\[2\].boxes\[0\].center"),
    (lambda m: m["terrain"]["pieces"][0].update(kind="lava"), r"meta.terrain.pieces\[0\].kind"),
    (lambda m: m.update(gravity=[0, "down", 0]), "meta.gravity: expected 3 finite numbers"),
])
def test_a_malformed_terrain_names_the_file_and_field(tmp_path, edit, field):
    _, rec = stairs_walk()
    bad = rewrite(rec.save(tmp_path / "good.npz"), tmp_path / "bad.npz", edit)
    with pytest.raises(ValueError, match=f"bad.npz: {field}"):
        locotest.load_recording(bad)
