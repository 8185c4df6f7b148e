"""Every engine's options are declared once (name, type, default, range, doc): the World reports exactly the
declared defaults, accepts every value the declaration allows and rejects the rest with a message that names
the option, the engine, the value and what is accepted."""
import math

import pytest

import locotest


def declared(engine):
    return locotest.engine_options(engine)


def test_every_option_has_a_doc_and_a_type(engine):
    for o in declared(engine):
        assert o["doc"].strip(), f"{engine}: option {o['name']} has no doc"
        assert o["type"] in ("number", "integer", "flag", "word")
        if o["type"] == "word":
            assert o["default"] in o["choices"]


def test_the_world_reports_the_declared_defaults(engine):
    assert locotest.World(engine).options == {o["name"]: o["default"] for o in declared(engine)}


def bad_values(o):
    """Values the declaration rejects, with the text the message must carry."""
    wrong_type = {"number": "many", "integer": 2.5, "flag": 1, "word": 3}[o["type"]]
    out = [wrong_type]
    if o["type"] in ("number", "integer"):
        out.append(math.nan if o["type"] == "number" else None)
        if o["min"] is not None:
            out.append(o["min"] - (1 if o["type"] == "integer" else max(1e-9, abs(o["min"]) * 1e-6)))
        if o["max"] is not None:
            out.append(o["max"] + (1 if o["type"] == "integer" else max(1e-9, abs(o["max"]) * 1e-6)))
    if o["type"] == "word":
        out.append("no-such-choice")
    return [v for v in out if v is not None]


def test_values_outside_a_declaration_are_rejected_by_name(engine):
    for o in declared(engine):
        for v in bad_values(o):
            with pytest.raises(ValueError) as e:
                locotest.World(engine, **{o["name"]: v})
            msg = str(e.value)
            assert f"option '{o['name']}' of engine '{engine}'" in msg and o["accepts"] in msg, msg


def test_values_at_the_ends_of_a_range_are_accepted(engine):
    for o in declared(engine):
        for end, is_open in (("min", "min_open"), ("max", "max_open")):
            if o["type"] in ("number", "integer") and o[end] is not None and not o[is_open]:
                value = int(o[end]) if o["type"] == "integer" else o[end]
                try:
                    assert locotest.World(engine, **{o["name"]: value}).options[o["name"]] == value
                except ValueError as e:
                    # a rule across options (mujoco's contact_timeconst and contact_dampratio go together)
                    # may refuse one alone; it must say so, not blame the value's range
                    assert "go together" in str(e), str(e)


def test_unknown_option_lists_the_accepted_ones(engine):
    with pytest.raises(ValueError, match=f"unknown option 'no_such_option' for engine '{engine}'; accepted: "):
        locotest.World(engine, no_such_option=1.0)
