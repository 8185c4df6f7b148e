"""A state set is the state read back; adding a character leaves the others' states alone."""
import numpy as np

import locotest
from tolerances import expect_failure, tol


def test_set_state_round_trips(engine, character, request):
    expect_failure(request, "set_state_round_trip", engine, character)
    w = locotest.World(engine=engine)
    c = w.add_character(character, controller="normal")
    w.step(600)
    earlier = w.body_states(c)
    w.step(400)
    now = w.body_states(c)
    t = tol("set_state_round_trip", engine)
    for s in (earlier, now):  # a state from the past, then the present again
        w.set_state(c, s)
        d = np.abs(w.body_states(c) - s).max()
        assert d < t, f"{engine}: the state read back is {d:.3g} off the state set"


def test_adding_a_character_keeps_the_others_state(engine):
    # in a shared engine world some engines rebuild their model for every new character
    w = locotest.World(engine=engine, shared_world=True)
    a = w.add_character("instant", controller="normal")
    w.step(1000)
    before = w.body_states(a)
    b = w.add_character("bipv3", controller="normal", offset=(2, 0, 0))
    np.testing.assert_allclose(w.body_states(a), before, rtol=0, atol=tol("add_character_keeps_state", engine))
    w.run(1.0, stop_on_fall=True)
    assert not w.fallen(a) and not w.fallen(b)
