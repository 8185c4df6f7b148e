"""``fix_root`` holds the character's root, whichever body the file lists first."""
import numpy as np

import locotest
from scenes import root_listed_last
from tolerances import tol


def test_fix_root_holds_the_root_when_it_is_not_body_0(engine, tmp_path):
    w = locotest.World(engine=engine)
    c = w.add_character(root_listed_last(tmp_path), position=(0, 1.5, 0), start="identity")
    r = w.root_body(c)
    assert w.body_names(c)[r] == "pelvis" and r == len(w.body_names(c)) - 1
    dof = w.degrees_of_freedom(c)
    w.fix_root(c)
    assert w.degrees_of_freedom(c) in (dof - 6, -1)
    before = w.body_states(c)
    w.step(1000)  # 0.5 s: the figure hangs from its held pelvis under gravity
    after = w.body_states(c)
    moved = np.linalg.norm(after[r, :3] - before[r, :3])
    assert moved < tol("fix_root_drift", engine), f"{engine}: the held root moved {moved * 100:.3f} cm"
    others = [b for b in range(len(after)) if b != r]
    assert np.abs(after[others, :3] - before[others, :3]).max() > 1e-3, "nothing but the root was held"


def test_a_released_root_falls(engine):
    w = locotest.World(engine=engine)
    c = w.add_character("instant", position=(0, 1.5, 0), start="identity")
    r = w.root_body(c)
    w.fix_root(c)
    w.step(200)
    y = w.body_positions(c)[r, 1]
    w.fix_root(c, False)
    w.step(200)
    assert w.body_positions(c)[r, 1] < y - 0.01
