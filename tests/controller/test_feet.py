"""One definition of a foot (core foot_of): the body named lFoot or rFoot and the bodies below it."""
import json

import pytest

import locotest
from locotest import _core, character_path, controller_path

ENGINE = locotest.engines()[0]


@pytest.mark.parametrize("character", ["instant", "bipv3"])
def test_foot_bodies_are_both_feet_and_their_toes(character):
    w = _core.World(ENGINE, 5e-4)
    c = w.add_character(character_path(character))
    names = w.body_names(c)
    assert [names[b] for b in w.foot_bodies(c)] == ["lFoot", "rFoot", "lToes", "rToes"]


def test_the_python_world_reports_the_same_feet():
    w = locotest.World(engine=ENGINE)
    c = w.add_character("instant", controller="normal")
    names = w.body_names(c)
    assert sorted(names[b] for b in w.foot_bodies(c)) == ["lFoot", "lToes", "rFoot", "rToes"]


def test_a_character_without_a_left_foot_has_only_right_feet(tmp_path):
    with open(character_path("instant")) as f:
        text = json.dumps(json.load(f)).replace('"lFoot"', '"lHeel"')
    path = tmp_path / "no_left_foot.json"
    path.write_text(text)
    w = _core.World(ENGINE, 5e-4)
    c = w.add_character(str(path))
    names = w.body_names(c)
    assert [names[b] for b in w.foot_bodies(c)] == ["rFoot", "rToes"]
    # the controller finds its feet by the same definition, so it refuses an ankle that carries no foot
    with pytest.raises(ValueError, match="joint 'lAnkle' must carry the body 'lFoot', not 'lHeel'"):
        w.set_controller(c, str(controller_path("normal")))
