"""pd="engine": the PD hold through each engine's own implicit joint drive (Engine::set_joint_drives), and the
refusal of the engines that have none."""
import numpy as np
import pytest

import locotest
from tolerances import expect_failure, tol

DT = 0.0005


def _held(engine, pd, dt=DT, frequency=30.0, scale=1.0, **options):
    # a free-floating figure held by its root, without gravity, knocked by three pushes (the PD hold's check)
    w = locotest.World(engine=engine, dt=dt, gravity=0.0, **options)
    c = w.add_character("instant", position=(0, 2.0, 0), start="identity")
    w.fix_root(c)
    w.hold_pose(c, frequency=frequency, damping_ratio=1.0, pd=pd)
    w.push(c, "lLowerLeg", force=(0, 0, 80 * scale), duration=0.1)
    w.push(c, "rLowerArm", force=(0, 0, -40 * scale), duration=0.1)
    w.push(c, "head", force=(30 * scale, 0, 0), duration=0.1)
    return w, c


def _needs_drive(engine):
    if not locotest.World(engine=engine).joint_drive:
        pytest.skip(f"{engine} has no implicit joint drive (test_an_engine_without_a_drive_refuses_it)")


def test_the_engine_pd_hold_brings_a_knocked_figure_back_to_its_pose(engine, request):
    _needs_drive(engine)
    expect_failure(request, "pd_hold_engine", engine)
    w, c = _held(engine, "engine")
    w.step(200)
    disturbed = np.abs(w.joint_angles(c)).max()
    w.step(2000)
    err = np.abs(w.joint_angles(c)).max()
    assert disturbed > 0.03, f"the pushes moved the joints only {disturbed:.4f} rad"
    assert err < 0.005, f"joint angles {err:.4f} rad from the held pose 1 s after the pushes"
    assert np.abs(w.body_angular_velocities(c)).max() < 0.05


def test_the_engine_pd_hold_is_deterministic(engine):
    _needs_drive(engine)

    def run():
        w, c = _held(engine, "engine")
        w.step(300)
        return w.state_hash(), w.body_states(c)
    (h1, s1), (h2, s2) = run(), run()
    assert h1 == h2, f"{engine}: {h1:#x} != {h2:#x}"
    assert np.array_equal(s1, s2)


# PhysX's TGS solver (physx's default) applies a D6 drive's spring once per position iteration, and the light
# toes and ankles then move stiffer than the gains say (measured: 0.15 of the peak at 0.1 ms, 0.29 with 128
# iterations; docs/engines.md): the drive's law is checked under the PGS solver, where it holds
SMALL_STEP_OPTIONS = {"physx": {"solver": "pgs"}}


def test_at_a_small_step_the_engine_pd_hold_follows_the_explicit_one(engine):
    # the same hold, the same pushes (halved: no joint reaches a stop, where touching it or not is a jump), at
    # dt = 0.1 ms (w h = 0.001, and the explicit hold's damping cap, 0.25 I_body / dt, is far above every kd at
    # 10 rad/s): the drive's implicit terms differ from the explicit ones by O(h), so the two trajectories of
    # the joint angles stay close through the pushes and the return
    _needs_drive(engine)
    dt, every, n = 1e-4, 100, 20

    def run(pd):
        w, c = _held(engine, pd, dt=dt, frequency=10.0, scale=0.5, **SMALL_STEP_OPTIONS.get(engine, {}))
        out = []
        for _ in range(n):
            w.step(every)
            out.append(w.joint_angles(c))
        return np.array(out)
    explicit, driven = run("explicit"), run("engine")
    peak = np.abs(explicit).max()
    gap = np.abs(driven - explicit).max() / peak
    assert peak > 0.03, f"the pushes moved the joints only {peak:.4f} rad"
    print(f"{engine}: the engine-drive hold within {gap:.4f} of the explicit hold's peak ({peak:.3f} rad)")
    assert gap < tol("engine_pd_vs_explicit", engine), (
        f"{engine}: the engine-drive hold strays {gap:.4f} of the explicit hold's peak ({peak:.3f} rad) from it")


def test_an_engine_without_a_drive_refuses_it(engine):
    w = locotest.World(engine=engine)
    c = w.add_character("instant", start="identity")
    if w.joint_drive:
        pytest.skip(f"{engine} has an implicit joint drive: {w.joint_drive}")
    with pytest.raises(ValueError, match=rf"engine '{engine}' has no implicit joint drive"):
        w.hold_pose(c, pd="engine")
    w.step(1)  # the world is still usable, the explicit hold too
    w.hold_pose(c, pd="explicit")
    w.step(1)


@pytest.mark.parametrize("pd", ["stable", "implicit", ""])
def test_the_hold_names_its_pd_modes(pd):
    w = locotest.World(engine="ode")
    c = w.add_character("instant", start="identity")
    with pytest.raises(ValueError, match=r'pd must be "explicit" or "engine"'):
        w.hold_pose(c, pd=pd)


def _targets(model):
    # a pose inside every stop: knees and elbows bent 0.4 rad, ankles 0.15 rad about their axis a (reachable by
    # the universal joint), ball joints turned 0.2 rad about an oblique axis, toes 0.05 rad
    out = []
    for j in model["joints"]:
        if j["type"] == "hinge":
            lo, hi = j["limit"]
            angle = 0.05 if "Toe" in j["name"] else (0.4 if hi > 0.4 else -0.4)
            axis = np.asarray(j["axis"], float)
        elif j["type"] == "universal":
            angle, axis = 0.15, np.asarray(j["axis_a"], float)
        else:
            angle, axis = 0.2, np.array([1.0, 1.0, 0.5])
        axis = axis / np.linalg.norm(axis)
        out.append([np.cos(angle / 2), *(np.sin(angle / 2) * axis)])
    return np.array(out)


def _quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def test_the_engine_pd_hold_reaches_targets_off_the_identity_at_a_large_step(engine, request):
    # the drive's target is the child-in-parent rotation q_p* q_c, as the explicit PD's: at dt = 4 ms (where
    # the explicit hold, its damping capped, has not settled after 1.5 s) the figure settles in the target pose
    _needs_drive(engine)
    expect_failure(request, "pd_hold_engine_targets", engine)
    w = locotest.World(engine=engine, dt=0.004, gravity=0.0)
    c = w.add_character("instant", position=(0, 2.0, 0), start="identity")
    w.fix_root(c)
    targets = _targets(locotest._core.character_model(str(locotest.data.character_path("instant"))))
    w.hold_pose(c, frequency=30.0, damping_ratio=1.0, pd="engine", targets=targets)
    w.step(250)
    q = w.body_states(c)[:, 3:7]
    worst, name = 0.0, ""
    for j, (p, ch) in enumerate(w.joint_parents_children(c)):
        qr = _quat_mul(q[p] * [1, -1, -1, -1], q[ch])
        d = _quat_mul(qr * [1, -1, -1, -1], targets[j])
        err = 2 * np.arcsin(min(1.0, np.linalg.norm(d[1:])))
        if err > worst:
            worst, name = err, w.joint_names(c)[j]
    assert worst < 0.01, f"{engine}: {name} rests {worst:.4f} rad from its target"


@pytest.mark.parametrize("targets,match", [(np.zeros((15, 3)), r"shape \(n_joints, 4\)"),
                                           (np.zeros((15, 4)), "not a finite non-zero quaternion"),
                                           (np.tile([1.0, 0, 0, 0], (3, 1)), "one target rotation per joint")],
                         ids=["shape", "zero", "count"])
def test_the_hold_refuses_bad_targets(targets, match):
    w = locotest.World(engine="ode")
    c = w.add_character("instant", start="identity")
    with pytest.raises(ValueError, match=match):
        w.hold_pose(c, targets=targets)
