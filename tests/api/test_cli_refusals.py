"""What a command will refuse, it refuses before it starts (issue 25): an unreachable --scheduler, a video option
the render would reject, a typo of a subcommand's option (that subcommand's usage), a --grid echoed as typed; a
library's refusal without a doubled prefix; the walk plot titled with the character's name."""
import subprocess
import sys

import pytest

import locotest
from helpers import recorded_walk
from locotest import cli
from locotest.experiments import runner

# a port nothing listens on (the discard service's; refused at once on loopback)
NOWHERE = "tcp://127.0.0.1:9"


def locotest_command(*args, timeout=120):
    """Runs `locotest ARGS` as a user would, in a process of its own."""
    return subprocess.run([sys.executable, "-m", "locotest.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def scheduler_commands() -> list[str]:
    """Every subcommand that takes --scheduler, read from the parser."""
    p = cli.build_parser()
    sub = next(a for a in p._actions if a.dest == "command")
    return [name for name, q in sub.choices.items() if any("--scheduler" in a.option_strings for a in q._actions)]


@pytest.fixture
def no_work(monkeypatch):
    # every command's run fails the test if it is reached
    from importlib import import_module

    def reached(*a, **k):
        raise AssertionError("the command started its run with an option it should have refused")
    for module in set(cli.COMMANDS.values()):
        monkeypatch.setattr(import_module(f"locotest.cli.{module}"), "run", reached)
    cli_main = cli.main
    return cli_main


# -- an unreachable scheduler --------------------------------------------------------------------------------

def test_an_unreachable_scheduler_is_a_usage_error_not_a_traceback(tmp_path):
    r = locotest_command("compare", "--engines", "ode", "--scheduler", NOWHERE, "--csv", str(tmp_path / "t5.csv"))
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and "usage: locotest compare" in r.stderr
    assert f"argument --scheduler: no Dask scheduler answered at '{NOWHERE}' within 2 s" in r.stderr, r.stderr
    assert not (tmp_path / "t5.csv").exists()


def test_every_command_with_a_scheduler_connects_before_its_run(no_work, monkeypatch, capsys):
    commands = scheduler_commands()
    assert {"compare", "stability", "push", "report", "robustness", "sensitivity", "terrain", "proportions"} <= \
        set(commands)
    tried = []

    def unreachable(self):
        tried.append(self.connect_timeout)
        raise ConnectionError(f"Sweep: no Dask scheduler answered at {self._scheduler!r} within 2 s")
    monkeypatch.setattr(runner.Sweep, "connect", unreachable)
    for command in commands:
        with pytest.raises(SystemExit) as e:
            no_work([command, "--scheduler", NOWHERE])
        err = capsys.readouterr().err
        assert e.value.code == 2, command
        assert f"usage: locotest {command}" in err and "argument --scheduler" in err, err
    assert tried == [2.0] * len(commands)


@pytest.mark.parametrize("address, message", [(a, "expected an address such as tcp://host:8786") for a in
                                              ("", "tcp://", "host", "tcp://host:99999", "a b:1")] +
                         [("ftp://host:8786", "unknown protocol 'ftp'")])
def test_a_malformed_scheduler_address_is_refused_without_connecting(address, message, no_work, capsys):
    with pytest.raises(SystemExit) as e:
        no_work(["robustness", "--scheduler", address])
    assert e.value.code == 2 and f"argument --scheduler: {message}" in capsys.readouterr().err


def test_the_sweep_names_an_unreachable_scheduler():
    with pytest.raises(ConnectionError, match="no Dask scheduler answered at 'tcp://127.0.0.1:9' within 0.5 s"):
        runner.Sweep(scheduler=NOWHERE, connect_timeout=0.5, cache_dir=None).connect()
    with pytest.raises(ValueError, match="connect_timeout must be a number of seconds > 0"):
        runner.Sweep(scheduler=NOWHERE, connect_timeout=0)


# -- options checked before the run, no partial file ---------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    (["--width", "641"], "argument --width: expected an even whole number in [16, 4096], got 641"),
    (["--height", "4320"], "argument --height: expected an even whole number in [16, 4096], got 4320"),
    (["--start", "2", "--end", "1"], "argument --end: end (1.0) must not be before start (2.0)"),
    (["--start", "7", "--seconds", "6"], "argument --start: expected at most the fresh walk's --seconds (6)"),
    (["--layout", "grid"], "argument --layout: invalid choice: 'grid'"),
])
def test_locotest_video_refuses_before_the_walk_and_writes_nothing(tmp_path, args, message):
    out = tmp_path / "walk.mp4"
    r = locotest_command("video", "--out", str(out), "--quiet", *args)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "usage: locotest video" in r.stderr, r.stderr
    assert message in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_locotest_video_refuses_an_output_it_cannot_write(tmp_path, no_work, capsys):
    with pytest.raises(SystemExit) as e:
        no_work(["video", "--out", str(tmp_path / "walk.avi")])
    assert e.value.code == 2 and "argument --out: path must end in .mp4 or .gif" in capsys.readouterr().err


@pytest.fixture(scope="module")
def short_recording():
    return recorded_walk(0.3)


@pytest.mark.parametrize("kw, message", [
    (dict(layout="grid"), "layout must be one of side, overlay, got 'grid'"),
    (dict(width=641), "width must be an even number"),
    (dict(start=2.0, end=1.0), r"end \(1.0\) must not be before start \(2.0\)"),
    (dict(samples=-1), "samples must be a whole number in 0..16"),
    (dict(distance=0.0), "distance must be a finite number > 0"),
])
def test_render_video_checks_its_options_before_it_opens_a_file(short_recording, tmp_path, kw, message):
    from locotest import render
    with pytest.raises(ValueError, match=message):
        render.render_video(short_recording, tmp_path / "walk.mp4", **kw)
    assert list(tmp_path.iterdir()) == []
    # the same check, without the recordings, for a caller that has still to walk
    with pytest.raises(ValueError, match=message):
        render.check_options(**kw)


def test_a_render_that_fails_part_way_leaves_no_partial_file_and_keeps_an_old_one(short_recording, tmp_path,
                                                                                 monkeypatch, capfd):
    import numpy as np

    from locotest import render
    old = tmp_path / "walk.mp4"
    old.write_bytes(b"the video of yesterday")

    def frames_then_failure(*a, **k):
        yield np.zeros((480, 640, 3), np.uint8)
        yield np.zeros((480, 640, 3), np.uint8)
        raise RuntimeError("the renderer died")
    monkeypatch.setattr(render, "_frames", frames_then_failure)
    for name in ("walk.mp4", "walk.gif"):
        with pytest.raises(RuntimeError, match="the renderer died"):
            render.render_video(short_recording, tmp_path / name)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.mp4"]
    assert old.read_bytes() == b"the video of yesterday"

    def no_frame(*a, **k):
        raise RuntimeError("the renderer died at once")
        yield
    monkeypatch.setattr(render, "_frames", no_frame)
    with pytest.raises(RuntimeError, match="at once"):
        render.render_video(short_recording, tmp_path / "new.mp4")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.mp4"]
    assert "No frames have been written" not in capfd.readouterr().err


@pytest.mark.parametrize("argv, message", [
    ("export --format bvh --engines ode,mujoco", "argument --format: bvh takes one recording, got 2 engines"),
    ("export --format mjcf --out /no/such/folder/x.xml", "argument --out"),
    ("robustness --body tail", "argument --body: unknown body 'tail'"),
    ("robustness --out {file}", "argument --out: expected a folder, got the file"),
    ("sensitivity --n 3", "argument --n: expected a power of 2"),
    ("sensitivity --seconds 2", "argument --seconds: expected at least 3 s"),
    ("walk --out {file}", "argument --out: expected a folder, got the file"),
    ("proportions --engines vortex", "argument --engines: unknown engine(s) vortex"),
    ("proportions --styles moonwalk", "argument --styles: unknown style 'moonwalk'"),
    ("proportions --heights 0.3", "argument --heights/--legs: height factor 0.3"),
    ("proportions --gain-scale -1", "argument --gain-scale: expected auto, none or a number > 0"),
    ("terrain --engines ode-plugin", "argument --engines: unknown engine(s) ode-plugin"),
    ("terrain --adaptations off,on", "argument --adaptations: unknown adaptation(s) on; expected a comma-separated "
     "list of off, swing, full"),
    ("make-character /no/such/folder/c.json", "argument path: no folder"),
])
def test_options_a_run_would_reject_are_refused_before_it(argv, message, no_work, capsys, tmp_path):
    if "mujoco" in argv and "mujoco" not in locotest.engines():
        pytest.skip("needs two engines")
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    argv = argv.format(file=a_file).split()
    with pytest.raises(SystemExit) as e:
        no_work(argv)
    err = capsys.readouterr().err
    assert e.value.code == 2 and f"usage: locotest {argv[0]}" in err and message in err, err


# -- a typo of a subcommand's option -------------------------------------------------------------------------

def test_a_typo_prints_the_subcommands_usage():
    r = locotest_command("walk", "--secnds", "3")
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "usage: locotest walk" in r.stderr and "locotest walk: error: unrecognized arguments: --secnds" in r.stderr
    assert "{walk,compare" not in r.stderr  # not the top level's usage


@pytest.mark.parametrize("command", list(cli.COMMANDS))
def test_every_subcommand_reports_its_own_typos(command, no_work, capsys, tmp_path):
    needed = {"make-character": [str(tmp_path / "c.json")], "export": ["--format", "mjcf"]}.get(command, [])
    with pytest.raises(SystemExit) as e:
        no_work([command, *needed, "--no-such-option", "1"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and f"usage: locotest {command}" in err, err
    assert f"locotest {command}: error: unrecognized arguments: --no-such-option" in err, err


# -- a typed spec is echoed as typed --------------------------------------------------------------------------

@pytest.mark.parametrize("grid, message", [
    ("100:50:10", "expected FIRST <= LAST in FIRST:LAST:STEP, got '100:50:10'"),
    ("100:200:0", "expected a STEP > 0 in FIRST:LAST:STEP, got '100:200:0'"),
    ("0:200:50", "expected a FIRST > 0 N in FIRST:LAST:STEP, got '0:200:50'"),
    ("300,200", "expected ascending magnitudes (N), got '300,200'"),
    ("100,nan", "expected finite magnitudes > 0 N, got '100,nan'"),
    (",", "expected FIRST:LAST:STEP or comma-separated magnitudes (N), got ','"),
    ("1:1e9:1", "expected at most 10000 magnitudes, got '1:1e9:1'"),
])
def test_a_bad_grid_is_echoed_as_typed(grid, message, no_work, capsys):
    with pytest.raises(SystemExit) as e:
        no_work(["robustness", "--grid", grid])
    err = capsys.readouterr().err
    assert e.value.code == 2 and f"argument --grid: {message}" in err, err
    assert "got []" not in err


def test_the_grid_subprocess_refusal_echoes_what_was_typed():
    r = locotest_command("robustness", "--grid", "100:50:10")
    assert r.returncode == 2 and "Traceback" not in r.stderr and "'100:50:10'" in r.stderr and "got []" not in r.stderr


# -- one prefix ------------------------------------------------------------------------------------------------

def test_a_library_refusal_has_one_prefix(monkeypatch, capsys):
    from locotest.experiments import knobs
    monkeypatch.setattr(knobs, "sensitivity", lambda *a, **k: (_ for _ in ()).throw(
        ValueError("sensitivity: seconds must be at least speed_from + 1 = 3.0, got 2")))
    with pytest.raises(SystemExit) as e:
        cli.main(["sensitivity", "--engines", "ode", "--out", ""])
    err = capsys.readouterr().err
    assert e.value.code == 2
    assert "locotest sensitivity: error: seconds must be at least" in err and "error: sensitivity:" not in err, err


# -- the walk plot's title -------------------------------------------------------------------------------------

def test_the_walk_plot_is_titled_with_the_characters_name(tmp_path, monkeypatch, capsys):
    from locotest import gait
    path = tmp_path / "tall.json"
    locotest.make_character(path, name="Tall one", height=1.9)
    titles = []
    monkeypatch.setattr(gait, "plot_walk", lambda rec, s, p, title="": titles.append(title))
    cli.main(["walk", "--character", str(path), "--seconds", "0.5", "--video-seconds", "0", "--quiet",
              "--out", str(tmp_path / "out")])
    assert titles == ["Tall one / normal on ode"]
    assert capsys.readouterr().out.startswith("Tall one / normal on ode:")


def test_a_walk_with_a_controller_file_saves_its_plot_beside_the_others(tmp_path, capsys):
    import shutil
    style = tmp_path / "styles" / "mine.json"
    style.parent.mkdir()
    shutil.copy(locotest.controller_path("normal"), style)
    cli.main(["walk", "--style", str(style), "--seconds", "0.5", "--video-seconds", "0", "--quiet",
              "--out", str(tmp_path / "out")])
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["walk_instant_mine_ode.png"]
    assert f"plot: {tmp_path / 'out' / 'walk_instant_mine_ode.png'}" in capsys.readouterr().out


@pytest.mark.skipif("ode-quick" not in locotest.engines(), reason="ode-quick not built")
def test_a_bench_of_ode_quick_finishes(tmp_path, capsys):
    # it measured, then died on a name it had not imported (NameError: _core) before writing its JSON
    import json
    out = tmp_path / "bench.json"
    cli.main(["bench", "--engines", "ode-quick", "--characters", "1", "--threads", "1", "--steps", "10",
              "--repeats", "1", "--json", str(out)])
    assert json.loads(out.read_text())["ode_quickstep_rng"] == locotest.engine_info("ode-quick")["details"][
        "quickstep_rng"]
