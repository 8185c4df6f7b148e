"""The character and its motion in other tools' formats: MJCF loads in MuJoCo with the description's masses,
inertias and kinematics; a BVH parsed back and run through its own forward kinematics puts every joint
within 1 mm of the recording; URDF loads in MuJoCo and yourdfpy as written; recordings survive a file round trip."""
import json
import re
import xml.etree.ElementTree as ET
from functools import lru_cache

import mujoco
import numpy as np
import pytest

import locotest
from locotest import analysis, export
from locotest.scene import to_z_up

from helpers import quat_to_matrix


@lru_cache(maxsize=None)
def walk(engine: str, character: str = "instant", seconds: float = 2.0):
    w = locotest.World(engine)
    c = w.add_character(character, controller="normal")
    rec = w.record(c, hz=30)
    w.run(1.0)
    w.push(c, "torso", force=(60, 0, -100), duration=0.2)
    w.run(seconds - 1.0)
    return w, c, rec


@pytest.mark.parametrize("up", ["z", "y"])
def test_mjcf_loads_with_the_description_masses_and_inertias(character, up, tmp_path):
    w = locotest.World("ode")
    c = w.add_character(character)
    path = tmp_path / f"{character}.xml"
    w.to_mjcf(c, path, up=up)
    m = mujoco.MjModel.from_xml_path(str(path))
    spec = json.loads(open(locotest.character_path(character)).read())
    assert m.nbody == len(spec["bodies"]) + 1
    for b in spec["bodies"]:
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b["name"])
        assert i > 0, b["name"]
        assert m.body_mass[i] == pytest.approx(b["mass"], rel=1e-12), b["name"]
        np.testing.assert_allclose(m.body_inertia[i], b["inertia"], rtol=1e-12, err_msg=b["name"])
        np.testing.assert_allclose(m.body_iquat[i], [1, 0, 0, 0], atol=1e-12, err_msg=b["name"])
        np.testing.assert_allclose(m.body_ipos[i], 0, atol=1e-12, err_msg=b["name"])
    assert m.ngeom == 1 + sum(len(b["shapes"]) for b in spec["bodies"])
    # joints with limits: every hinge of a limited joint carries its range
    limited = [m.joint(k).name for k in range(m.njnt) if m.jnt_limited[k]]
    assert "lKnee" in limited and "rElbow" in limited
    knee = m.joint("lKnee")
    np.testing.assert_allclose(m.jnt_range[knee.id], w.joint_limits(c)[w.joint_names(c).index("lKnee"), 0])
    # the World's gravity (every engine's default, -9.8) points down the chosen up axis, at its time step
    assert m.opt.gravity[{"z": 2, "y": 1}[up]] == w.options["gravity"] == -9.8
    assert m.opt.timestep == w.dt


@pytest.mark.parametrize("engine", ["ode", "mujoco"])
def test_mjcf_carries_the_worlds_time_step_and_gravity(engine):
    w = locotest.World(engine, dt=0.001, gravity=-5)
    c = w.add_character("instant")
    for up, axis in (("z", 2), ("y", 1)):
        m = mujoco.MjModel.from_xml_string(w.to_mjcf(c, up=up))
        assert m.opt.timestep == 0.001
        np.testing.assert_array_equal(m.opt.gravity, np.eye(3)[axis] * -5.0)


def test_mjcf_contacts_take_the_character_geoms_friction_and_softness():
    """Each character geom outranks the ground, so MuJoCo's contact takes its friction, min(body, ground) =
    0.8 (not MuJoCo's own max, the ground's 2.5), and the softness the mujoco engine gives that body."""
    w = locotest.World("mujoco", contact_mass=2.0)
    c = w.add_character("instant", controller="normal")
    w.run(0.2)
    m = mujoco.MjModel.from_xml_string(w.to_mjcf(c, up="y"))
    d = mujoco.MjData(m)
    _mjcf_at(w, c, m, d)
    mujoco.mj_forward(m, d)
    ground = m.geom("ground").id
    model = w.character_model(c)
    assert m.geom_friction[ground, 0] == model["ground"]["friction"] == 2.5
    feet = {b["name"] for b in model["bodies"] if b["is_foot"]}
    assert d.ncon > 0
    for k in range(d.ncon):
        con = d.contact[k]
        other = con.geom[1] if con.geom[0] == ground else con.geom[0]
        assert ground in con.geom and m.body(m.geom_bodyid[other]).name in feet
        body = model["bodies"][[b["name"] for b in model["bodies"]].index(m.body(m.geom_bodyid[other]).name)]
        assert con.friction[0] == min(body["friction"], model["ground"]["friction"]) == 0.8
        np.testing.assert_allclose(con.solref, export.contact_reference(body["soft_erp"], body["soft_cfm"], w.dt, 2.0),
                                   rtol=1e-15)
    # an engine friction overrides the rule, as it does in the engine
    w2 = locotest.World("ode", friction=1.5)
    m2 = mujoco.MjModel.from_xml_string(w2.to_mjcf(w2.add_character("instant")))
    assert {float(f) for f in m2.geom_friction[m2.geom_bodyid > 0, 0]} == {1.5}


def test_mjcf_rejects_options_the_mujoco_engine_would():
    model = locotest._core.character_model(locotest.character_path("instant"))
    with pytest.raises(ValueError, match="mujoco option 'wobble' is unknown"):
        export.model_to_mjcf(model, options={"wobble": 1})
    with pytest.raises(ValueError, match=r"mujoco option solver: expected one of: newton, cg, pgs, got 'lcp'"):
        export.model_to_mjcf(model, options={"solver": "lcp"})
    with pytest.raises(ValueError, match=r"mujoco option gravity: expected a finite number in \[-1000, 1000\]"):
        export.model_to_mjcf(model, options={"gravity": -2000})
    with pytest.raises(ValueError, match="dt must be a positive number of seconds, got 0"):
        export.model_to_mjcf(model, dt=0)


def _mjcf_at(w, c, m, d):
    """Puts the world's current state of character c into the MJCF's qpos and qvel: the root CM and
    orientation, each joint's coordinates in its hinges, and the velocities that best give every body's CM
    velocity and angular velocity (exact when the state is reachable)."""
    model = w.character_model(c)
    bid = [m.body(b["name"]).id for b in model["bodies"]]
    r = model["root"]
    d.qpos[:3] = w.body_positions(c)[r]
    d.qpos[3:7] = w.body_orientations(c)[r]
    for j, jt in enumerate(model["joints"]):
        for k, (_, coord) in enumerate(export.hinge_chain(model, jt)):
            name = jt["name"] if jt["type"] == "hinge" else f"{jt['name']}/{k}"
            d.qpos[m.jnt_qposadr[m.joint(name).id]] = w.joint_angles(c)[j, coord]
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    rows = []
    for b in bid:
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacBody(m, d, jp, jr, b)
        rows += [jp, jr]
    v = np.concatenate([np.r_[lv, av] for lv, av in zip(w.body_linear_velocities(c), w.body_angular_velocities(c))])
    d.qvel[:] = np.linalg.lstsq(np.vstack(rows), v, rcond=None)[0]
    np.testing.assert_allclose(d.xipos[bid], w.body_positions(c), atol=1e-12)
    return bid


@pytest.mark.parametrize("ball_joint, seconds, bound", [("hinges", 0.5, 1e-9), ("ball", 0.25, 1e-3)])
def test_mjcf_replays_a_mujoco_walk(ball_joint, seconds, bound):
    """The exported MJCF, started where a mujoco World's walk is 0.5 s in and driven by the joint torques
    that walk recorded, follows it: the root CM stays within ``bound`` m of the engine's after ``seconds``.
    With ``ball_joint="hinges"`` the engine builds the joint layout the file has (three hinges per ball
    joint) and the replay agrees to rounding; with MuJoCo ball joints (the engine's default) the same motion
    in other coordinates drifts apart by rounding, and the open-loop torques let it grow, so that case
    checks a shorter stretch."""
    w = locotest.World("mujoco", ball_joint=ball_joint)
    c = w.add_character("instant", controller="normal")
    w.run(0.5)
    m = mujoco.MjModel.from_xml_string(w.to_mjcf(c, up="y"))
    d = mujoco.MjData(m)
    bid = _mjcf_at(w, c, m, d)
    model = w.character_model(c)
    n = int(round(seconds / w.dt))
    w.capture_torques(c, n)
    w.step(n)
    assert not w.fallen(c)
    tau = np.asarray(w.captured_torques(c)).reshape(n, len(model["joints"]), 3)
    parents = [bid[jt["parent"]] for jt in model["joints"]]
    children = [bid[jt["child"]] for jt in model["joints"]]
    for k in range(n):
        # the engine's torque pair: +tau on the parent, -tau on the child, world frame
        d.xfrc_applied[:] = 0
        np.add.at(d.xfrc_applied[:, 3:], parents, tau[k])
        np.add.at(d.xfrc_applied[:, 3:], children, -tau[k])
        mujoco.mj_step(m, d)
    # the root body's origin is its CM (mj_step leaves xipos at the step's start)
    err = float(np.linalg.norm(d.qpos[:3] - w.body_positions(c)[model["root"]]))
    assert err < bound, f"ball_joint={ball_joint}: the MJCF replay is {err:.3g} m from the walk after {seconds} s"


def test_mjcf_kinematics_reproduce_a_recorded_pose(engine, tmp_path):
    """The joint coordinates of a recorded frame, put into the MJCF's hinges, give the recorded body CMs."""
    w, c, rec = walk(engine)
    path = tmp_path / "c.xml"
    w.to_mjcf(c, path, up="z")
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    model = rec.model
    root = model["root"]
    worst = 0.0
    for f in (0, len(rec) // 2, len(rec) - 1):
        d.qpos[:3] = to_z_up(rec.com_world[f, root])
        # the file's bodies keep their own axes: the z-up root frame is the turn to z up after the recorded one
        mujoco.mju_mulQuat(d.qpos[3:7], np.array(export.Z_UP_QUAT), rec.orientations[f, root])
        for j, jt in enumerate(model["joints"]):
            for k, (_, coord) in enumerate(export.hinge_chain(model, jt)):
                name = jt["name"] if jt["type"] == "hinge" else f"{jt['name']}/{k}"
                d.qpos[m.jnt_qposadr[m.joint(name).id]] = rec.joint_angles[f, j, coord]
        mujoco.mj_kinematics(m, d)
        for i, b in enumerate(model["bodies"]):
            got = d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b["name"])]
            worst = max(worst, float(np.linalg.norm(got - to_z_up(rec.com_world[f, i]))))
    # what is left is the engine's own joint separation along the chain; physx-articulation's ankle is a
    # two-axis spherical joint (PhysX articulations have no universal joint), whose angles read as a universal
    # joint's agree to first order only (measured: 4.5 mm at the toes)
    bound = 8e-3 if engine == "physx-articulation" else 2e-3
    assert worst < bound, f"{engine}: MJCF body CMs {worst * 1e3:.3f} mm from the recording"


def test_urdf_loads_in_mujoco_with_the_description_masses(character, tmp_path):
    """MuJoCo's URDF reader loads the file as written."""
    rec = walk("ode", character)[2]
    path = tmp_path / f"{character}.urdf"
    export.model_to_urdf(rec.model, path)
    root = ET.parse(path).getroot()
    links = {el.get("name") for el in root.iter("link")}
    for j in root.iter("joint"):
        assert j.find("parent").get("link") in links and j.find("child").get("link") in links
    m = mujoco.MjModel.from_xml_path(str(path))
    # MuJoCo's URDF reader welds the root link to the world: its mass is not among the moving ones; the
    # links between the hinges of a joint carry CHAIN_LINK_MASS each
    chain_links = sum(len(export.hinge_chain(rec.model, jt)) - 1 for jt in rec.model["joints"])
    moving = sum(b["mass"] for i, b in enumerate(rec.model["bodies"]) if i != rec.model["root"])
    assert m.body_subtreemass[0] - m.body_mass[0] == pytest.approx(moving + chain_links * export.CHAIN_LINK_MASS,
                                                                    rel=1e-12)
    assert m.njnt == sum(len(export.hinge_chain(rec.model, jt)) for jt in rec.model["joints"])
    for b in rec.model["bodies"]:
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b["name"])
        if i > 0:  # MuJoCo's URDF reader folds the root link into the world
            assert m.body_mass[i] == pytest.approx(b["mass"], rel=1e-12), b["name"]


def test_urdf_kinematics_in_yourdfpy_reproduce_a_recorded_pose(character, tmp_path):
    """yourdfpy loads the file as written, finds it valid with every body's mass, and its forward kinematics,
    given a recorded frame's joint coordinates, puts every body CM where the recording has it (relative to
    the root, which a URDF cannot move)."""
    import yourdfpy
    rec = walk("ode", character)[2]
    model = rec.model
    path = tmp_path / f"{character}.urdf"
    export.model_to_urdf(model, path)
    u = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)
    assert u.validate() and u.base_link == model["bodies"][model["root"]]["name"]
    for b in model["bodies"]:
        assert u.link_map[b["name"]].inertial.mass == pytest.approx(b["mass"], rel=1e-12)
    parent_joint = {jt["child"]: j for j, jt in enumerate(model["joints"])}
    r = model["root"]
    worst = 0.0
    for f in (0, len(rec) // 2, len(rec) - 1):
        cfg = {}
        for j, jt in enumerate(model["joints"]):
            chain = export.hinge_chain(model, jt)
            for k, (_, coord) in enumerate(chain):
                cfg[jt["name"] if len(chain) == 1 else f"{jt['name']}_{k}"] = rec.joint_angles[f, j, coord]
        assert set(cfg) == set(u.actuated_joint_names)
        u.update_cfg(cfg)
        R_root = quat_to_matrix(rec.orientations[f, r][None])[0]
        for i, b in enumerate(model["bodies"]):
            T = u.get_transform(b["name"], u.base_link)
            # the link frame sits at the body's joint centre, parallel to the body frame
            cm = np.zeros(3) if i == r else -np.asarray(model["joints"][parent_joint[i]]["anchor_child"], float)
            got = rec.com_world[f, r] + R_root @ (T[:3, :3] @ cm + T[:3, 3])
            worst = max(worst, float(np.linalg.norm(got - rec.com_world[f, i])))
    # what is left is ode's own joint separation along the chain, as for the MJCF (2 mm there)
    assert worst < 2e-3, f"URDF body CMs {worst * 1e3:.3f} mm from the recording"


# -- BVH, read back by a parser and forward kinematics of its own ----------------------------------------

def parse_bvh(text: str):
    """(nodes [(name, parent index, offset, channels)], frames (n, channels), frame time)."""
    tokens = text.split()
    nodes, stack, i = [], [], 0
    assert tokens[0] == "HIERARCHY"
    i = 1
    pending = None
    while tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            pending = dict(name=tokens[i + 1], parent=stack[-1] if stack else -1, offset=None, channels=[])
            nodes.append(pending)
            i += 2
        elif t == "End":
            pending = dict(name=None, parent=stack[-1], offset=None, channels=[], end=True)
            i += 2
        elif t == "{":
            stack.append(len(nodes) - 1 if not pending.get("end") else None)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            pending["offset"] = np.array([float(x) for x in tokens[i + 1:i + 4]])
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            pending["channels"] = tokens[i + 2:i + 2 + n]
            i += 2 + n
        else:
            raise AssertionError(f"unexpected BVH token {t!r}")
    assert tokens[i + 1] == "Frames:" and tokens[i + 3] == "Frame" and tokens[i + 4] == "Time:"
    n = int(tokens[i + 2])
    ft = float(tokens[i + 5])
    width = sum(len(nd["channels"]) for nd in nodes)
    values = np.array([float(x) for x in tokens[i + 6:]])
    assert values.size == n * width
    return nodes, values.reshape(n, width), ft


def elementary(axis: str, deg: np.ndarray) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    if axis == "X":
        rows = [[o, z, z], [z, c, -s], [z, s, c]]
    elif axis == "Y":
        rows = [[c, z, s], [z, o, z], [-s, z, c]]
    else:
        rows = [[c, -s, z], [s, c, z], [z, z, o]]
    return np.moveaxis(np.array(rows), [0, 1], [-2, -1])


def bvh_fk(nodes, frames) -> np.ndarray:
    """(frames, nodes, 3) world position of every node: p = p_parent + R_parent offset, with each node's
    rotation the product of its rotation channels in the order listed."""
    n = len(frames)
    pos = np.zeros((n, len(nodes), 3))
    rot = np.zeros((n, len(nodes), 3, 3))
    col = 0
    for k, nd in enumerate(nodes):
        R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        p = np.broadcast_to(nd["offset"], (n, 3)).copy()
        for ch in nd["channels"]:
            v = frames[:, col]
            col += 1
            if ch.endswith("position"):
                p[:, "XYZ".index(ch[0])] += v
            else:
                R = R @ elementary(ch[0], v)
        if nd["parent"] < 0:
            pos[:, k], rot[:, k] = p, R
        else:
            P = nd["parent"]
            pos[:, k] = pos[:, P] + np.einsum("fij,fj->fi", rot[:, P], p)
            rot[:, k] = rot[:, P] @ R
    return pos


def test_bvh_round_trip_puts_every_joint_within_1mm(engine, tmp_path):
    _, _, rec = walk(engine)
    path = tmp_path / "walk.bvh"
    export.recording_to_bvh(rec, path)
    nodes, frames, ft = parse_bvh(path.read_text())
    assert ft == pytest.approx(1 / 30)
    assert len(frames) == len(rec)
    names = rec.body_names
    assert [nd["name"] for nd in nodes][0] == names[rec.model["root"]]
    assert sorted(nd["name"] for nd in nodes) == sorted(names)
    fk = bvh_fk(nodes, frames)
    # the recording's joint centres, as each joint's parent body carries it
    R = quat_to_matrix(rec.orientations.reshape(-1, 4)).reshape(len(rec), -1, 3, 3)
    worst = 0.0
    for j, jt in enumerate(rec.model["joints"]):
        k = [nd["name"] for nd in nodes].index(names[jt["child"]])
        p = jt["parent"]
        want = rec.com_world[:, p] + np.einsum("fij,j->fi", R[:, p], np.asarray(jt["anchor_parent"]))
        worst = max(worst, float(np.abs(fk[:, k] - want).max()))
    root = [nd["name"] for nd in nodes].index(names[rec.model["root"]])
    np.testing.assert_allclose(fk[:, root], rec.com_world[:, rec.model["root"]], atol=2e-6)
    assert worst < 1e-3, f"{engine}: a BVH joint is {worst * 1e3:.3f} mm from the recording"


def test_bvh_scale_is_a_unit(tmp_path):
    _, _, rec = walk("ode")
    m = export.recording_to_bvh(rec, scale=1.0)
    cm = export.recording_to_bvh(rec, scale=100.0)
    off_m = float(re.search(r"JOINT lowerBack\s*\{\s*OFFSET [-\d.]+ ([-\d.]+)", m).group(1))
    off_cm = float(re.search(r"JOINT lowerBack\s*\{\s*OFFSET [-\d.]+ ([-\d.]+)", cm).group(1))
    assert off_cm == pytest.approx(100 * off_m, abs=1e-4)


# -- recording files -------------------------------------------------------------------------------------

def test_recording_file_round_trip(engine, tmp_path):
    _, _, rec = walk(engine)
    path = rec.save(tmp_path / "walk")
    assert path.suffix == ".npz"
    back = locotest.load_recording(path)
    for k in locotest.Recording._FIELDS:
        np.testing.assert_array_equal(getattr(back, k), getattr(rec, k), err_msg=k)
    assert back.engine == engine and back.hz == rec.hz and back.dt == rec.dt
    assert back.body_names == rec.body_names and back.model == rec.model
    assert back.pushes == [{k: v for k, v in p.items() if k != "character"} for p in rec.pushes]
    assert len(back.pushes) == 1 and back.pushes[0]["body"] == "torso"
    # the analysis takes it like a live recording
    assert analysis.step_starts(back).tolist() == analysis.step_starts(rec).tolist()


def test_load_recording_rejects_what_is_not_one(tmp_path):
    with pytest.raises(FileNotFoundError, match="no recording file"):
        locotest.load_recording(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    bad.write_text("not a zip")
    with pytest.raises(ValueError, match="not an NPZ file"):
        locotest.load_recording(bad)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(ValueError, match="no 'meta' entry"):
        locotest.load_recording(other)
    _, _, rec = walk("ode")
    good = rec.save(tmp_path / "good.npz")
    with np.load(good) as z:
        data = {k: z[k] for k in z.files}
    meta = json.loads(str(data["meta"]))
    meta["format"] = "something-else"
    np.savez(tmp_path / "fmt.npz", **{**data, "meta": np.array(json.dumps(meta))})
    with pytest.raises(ValueError, match="format is 'something-else'"):
        locotest.load_recording(tmp_path / "fmt.npz")
    data.pop("grf")
    np.savez(tmp_path / "short.npz", **data)
    with pytest.raises(ValueError, match="missing field"):
        locotest.load_recording(tmp_path / "short.npz")


def test_to_mjcf_rejects_an_unknown_up_axis():
    w = locotest.World("ode")
    c = w.add_character("instant")
    with pytest.raises(ValueError, match="up must be one of z, y, got 'x'"):
        w.to_mjcf(c, up="x")


@pytest.mark.parametrize("fmt", ["mjcf", "urdf", "bvh"])
def test_locotest_export_writes_each_format(fmt, tmp_path, capsys):
    from locotest.cli import main
    saved = walk("ode")[2].save(tmp_path / "ode.npz")
    out = tmp_path / f"x.{fmt}"
    main(["export", "--format", fmt, "--out", str(out), str(saved)])
    assert f"{fmt}: {out}" in capsys.readouterr().out
    text = out.read_text()
    if fmt == "bvh":
        nodes, frames, _ = parse_bvh(text)
        assert len(frames) == len(walk("ode")[2])
    else:
        ET.fromstring(text.split("?>", 1)[-1])
    if fmt == "mjcf":
        assert mujoco.MjModel.from_xml_path(str(out)).nbody == 17


def test_the_model_own_stops_are_the_worlds(character):
    """A loaded recording has no world: its exports read the stops from the model as the world does."""
    w = locotest.World("ode")
    c = w.add_character(character)
    model = locotest._core.character_model(locotest.character_path(character))
    np.testing.assert_array_equal(export._model_limits(model), w.joint_limits(c))
