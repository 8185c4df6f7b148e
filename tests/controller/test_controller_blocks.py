"""The controller's building blocks (docs/controller.md#tests) against reference values computed independently
from the original's formulas, which the original's own routines reproduce to the printed digits."""
import math

import numpy as np
import pytest

_testing = pytest.importorskip("locotest._testing", reason="built without LOCOTEST_BUILD_TESTING")

ABS = 1e-9  # the reference values carry 9 decimals

WALKING_SWING_ANKLE_X = [(0.0, 0.3), (0.3, 0.3), (0.4, 0.0), (1.0, -0.3)]
WALKING_SWING_ANKLE_V_SCALE = [(-0.5, 2.0), (-0.1, 1.0), (0.0, 0.0), (0.1, 1.0), (0.5, 2.5), (1.0, 6.0), (1.1, 7.0),
                               (1.5, 3.0)]


@pytest.mark.parametrize("phase,value", [(0.1, 0.311111111), (0.35, 0.168750000), (0.7, -0.168750000)])
def test_catmull_rom_walking_swing_ankle(phase, value):
    assert _testing._catmull_rom(WALKING_SWING_ANKLE_X, phase) == pytest.approx(value, abs=ABS)


@pytest.mark.parametrize("v_z,value", [(0.0, 0.0), (0.3, 1.75), (1.05, 6.5)])
def test_linear_v_scale(v_z, value):
    assert _testing._linear_interp(WALKING_SWING_ANKLE_V_SCALE, v_z) == pytest.approx(value, abs=ABS)


def test_component_angle_is_base_times_scale():
    angle = _testing._catmull_rom(WALKING_SWING_ANKLE_X, 0.1) * _testing._linear_interp(WALKING_SWING_ANKLE_V_SCALE, 0.3)
    assert angle == pytest.approx(0.544444444, abs=ABS)


@pytest.mark.parametrize("phase", [0.25, 0.75])
def test_catmull_rom_happy_stance_knee(phase):
    knots = [(0.0, 0.5675), (0.5, 0.7775), (1.0, 0.5675)]
    assert _testing._catmull_rom(knots, phase) == pytest.approx(0.685625, abs=ABS)


@pytest.mark.parametrize("phase,value", [(0.1, 0.2), (0.3, 0.6), (0.5, 1.0)])
def test_strength_ramp_is_clamped_spline(phase, value):
    assert _testing._catmull_rom([(0.2, 0.2), (0.4, 1.0)], phase) == pytest.approx(value, abs=ABS)


@pytest.mark.parametrize("phase,value", [(0.25, 0.10125), (0.5, 0.15), (0.75, 0.106875), (1.0, 0.05)])
def test_default_swing_height_curve(phase, value):
    assert _testing._catmull_rom([(0.0, 0.04), (0.5, 0.15), (1.0, 0.05)], phase) == pytest.approx(value, abs=ABS)


def test_curve_edge_cases():
    assert _testing._catmull_rom([], 0.3) == 0.0
    assert _testing._catmull_rom([(0.4, 1.5)], 0.0) == 1.5  # one knot: a constant
    assert _testing._catmull_rom([(0.4, 1.5)], 0.9) == 1.5
    assert _testing._linear_interp([(0.0, 1.0), (1.0, 3.0)], -5.0) == 1.0  # clamped ends
    assert _testing._linear_interp([(0.0, 1.0), (1.0, 3.0)], 5.0) == 3.0
    assert _testing._linear_interp([(0.0, 1.0), (1.0, 3.0)], 0.25) == pytest.approx(1.5)


@pytest.mark.parametrize("x,expected", [(-1.0, 1.0), (0.0, 1.0), (0.5, 0.5), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0),
                                        (3.5, 0.5), (4.0, 1.0), (9.0, 1.0)])
def test_fuzzy_range(x, expected):
    assert _testing._fuzzy_range(x, 0.0, 1.0, 3.0, 4.0) == pytest.approx(expected)


def test_heading_of_tilted_orientation():
    q = (0.919068651, 0.105828534, 0.351368035, -0.143713742)  # Q(0.7, y) Q(0.3, x) Q(-0.2, z)
    h, angle = _testing._heading(q)
    assert h == pytest.approx((0.934065587, 0.0, 0.357101496, 0.0), abs=ABS)
    assert angle == pytest.approx(0.730325881, abs=2e-9)  # the quaternion above is itself rounded to 9 digits


def test_inverted_pendulum_step():
    assert _testing._ip_step((0.1, 0.0, 1.0), 0.9) == pytest.approx((0.039401532, 0.0, 0.338041681), abs=ABS)


def test_two_link_ik():
    q_hip, q_knee, knee = _testing._two_link_ik(hip=(0.08, -0.03, -0.01), target=(0.10, -0.78, 0.15),
                                             normal=(-1.0, 0.0, 0.0), thigh=(0.0, -0.4, 0.0),
                                             shin=(0.01, -0.46, 0.0), knee_axis=(-1.0, 0.0, 0.0))
    assert knee == pytest.approx((0.089121495, -0.331605206, 0.252585411), abs=ABS)
    assert q_hip == pytest.approx((0.936484285, -0.350467162, -0.001921334, 0.012894219), abs=ABS)
    assert q_knee == pytest.approx((0.891344848, 0.45332589, 0.0, 0.0), abs=ABS)
    # knee angle about (-1, 0, 0) = -0.940986261
    assert -2 * math.atan2(q_knee[1], q_knee[0]) == pytest.approx(-0.940986261, abs=ABS)


def _q(angle, axis):
    s = math.sin(angle / 2)
    return (math.cos(angle / 2), s * axis[0], s * axis[1], s * axis[2])


def test_pd_torque_about_x():
    tau = _testing._pd_torque(_q(0.2, (1, 0, 0)), _q(0.5, (1, 0, 0)), (0.5, 0, 0), (0, 0, 0), kp=300, kd=35,
                           torque_limit=200)
    assert tau == pytest.approx((-72.5, 0.0, 0.0), abs=ABS)  # the child receives +72.5 about x


def test_pd_torque_scaled_in_child_frame():
    tau = _testing._pd_torque((1, 0, 0, 0), _q(1.0, (0, 0, 1)), (0, 0, 0), (0, 0, 0), kp=50, kd=15, torque_limit=100,
                           scale=(1, 0.2, 0.2))
    assert tau == pytest.approx((0.0, 0.0, -10.0), abs=ABS)


def test_pd_torque_is_clamped_and_strength_scaled():
    # 300 N m/rad * 1 rad about x against a 200 N m limit; strength halves it before the clamp
    full = _testing._pd_torque((1, 0, 0, 0), _q(1.0, (1, 0, 0)), (0, 0, 0), (0, 0, 0), kp=300, kd=35, torque_limit=200)
    half = _testing._pd_torque((1, 0, 0, 0), _q(1.0, (1, 0, 0)), (0, 0, 0), (0, 0, 0), kp=300, kd=35, torque_limit=200,
                            strength=0.5)
    assert full == pytest.approx((-200.0, 0.0, 0.0))
    assert half == pytest.approx((-150.0, 0.0, 0.0))


def test_pd_takes_the_short_way_round():
    # 3.5 rad about +z is 2*pi - 3.5 rad about -z: the child is pulled the short way, about -z
    tau = _testing._pd_torque((1, 0, 0, 0), _q(3.5, (0, 0, 1)), (0, 0, 0), (0, 0, 0), kp=1, kd=0.1, torque_limit=1e6)
    assert tau[2] == pytest.approx(2 * math.pi - 3.5)


@pytest.mark.parametrize("angle", [1e-9, 1e-6, 1e-3, 0.02, 2 * math.asin(0.05) * (1 - 1e-12),
                                   2 * math.asin(0.05) * (1 + 1e-12), 0.2, 1.0, 2.0, 3.0])
def test_pd_error_angle_is_exact_at_every_size(angle):
    # identity against a rotation by `angle`: the torque is -kp times the rotation vector, whichever way the
    # controller evaluates 2 asin(|v|) / |v| (a series for small errors, asin beyond)
    axis = (0.48, -0.6, 0.64)
    tau = _testing._pd_torque((1, 0, 0, 0), _q(angle, axis), (0, 0, 0), (0, 0, 0), kp=1, kd=0, torque_limit=1e6)
    assert tau == pytest.approx(tuple(-angle * a for a in axis), rel=1e-13, abs=1e-300)


def _rotate(q, v):
    w, x, y, z = q
    u = (x, y, z)
    c = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    c2 = (u[1] * c[2] - u[2] * c[1], u[2] * c[0] - u[0] * c[2], u[0] * c[1] - u[1] * c[0])
    return tuple(v[i] + 2 * (w * c[i] + c2[i]) for i in range(3))


def _mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


@pytest.mark.parametrize("target", [(0.08, -0.70, 0.20), (0.0, -0.75, -0.1), (0.15, -0.6, 0.3), (0.08, -0.5, 0.0)])
def test_two_link_ik_reaches_the_target(target):
    # straight links: the chain's forward kinematics land on the target (the first is in the leg plane, so
    # the knee axis already is the plane normal and the IK's first rotation is the identity)
    hip, thigh, shin = (0.08, -0.03, -0.01), (0.0, -0.4, 0.0), (0.0, -0.45, 0.0)
    q_hip, q_knee, knee = _testing._two_link_ik(hip=hip, target=target, normal=(-1.0, 0.0, 0.0), thigh=thigh,
                                             shin=shin, knee_axis=(-1.0, 0.0, 0.0))
    assert sum(c * c for c in q_hip) == pytest.approx(1.0, abs=1e-14)
    assert sum(c * c for c in q_knee) == pytest.approx(1.0, abs=1e-14)
    assert tuple(h + t for h, t in zip(hip, _rotate(q_hip, thigh))) == pytest.approx(knee, abs=1e-12)
    end = tuple(k + s for k, s in zip(knee, _rotate(_mul(q_hip, q_knee), shin)))
    assert end == pytest.approx(target, abs=1e-12)


def _conj(q):
    return (q[0], -q[1], -q[2], -q[3])


def _unit_quat(rng):
    q = rng.normal(size=4)
    return tuple(q / np.linalg.norm(q))


@pytest.mark.parametrize("n", [1, 2, 7, 16])
def test_batched_pd_law_is_the_joint_law(n):
    # the controller runs the PD law on joints in SSE2 pairs: each joint must get what the one-joint law gives
    # (parent-frame law, rotated to the world), at error sizes on both sides of the series/asin switch, with
    # clamping, strengths, desired velocities and an odd joint left alone in its pair
    rng = np.random.default_rng(n)
    parent, child, q_d, omega, omega_d, kp, kd, limit, scale, strength = ([] for _ in range(10))
    for j in range(n):
        qp = _unit_quat(rng)
        angle = [1e-12, 1e-4, 0.05, 0.0999, 0.1001, 0.5, 2.0, 3.1][j % 8]
        axis = rng.normal(size=3)
        q_r = _q(angle, tuple(axis / np.linalg.norm(axis)))
        parent.append(qp)
        child.append(_mul(qp, q_r))
        q_d.append(_unit_quat(rng) if j % 3 else (1.0, 0.0, 0.0, 0.0))
        omega.append(tuple(rng.normal(size=3)))
        omega_d.append(tuple(rng.normal(size=3)) if j % 2 else (0.0, 0.0, 0.0))
        kp.append(float(rng.uniform(10, 500)))
        kd.append(float(rng.uniform(1, 50)))
        limit.append(float(rng.choice([5.0, 1e4])))
        scale.append(tuple(rng.uniform(0.2, 1.0, size=3)))
        strength.append(float(rng.uniform(0, 1)))
    batched = _testing._pd_batch(parent, child, q_d, omega, omega_d, kp, kd, limit, scale, strength)
    for j in range(n):
        q_r = _mul(_conj(parent[j]), child[j])
        omega_r_parent = _rotate(_conj(parent[j]), omega[j])
        omega_d_parent = _rotate(q_r, omega_d[j])
        tau_parent = _testing._pd_torque(q_r, q_d[j], omega_r_parent, omega_d_parent, kp=kp[j], kd=kd[j],
                                      torque_limit=limit[j], scale=scale[j], strength=strength[j])
        expected = _rotate(parent[j], tau_parent)
        assert batched[j] == pytest.approx(expected, rel=1e-10, abs=1e-9 * (1 + max(map(abs, expected))))


def test_two_link_ik_folds_the_knee_for_a_target_at_the_hip():
    # a target 3 cm from the hip cannot be reached with a 0.40 m thigh and a 0.45 m shin: the knee lies on the
    # hip-target line, the two links are antiparallel and the knee turns by pi about its axis (the angle-axis
    # branch, as the original builds it)
    q_hip, q_knee, knee = _testing._two_link_ik(hip=(0.0, 0.0, 0.0), target=(0.0, -0.03, 0.0), normal=(-1.0, 0.0, 0.0),
                                             thigh=(0.0, -0.4, 0.0), shin=(0.0, -0.45, 0.0),
                                             knee_axis=(-1.0, 0.0, 0.0))
    assert q_knee == pytest.approx((math.cos(math.pi / 2), -1.0, 0.0, 0.0), abs=1e-12)
    assert knee[0] == pytest.approx(0.0, abs=1e-12) and knee[2] == pytest.approx(0.0, abs=1e-12)
    assert all(math.isfinite(x) for x in q_hip)
