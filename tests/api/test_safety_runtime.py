"""Never crash, never lie, at run time (issue 15): threads, non-finite numbers, stale handles, overflowing
durations, unclear errors, engine failures.

Every case that used to kill the interpreter runs in a subprocess of its own, so that a crash is a failing
test (with the child's output) rather than a dead pytest.
"""
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import locotest

ENGINES = locotest.engines()


def run_child(code, timeout=240, env=None):
    """Runs `code` in a fresh interpreter; fails the test on a crash (a signal) or a non-zero exit."""
    # Ctrl-C as a user's interpreter has it: a child inherits an ignored SIGINT from a parent that ignores it
    # (a test before this one may leave pytest so), and Python then installs no KeyboardInterrupt handler
    src = ("import signal\nsignal.signal(signal.SIGINT, signal.default_int_handler)\n"
           "import locotest, numpy as np\n" + textwrap.dedent(code))
    p = subprocess.run([sys.executable, "-c", src], capture_output=True, text=True, timeout=timeout,
                       env=dict(os.environ, **(env or {})))
    out = p.stdout + p.stderr
    assert p.returncode == 0, f"the child exited with {p.returncode} (a negative status is a signal):\n{out[-3000:]}"
    return p.stdout


# -- threads: a World is used by one thread at a time ----------------------------------------------------------

@pytest.mark.parametrize("engine", ENGINES)
def test_two_threads_stepping_one_world_get_a_busy_error(engine):
    out = run_child(f"""
        import threading
        w = locotest.World({engine!r}, threads=1)
        c = w.add_character("instant", controller="normal")
        errors = []
        go = threading.Barrier(2)
        def stepper():
            go.wait()
            try:
                w.step(3000)
            except RuntimeError as e:
                errors.append(str(e))
        ts = [threading.Thread(target=stepper) for _ in range(2)]
        for t in ts: t.start()
        for t in ts: t.join()
        # one of them stepped, the other was refused before touching the world
        print(len(errors), w.steps_taken)
        print(errors[0] if errors else "")
    """)
    n_errors, steps = out.splitlines()[0].split()
    message = out.splitlines()[1]
    if n_errors == "1":
        assert steps == "3000"
        assert "World is busy stepping" in message
    else:  # the two calls did not overlap: both stepped, one after the other
        assert (n_errors, steps) == ("0", "6000")


@pytest.mark.parametrize("engine", ENGINES)
def test_reading_a_recording_never_fails_the_stepping_thread(engine):
    # the live-plot pattern: one thread steps in many short calls (each one a chance for a reader to get in the
    # way of the call's start) and the buffers grow while it does; another reads the recording all along
    out = run_child(f"""
        import threading
        w = locotest.World({engine!r}, threads=1)
        c = w.add_character("instant", controller="normal")
        rec = w.record(c, hz=2000)
        errors = []
        def stepper():
            try:
                for _ in range(300):
                    w.step(20)
            except BaseException as e:
                errors.append(repr(e))
        t = threading.Thread(target=stepper)
        t.start()
        snapshots = 0
        last = 0
        # only the recording is read here: any other call on the World (body_positions, say) takes the World for
        # its own use, and a stepping call that starts meanwhile is refused, as it should be
        while t.is_alive():
            time, com = rec.time, rec.com_world
            d = rec.as_dict()
            n = len(d["time"])
            assert all(len(v) == n for v in d.values()), "a torn snapshot"
            assert len(time) >= last and np.all(np.diff(time) > 0), "frames out of order"
            assert np.isfinite(d["com_world"]).all()
            last = len(time)
            snapshots += 1
        t.join()
        assert not errors, errors
        assert len(rec) == 6001, len(rec)
        print(snapshots)
    """)
    assert int(out) >= 1


def test_reading_a_recording_never_fails_the_stepping_thread_many_times():
    # the same race, two hundred times over on ode, each time with the reader already inside when run() starts
    run_child("""
        import threading
        w = locotest.World("ode", threads=1)
        c = w.add_character("instant", controller="normal")
        rec = w.record(c, hz=2000)
        stop = threading.Event()
        reads = [0]
        def reader():
            while not stop.is_set():
                d = rec.as_dict()
                assert all(len(v) == len(d["time"]) for v in d.values()), "a torn snapshot"
                reads[0] += 1
        t = threading.Thread(target=reader)
        t.start()
        try:
            for _ in range(200):
                w.run(0.005)   # 10 steps a call: every call's start races the reader
        finally:
            stop.set()
            t.join()
        assert len(rec) == 2001 and reads[0] > 0, (len(rec), reads[0])
    """)


@pytest.mark.parametrize("engine", ENGINES)
def test_add_character_while_another_thread_steps(engine):
    out = run_child(f"""
        import threading
        w = locotest.World({engine!r}, threads=1, shared_world=True)
        c = w.add_character("instant", controller="normal")
        started = threading.Event()
        def stepper():
            started.set()
            while True:
                try:
                    return w.step(4000)
                except RuntimeError as e:  # the main thread was adding a character: try again
                    assert "World is busy adding a character" in str(e), e
        t = threading.Thread(target=stepper)
        t.start()
        started.wait()
        refused = 0
        while t.is_alive():
            try:
                w.add_character("bipv3", offset=(3.0 * w.n_characters, 0, 0))
            except RuntimeError as e:
                assert "World is busy stepping" in str(e), e
                refused += 1
        t.join()
        w.step(10)
        print(refused, w.n_characters, w.steps_taken)
    """)
    refused, n, steps = map(int, out.split())
    assert steps == 4010, steps


def test_step_worlds_rejects_a_world_given_twice():
    w = locotest.World("ode")
    w.add_character("instant", controller="normal")
    with pytest.raises(ValueError, match="worlds 0 and 1 are the same World"):
        locotest.step_worlds([w, w], 100)
    assert w.steps_taken == 0


def test_step_worlds_refuses_a_world_busy_in_another_thread():
    run_child("""
        import threading
        a, b = locotest.World("ode", threads=1), locotest.World("ode", threads=1)
        for w in (a, b): w.add_character("instant", controller="normal")
        rec = a.record(0, hz=2000)
        t = threading.Thread(target=a.step, args=(60000,))  # 30 s of walking: seconds of stepping
        t.start()
        # a's stepping has begun once its recording has a frame past the first: a recording is readable at
        # any time, and its frames only grow while the thread steps
        while len(rec) < 2:
            pass
        try:
            locotest.step_worlds([b, a], 100)
            refused = False
        except RuntimeError as e:
            assert "World is busy stepping" in str(e), e
            refused = True
        t.join()
        assert refused, "step_worlds stepped a World another thread was stepping"
        # refused as a whole: the world that was free did not step either
        assert b.steps_taken == 0, b.steps_taken
        assert a.steps_taken == 60000
    """)


# Ctrl-C is judged in steps, not seconds: a recording of one frame every 100 steps is read from the timer thread
# the moment the signal is raised (a recording is readable from any thread at any time), so the steps taken
# between the signal and the KeyboardInterrupt are known to within 100, whatever the machine's load
SIGNAL_AND_COUNT = """
import signal, threading
at_signal = []
def interrupt_later(rec, seconds):
    def fire():
        at_signal.append((len(rec) - 1) * 100)
        signal.raise_signal(signal.SIGINT)
    threading.Timer(seconds, fire).start()
"""


def test_step_worlds_honours_ctrl_c():
    out = run_child(SIGNAL_AND_COUNT + """
ws = [locotest.World("ode", threads=1) for _ in range(2)]
for w in ws: w.add_character("instant", controller="normal")
rec = ws[0].record(0, hz=20)
interrupt_later(rec, 1.0)
try:
    locotest.step_worlds(ws, 400_000, threads=1)
    print("not interrupted")
except KeyboardInterrupt:
    print("interrupted", ws[0].steps_taken - at_signal[0], ws[0].steps_taken == ws[1].steps_taken)
    ws[0].step(10)  # still usable
""", timeout=300)
    words = out.split()
    assert words[0] == "interrupted"
    # step_worlds checks for Ctrl-C every 2000 steps; the frame count is 100 steps behind at most
    assert 0 <= int(words[1]) <= 2100, f"{words[1]} steps after the signal"
    assert words[2] == "True"


def test_the_stepping_loop_still_releases_the_gil_and_answers_ctrl_c():
    out = run_child("""
        import signal, threading
        w = locotest.World("ode")
        w.add_character("instant", controller="normal")
        threading.Timer(0.5, lambda: signal.raise_signal(signal.SIGINT)).start()
        try:
            w.run(1e5)
        except KeyboardInterrupt:
            print("interrupted", w.steps_taken < 2e8)
    """, timeout=120)
    assert out.split() == ["interrupted", "True"]


# -- nothing non-finite reaches an engine -------------------------------------------------------------------

HUGE_INPUTS = {
    "joint torques 1e308": ("w.set_joint_torques(c, np.full((len(w.joint_names(c)), 3), 1e308))",
                            r"set_joint_torques: the torque of joint 0 .* must have finite components in \[-1e\+09"),
    "joint torque nan": ("t = np.zeros((len(w.joint_names(c)), 3)); t[3, 1] = float('nan'); w.set_joint_torques(c, t)",
                         r"joint 3 .*got \(0, nan, 0\)"),
    "hold_pose frequency 1e160": ("w.hold_pose(c, frequency=1e160)", r"frequency .*\(0, 100000\].*1e\+160"),
    "hold_pose damping nan": ("w.hold_pose(c, damping_ratio=float('nan'))", r"damping_ratio .*nan"),
    "two push torques 1e308": ("w.push(c, 'torso', torque=(1e308, 0, 0)); w.push(c, 'torso', torque=(1e308, 0, 0))",
                               r"push: torque \(N m\) must have finite components .*1e\+308"),
    "push force inf": ("w.push(c, 'torso', force=(float('inf'), 0, 0))", r"push: force \(N\) .*inf"),
    "set_state zero quaternion": ("s = w.body_states(c); s[:, 3:7] = 0; w.set_state(c, s)",
                                  r"quaternion \(w, x, y, z\) of body 0 \('pelvis'\) has length 0;"),
    "set_state nan velocity": ("s = w.body_states(c); s[2, 8] = float('nan'); w.set_state(c, s)",
                               r"body 2 .* is not finite"),
    "set_state 1e300 position": ("s = w.body_states(c); s[1, 0] = 1e300; w.set_state(c, s)",
                                 r"body 1 .*out of range"),
    "max_speed nan": ("w.max_speed = float('nan')", r"max_speed must be a finite speed in \(0, 1e12\] m/s, got nan"),
    "max_speed negative": ("w.max_speed = -1", r"max_speed .*got -1"),
    "fall_height inf": ("w.fall_height = float('inf')", r"fall_height .*inf"),
}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("case", sorted(HUGE_INPUTS))
def test_a_number_out_of_range_is_a_value_error_naming_it(engine, case):
    code, pattern = HUGE_INPUTS[case]
    out = run_child(f"""
        w = locotest.World({engine!r})
        c = w.add_character("bipv3")
        try:
            {code}
            print("accepted")
        except ValueError as e:
            print("ValueError", e)
        w.step(20)  # the world is untouched and steps on
        print("stepped", w.steps_taken)
    """)
    first, second = out.strip().splitlines()
    assert first.startswith("ValueError"), first
    import re
    assert re.search(pattern, first), f"{first!r} does not match {pattern!r}"
    assert second == "stepped 20"


ODE_OPTIONS = [("ode", "gravity", "nan"), ("ode", "contact_surface_layer", "nan"),
               ("ode", "contact_surface_layer", "1e300"), ("ode-quick", "sor_w", "nan"),
               ("ode-quick", "sor_w", "1e300"), ("ode", "friction", "nan"), ("ode", "bounce_velocity", "nan"),
               ("ode", "contact_max_correcting_vel", "nan"), ("ode-quick", "iterations", "2**31")]


@pytest.mark.parametrize("engine,option,value", ODE_OPTIONS)
def test_ode_options_out_of_range(engine, option, value):
    with pytest.raises(ValueError, match=f"option '{option}' of engine '{engine}' got"):
        locotest.World(engine, **{option: float(value) if value != "2**31" else 2**31})


@pytest.mark.parametrize("engine", ENGINES)
def test_gravity_nan_on_every_engine(engine):
    if "gravity" not in locotest.World(engine).options:
        pytest.skip(f"{engine} has no gravity option")
    with pytest.raises(ValueError, match="gravity"):
        locotest.World(engine, gravity=float("nan"))


def test_threads_has_an_upper_bound():
    with pytest.raises(ValueError, match=r"threads must be in \[0, 256\].*got 1000"):
        locotest.World("ode", threads=1000)
    with pytest.raises(ValueError, match=r"threads must be in \[0, 256\]"):
        locotest.step_worlds([locotest.World("ode")], 1, threads=1000)


def test_a_world_starts_no_more_threads_than_it_has_characters():
    import threading
    before = threading.active_count()
    w = locotest.World("ode", threads=64)
    w.add_character("instant", controller="normal")
    w.step(10)
    # threads of the pool are not Python threads; count the process's own
    n = len(os.listdir(f"/proc/{os.getpid()}/task"))
    w2 = locotest.World("ode", threads=64)
    for k in range(3):
        w2.add_character("instant", controller="normal", offset=(2.0 * k, 0, 0))
    w2.step(10)
    n2 = len(os.listdir(f"/proc/{os.getpid()}/task"))
    assert n2 - n <= 2, f"3 characters started {n2 - n} threads"
    assert threading.active_count() == before


def _write_character(tmp_path, name, change):
    d = json.load(open(locotest.character_path("bipv3")))
    change(d)
    p = tmp_path / f"{name}.json"
    p.write_text(json.dumps(d))
    return str(p)


def _write_controller(tmp_path, name, change):
    d = json.load(open(locotest.controller_path("normal")))
    change(d)
    p = tmp_path / f"{name}.json"
    p.write_text(json.dumps(d))
    return str(p)


@pytest.mark.parametrize("engine", ENGINES)
def test_a_tiny_body_inertia_does_not_end_the_process(engine, tmp_path):
    # ODE's own assertion (a quaternion it cannot normalise) used to abort: it is a SimulationDivergedError now
    def tiny(d):
        for b in d["bodies"]:
            if b["name"] == "lToes":
                b["inertia"] = [1e-20, 1e-20, 1e-20]
    path = _write_character(tmp_path, "tiny", tiny)
    out = run_child(f"""
        w = locotest.World({engine!r})
        try:
            c = w.add_character({path!r}, controller="normal")
            w.run(1.0)
            print("ran")
        except locotest.SimulationDivergedError as e:
            print("diverged", e)
        except ValueError as e:
            print("rejected", e)
        except RuntimeError as e:
            print("rejected", e)
        w2 = locotest.World({engine!r})   # the process and its other worlds go on
        w2.add_character("instant", controller="normal")
        w2.run(0.2)
        print("fresh", w2.steps_taken)
    """)
    lines = out.strip().splitlines()
    assert lines[-1] == "fresh 400"
    # the file check refuses it up front now (a principal moment under 1e-8 kg m^2); where a file got past
    # it, ODE's own failure would be a divergence
    assert lines[0].startswith(("rejected", "diverged")), lines[0]
    if lines[0].startswith("rejected"):
        assert "inertia" in lines[0] and "1e-20" in lines[0], lines[0]


@pytest.mark.parametrize("engine", ENGINES)
def test_a_gain_scale_of_1e308_is_a_divergence_not_a_crash(engine, tmp_path):
    def huge(d):
        for g in d["gains"].values():
            g["scale"] = [1e308, 1e308, 1e308]
    path = _write_controller(tmp_path, "huge", huge)
    out = run_child(f"""
        w = locotest.World({engine!r})
        try:
            c = w.add_character("bipv3", controller={path!r})
            w.step(200)
            print("ran")
        except locotest.SimulationDivergedError as e:
            print("diverged", e)
        except ValueError as e:
            print("rejected", e)
    """)
    assert out.startswith(("diverged", "rejected")), out
    if out.startswith("diverged"):
        assert "joint torque" in out or "non-finite" in out or "moves at" in out or "ODE" in out


# -- stale handles, overflowing durations, stale state after reset --------------------------------------------

def test_a_stale_controller_handle_raises_instead_of_touching_freed_memory():
    out = run_child("""
        w = locotest.World("ode")
        c = w.add_character("instant", controller="normal")
        old = w._core.controller(c)
        w._core.set_controller(c, str(locotest.controller_path("sneak")))
        junk = [np.ones(4096) for _ in range(100)]   # reuse the freed memory
        for action in ("old.speed", "old.style", "setattr(old, 'speed', 3.0)", "old.set_knee_bend(0.1)"):
            try:
                eval(action)
                print("answered", action)
            except RuntimeError as e:
                assert "stale" in str(e) and "set_controller" in str(e), e
        print("fresh", w._core.controller(c).style, w.controller(c).style)
    """)
    assert "answered" not in out, out
    assert out.strip().splitlines()[-1] == "fresh sneak sneak"


@pytest.mark.parametrize("call,pattern", [
    ("w.run(1e16)", r"run: seconds must be a finite number of seconds in \[0, 5e\+08\].*got 1e\+16"),
    ("w.push(c, 'torso', force=(1, 0, 0), duration=1e300)", r"push: duration .*\(0, 5e\+08\].*1e\+300"),
    ("w.push(c, 'torso', force=(1, 0, 0), duration=0)", r"push: duration .*got 0"),
    ("w.record(c, hz=1e12)", r"record: hz must be a finite rate in \(0, 1/dt = 2000\].*1e\+12"),
    ("w.record(c, hz=float('nan'))", r"record: hz .*nan"),
    ("w.step(2**62)", r"step count must be >= 0 and <= 1e\+12"),
    ("w.capture_torques(c, 2**62)", r"capture_torques: steps must be in \[0, 1e9\]"),
])
def test_overflowing_durations_are_clear_errors(call, pattern):
    w = locotest.World("ode")
    c = w.add_character("bipv3")
    with pytest.raises(ValueError, match=pattern):
        eval(call)
    assert w.steps_taken == 0


def test_a_long_push_lasts_its_duration():
    w = locotest.World("ode")
    c = w.add_character("bipv3")
    w.fix_root(c)
    w.push(c, "lLowerArm", force=(0, 50, 0), duration=2.0)
    w.step(3000)  # 1.5 s: still pushed
    up = w.body_positions(c)[w.body_names(c).index("lLowerArm"), 1]
    w2 = locotest.World("ode")
    c2 = w2.add_character("bipv3")
    w2.fix_root(c2)
    w2.step(3000)
    assert up > w2.body_positions(c2)[w2.body_names(c2).index("lLowerArm"), 1] + 0.01


def test_a_recording_from_before_reset_does_not_stop_the_new_worlds():
    w = locotest.World("ode")
    c = w.add_character("bipv3")
    old = w.record(c, hz=100)
    w.step(100)
    w.reset()
    new = w.record(c, hz=100)
    old.stop()
    w.step(200)
    assert len(new) == 11, "stopping the old recording stopped the new world's"
    assert len(old) == 6 and old.time[-1] == pytest.approx(0.05)


# -- unclear errors -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("engine", ENGINES)
def test_negative_handles_name_the_handle_and_the_range(engine):
    w = locotest.World(engine)
    w.add_character("bipv3")
    calls = ["body_positions", "body_states", "joint_angles", "contacts", "fallen", "fall_time", "body_names",
             "record", "controller", "lowest_points", "joint_torques", "engine_mass_properties",
             "degrees_of_freedom", "release_pose", "fix_root", "captured_torques", "set_joint_torques"]
    for name in calls:
        for handle in (-1, 7):
            args = (handle, None) if name == "set_joint_torques" else (handle,)
            with pytest.raises((IndexError, ValueError)) as e:
                getattr(w, name)(*args)
            text = str(e.value)
            assert "_M_range_check" not in text and "18446744073709551615" not in text, (name, text)
            assert str(handle) in text and "0..0" in text, (name, text)
    with pytest.raises(IndexError, match=r"recording handle -1 is out of range"):
        w._core.recording_arrays(-1)


def test_push_names_the_body_index_and_the_range():
    w = locotest.World("ode")
    c = w.add_character("bipv3")
    with pytest.raises(IndexError, match=r"push: body index 99 is out of range: character 0 has bodies 0\.\.15"):
        w.push(c, 99, force=(1, 0, 0))
    with pytest.raises(IndexError, match=r"body index -1"):
        w.push(c, -1, force=(1, 0, 0))


# -- unbounded size at run time: Ctrl-C where steps are slow ---------------------------------------------------

def test_ctrl_c_answers_within_a_block_when_steps_are_slow():
    # a crowd of 40 characters in one shared world: a step is slow, so 2000 of them between checks were
    # tens of seconds; the check interval now follows the time a block takes (about 0.1 s: tens of steps here)
    out = run_child(SIGNAL_AND_COUNT + """
w = locotest.World("ode", shared_world=True)
for k in range(40):
    w.add_character("instant", controller="normal", offset=(1.5 * (k % 8), 0, 1.5 * (k // 8)))
rec = w.record(0, hz=20)
interrupt_later(rec, 1.5)
try:
    w.step(200_000)
except KeyboardInterrupt:
    print("interrupted", w.steps_taken - at_signal[0])
""", timeout=300)
    words = out.split()
    assert words[0] == "interrupted"
    assert 0 <= int(words[1]) < 1000, f"{words[1]} steps after the signal: the block did not follow the step's cost"


def test_ctrl_c_answers_in_a_crowd_of_worlds_of_their_own():
    # each of 150 characters in an engine of its own takes at least 16 steps in a row between checks (warm
    # caches): Ctrl-C then waits for a block of the whole world's steps, cut to about 0.1 s, not for 2000 steps
    out = run_child(SIGNAL_AND_COUNT + """
w = locotest.World("ode")
for k in range(150):
    w.add_character("instant", controller="normal")
rec = w.record(0, hz=20)
interrupt_later(rec, 1.5)
try:
    w.step(200_000)
except KeyboardInterrupt:
    print("interrupted", w.steps_taken - at_signal[0], w.steps_taken)
""", timeout=300)
    words = out.split()
    assert words[0] == "interrupted"
    assert 0 <= int(words[1]) < 1000, f"{words[1]} steps after the signal"
    assert 16 <= int(words[2]) < 200_000

# -- shared worlds: the engine written in Python collides characters as the C++ adapters do ----------------------

def test_the_python_mujoco_engine_drops_one_character_onto_another():
    from helpers import mujoco_python
    register_mujoco_python = mujoco_python().register_mujoco_python
    register_mujoco_python("mujoco-python-safety", replace=True)
    try:
        lows = {}
        for shared in (True, False):
            w = locotest.World("mujoco-python-safety", shared_world=shared)
            below = w.add_character("bipv3", start="identity")
            w.fix_root(below)
            w.hold_pose(below, frequency=30)
            above = w.add_character("bipv3", start="identity", offset=(0, 2.1, 0))
            w.hold_pose(above, frequency=30)
            low = np.inf
            for _ in range(14):
                w.step(100)
                low = min(low, w.lowest_points(above).min())
            lows[shared] = low
        assert lows[True] > 0.5 and lows[False] < 0.2, lows
    finally:
        locotest.unregister_engine("mujoco-python-safety")


# -- placing a character -------------------------------------------------------------------------------------

@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("kwargs, named", [(dict(offset=(-1e308, 0.0, 0.0)), "offset"),
                                           (dict(position=(0.0, 1.0, 1e7)), "position"),
                                           (dict(heading=1e300), "heading")])
def test_a_character_placed_beyond_the_world_is_refused(engine, kwargs, named):
    # found by tools/fuzz.py (api:120:dart): an offset of -1e308 ended the process inside DART's step
    out = run_child(f"""
        w = locotest.World({engine!r})
        try:
            w.add_character("bipv3", **{kwargs!r})
            w.step(100)
            print("accepted")
        except ValueError as e:
            print("rejected", e)
    """)
    assert out.startswith("rejected " + named) and "must have finite components in" in out or "must be finite, in" in out, out
