"""The command line validates every argument itself: a usage error naming the option (exit status 2), never a
traceback, a run that never ends or a table of NaN for a user's mistake (issue 15)."""
import argparse
import math

import pytest

import locotest
from locotest import cli
from locotest.cli import args as cli_args
from locotest import experiments as ex


@pytest.fixture(autouse=True)
def _no_work(monkeypatch):
    # a bad argument must stop the command before any work: each experiment fails the test if it is reached
    def reached(*a, **k):
        raise AssertionError("the command ran with an argument it should have refused")
    for name in ("deviation", "timestep_stability", "push_recovery"):
        monkeypatch.setattr(ex, name, reached)
    from importlib import import_module
    for command in ("bench", "walk", "report"):
        monkeypatch.setattr(import_module(f"locotest.cli.{command}"), "run", reached)


BAD = [
    ("stability --resolution 0", "--resolution"),
    ("stability --resolution -1", "--resolution"),
    ("stability --resolution nan", "--resolution"),
    ("stability --seconds -1", "--seconds"),
    ("stability --seconds inf", "--seconds"),
    ("stability --dt-max 0", "--dt-max"),
    ("stability --dt-max 0.4", "--dt-max"),
    ("stability --resolution 40", "--resolution"),
    ("stability --engines vortex", "--engines"),
    ("stability --processes 0", "--processes"),
    ("push --cycle -1", "--cycle"),
    ("push --cycle 0", "--cycle"),
    ("push --cycle 2", "--cycle"),
    ("push --duration -0.2", "--duration"),
    ("push --back nan", "--back"),
    ("push --character robot", "--character"),
    ("push --body tail", "--body"),
    ("push --csv /no/such/folder/t7.csv", "--csv"),
    ("bench --characters 0", "--characters"),
    ("bench --characters 1,,10", "--characters"),
    ("bench --characters ten", "--characters"),
    ("bench --threads 0", "--threads"),
    ("bench --threads -2,all", "--threads"),
    ("bench --repeats 0", "--repeats"),
    ("bench --steps 0", "--steps"),
    ("bench --engines ode,vortex", "--engines"),
    ("bench --soak -1", "--soak"),
    ("bench --from /no/such/run.json", "--from"),
    ("bench --markdown /no/such/folder/results.md", "--markdown"),
    ("walk --engine vortex", "--engine"),
    ("walk --style moonwalk", "--style"),
    ("walk --style missing.json", "--style"),
    ("walk --character robot", "--character"),
    ("walk --dt 0", "--dt"),
    ("walk --dt -0.001", "--dt"),
    ("walk --dt nan", "--dt"),
    ("walk --dt 5", "--dt"),
    ("walk --seconds -1", "--seconds"),
    ("walk --seconds inf", "--seconds"),
    ("walk --seconds 1e16", "--seconds"),
    ("walk --speed nan", "--speed"),
    ("walk --cycle-duration 0", "--cycle-duration"),
    ("walk --step-width -1", "--step-width"),
    ("walk --heading inf", "--heading"),
    ("compare --steps 0", "--steps"),
    ("compare --first-step -1", "--first-step"),
    ("compare --baseline vortex", "--baseline"),
    ("compare --styles normal,moonwalk", "--styles"),
    ("compare --seconds 0", "--seconds"),
    ("report --processes -3", "--processes"),
    ("report --engines vortex", "--engines"),
]


@pytest.mark.parametrize("argv,option", BAD, ids=[b[0] for b in BAD])
def test_bad_argument_is_a_usage_error(capsys, argv, option):
    with pytest.raises(SystemExit) as e:
        cli.main(argv.split())
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert f"usage: locotest {argv.split()[0]}" in err
    assert f"argument {option}" in err, err
    assert "Traceback" not in err


def test_good_arguments_parse_with_their_defaults():
    p = cli.build_parser()
    a = p.parse_args(["bench"])
    assert a.characters == [1, 10, 100] and a.threads == [1, "all"] and a.engines == locotest.engines()
    a = p.parse_args(["walk", "--engine", locotest.engines()[-1], "--style", "none", "--dt", "0.001"])
    assert a.style == "none" and a.dt == 0.001
    a = p.parse_args(["compare", "--styles", "normal,jump"])
    assert a.styles == ["normal", "jump"]
    a = p.parse_args(["stability"])
    assert a.resolution == 0.1 and a.dt_max == 32.0


def test_a_library_error_is_a_message_not_a_traceback(capsys, monkeypatch):
    # what only the library can see (here: a file's content) ends the command with its message and status 2
    def bad_file(*a, **k):
        raise ValueError("mine.json: bodies[2].mass: expected a mass (kg) in [0.001, 100000], got 1e-16")
    monkeypatch.setattr(ex, "push_recovery", bad_file)
    with pytest.raises(SystemExit) as e:
        cli.main(["push", "--engines", "ode"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "locotest push: error: mine.json: bodies[2].mass" in err and "Traceback" not in err


@pytest.mark.parametrize("fn,good,bad", [
    (cli_args.positive_int, [("1", 1), ("12", 12)], ["0", "-1", "1.5", "x", ""]),
    (cli_args.non_negative_int, [("0", 0)], ["-1", "nan"]),
    (cli_args.positive_float, [("0.5", 0.5), ("1e3", 1000.0)], ["0", "-1", "nan", "inf", "-inf", "x"]),
    (cli_args.non_negative_float, [("0", 0.0)], ["-1e-9", "nan"]),
    (cli_args.finite_float, [("-3", -3.0)], ["nan", "inf"]),
    (cli_args.float_in(0, 1, low_open=True), [("1", 1.0), ("0.5", 0.5)], ["0", "1.5", "nan"]),
    (cli_args.int_in(3, 5), [("3", 3), ("5", 5)], ["2", "6", "4.0"]),
    (cli_args.int_list(1, 10, allow_all=True), [("1,all,3", [1, "all", 3])], ["0", "1,", "11", "all,x"]),
    (cli_args.engine_name, [("ode", "ode")], ["vortex", ""]),
    (cli_args.style_name, [("normal", "normal")], ["moonwalk", "none"]),
    (cli_args.style_or_none, [("none", "none")], ["moonwalk"]),
    (cli_args.character_name, [("bipv3", "bipv3")], ["robot", "nothing/here.json"]),
    (cli_args.output_file, [("t.csv", "t.csv")], ["", "/no/such/folder/t.csv", "/tmp"]),
    (cli_args.input_file, [(__file__, __file__)], ["/no/such/file.json", "/tmp"]),
])
def test_argument_types(fn, good, bad):
    for text, value in good:
        assert fn(text) == value
    for text in bad:
        with pytest.raises(argparse.ArgumentTypeError):
            fn(text)


def test_engine_list_all():
    assert cli_args.engine_list("all") == locotest.engines()
    assert cli_args.engine_list("ode") == ["ode"]
    with pytest.raises(argparse.ArgumentTypeError, match="unknown engine"):
        cli_args.engine_list(",")
    assert math.isfinite(cli_args.finite_float("1e300"))
