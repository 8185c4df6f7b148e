"""Characters and small scenes the conformance checks share."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

import locotest


# generated characters the model checks also build (locotest.make_character): far from instant in every
# parameter, one light and short, one heavy and tall
GENERATED = {
    "generated-short": dict(height=0.7 * 1.762506, thigh=1.15, shin=1.15, hip_width=0.8, foot_width=0.9),
    "generated-tall": dict(height=1.3 * 1.762506, upper_arm=0.8, forearm=1.2, trunk=1.1, foot_length=1.2,
                           mass=110.0),
}


@pytest.fixture(params=["bipv3", "instant", *GENERATED])
def model_character(request, tmp_path_factory) -> str:
    """A shipped character's name, or the path of a generated one (written once per session)."""
    name = request.param
    if name not in GENERATED:
        return name
    path = tmp_path_factory.getbasetemp() / f"{name}.json"
    if not path.is_file():
        locotest.make_character(path, name=name, **GENERATED[name])
    return str(path)


def description(name: str) -> dict:
    """The character file of a shipped character (or a path), as a dict."""
    return json.loads(Path(locotest.character_path(name)).read_text())


def root_listed_last(tmp_path: Path, name: str = "instant") -> str:
    """A copy of a character file whose bodies are listed with the root last; returns its path."""
    d = description(name)
    root = next(b for b in d["bodies"] if b["name"] == d["root"])
    d["bodies"] = [b for b in d["bodies"] if b is not root] + [root]
    path = tmp_path / f"{name}_root_last.json"
    path.write_text(json.dumps(d))
    return str(path)


def subtree(w: locotest.World, c: int, body: int) -> set[int]:
    """The bodies hanging from ``body`` (itself included)."""
    pairs = w.joint_parents_children(c)
    out, todo = set(), [body]
    while todo:
        b = todo.pop()
        out.add(b)
        todo += [child for parent, child in pairs if parent == b]
    return out


def box_character(tmp_path: Path, name: str = "instant", body: str = "lFoot") -> str:
    """A one-body character: ``body`` of ``name`` alone, resting on the ground; returns its path."""
    d = description(name)
    b = dict(next(b for b in d["bodies"] if b["name"] == body), name="box")
    half = b["shapes"][0]["size"][1] / 2
    b["position"] = [0.0, half, 0.0]
    one = dict(d, name="box", root="box", root_position=[0.0, half, 0.0], height=2 * half, bodies=[b], joints=[])
    one.pop("start_state", None)
    path = tmp_path / "box.json"
    path.write_text(json.dumps(one))
    return str(path)


def anchor(w: locotest.World, c: int, name: str, joint: str):
    """World position of a joint's anchor, from its parent body and the character file (any pose)."""
    from helpers import quat_to_matrix

    j = w.joint_names(c).index(joint)
    parent, _ = w.joint_parents_children(c)[j]
    spec = next(x for x in description(name)["joints"] if x["name"] == joint)
    R = quat_to_matrix(w.body_orientations(c)[[parent]])[0]
    return w.body_positions(c)[parent] + R @ spec["anchor_parent"]


def angular_momentum(w: locotest.World, c: int, bodies, point):
    """Angular momentum (kg m^2 / s) of ``bodies`` about a world point."""
    import numpy as np
    from helpers import quat_to_matrix

    bodies = sorted(bodies)
    m, inertia = w.body_masses(c)[bodies], w.body_inertias(c)[bodies]
    R = quat_to_matrix(w.body_orientations(c)[bodies])
    x, v = w.body_positions(c)[bodies], w.body_linear_velocities(c)[bodies]
    om = w.body_angular_velocities(c)[bodies]
    own = np.einsum("nij,nj,nkj,nk->ni", R, inertia, R, om)  # R diag(I) R^T omega
    return (own + m[:, None] * np.cross(x - point, v)).sum(axis=0)


