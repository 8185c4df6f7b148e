// The walking controller's stateless formulas: the PD law, the swing-leg two-link IK and the
// inverted-pendulum step. WalkController composes them; tests check them against reference values.
#pragma once

#include <vector>

#include "locotest/controller/controller_spec.h"
#include "locotest/core/math.h"

namespace locotest {

/// Gravity the controller compensates and predicts with, m/s^2 (the original's figure).
inline constexpr double kGravity = 9.8;

/// v / |v|, or the zero vector for a zero v (a rotation about it is then the identity for a zero angle).
inline Vec3 unit_or_zero(const Vec3& v) {
  const double n = v.norm();
  return n > 0.0 ? Vec3(v / n) : Vec3::Zero();
}

/// PD joint torque in the joint's parent frame, joint convention (the child receives the negative),
/// docs/controller.md#pd-law: error rotation q_r* q_d taken the short way, strength-scaled, then scaled and
/// clamped per axis in the child frame.
/// @param q_r current child-in-parent rotation; @param q_d desired one
/// @param omega_r, omega_d current and desired relative angular velocity, parent frame
/// @param q_err_out if not null, receives q_r* q_d
Vec3 pd_torque(const Quat& q_r, const Quat& q_d, const Vec3& omega_r, const Vec3& omega_d, const PdGains& gains,
               double strength, Quat* q_err_out = nullptr);

/// The same law with everything in the child frame: omega_r and omega_d are given in the child frame and the
/// scaled, clamped torque is returned there (rotate by the child's orientation for the world torque). The
/// controller's form: two rotations fewer than going through the parent frame.
Vec3 pd_torque_child(const Quat& q_r, const Quat& q_d, const Vec3& omega_r, const Vec3& omega_d,
                     const PdGains& gains, double strength, Quat* q_err_out = nullptr);

/// The PD law's rotation error as a vector in the child frame: q_e = q_r* q_d taken the short way, its
/// rotation vector with the law's clamp of |vec(q_e)| at 1 (pd_torque_child's error; zero below 1e-10).
Vec3 pd_error_vector(const Quat& q_e);

/// Per-joint work of the controller over all joints at once: the PD law (pd_torque_child) and the gravity
/// compensation torque. Joints go in pairs, each field holding the two joints of a pair side by side, so that
/// the compiler runs a pair per SSE2 instruction. The caller writes the inputs of each joint (lane j % 2 of
/// pair(j)), pd() and gravity() the outputs; gains and anchors are set once. Unlike pd_torque_child, pd()
/// takes the two world orientations and the world relative velocity, and returns the world torque.
struct JointPair {
  // PD inputs: parent and child orientation, desired child-in-parent rotation q_d, relative angular velocity
  // (world frame), desired relative angular velocity (child frame), strength
  double pw[2], px[2], py[2], pz[2], cw[2], cx[2], cy[2], cz[2], dw[2], dx[2], dy[2], dz[2];
  double ox[2], oy[2], oz[2], odx[2], ody[2], odz[2], strength[2];
  // PD outputs: q_r = q_p* q_c, the error rotation q_r* q_d, the torque (world frame)
  double rw[2], rx[2], ry[2], rz[2], ew[2], ex[2], ey[2], ez[2], tx[2], ty[2], tz[2];
  // gains, set once: kp, kd, per-axis scale and scaled limit
  double kp[2], kd[2], sx[2], sy[2], sz[2], lx[2], ly[2], lz[2];
  // gravity inputs: the parent's position, x and z (its orientation is pw..pz), the joint's anchor in the parent
  // (set once), and sum m_b p_b (x, z) and sum m_b over the bodies the joint carries
  double ppx[2], ppz[2], ax[2], ay[2], az[2], mx[2], mz[2], m[2];
  // gravity output: the torque's x and z (its y is 0)
  double gx[2], gz[2];
};

class JointBatch {
 public:
  JointBatch() = default;
  /// @param anchors each joint's position in its parent's frame
  JointBatch(const std::vector<PdGains>& gains, const std::vector<Vec3>& anchors);
  int size() const { return n_; }
  /// The pair of joint j; its lane is j % 2.
  JointPair& pair(int j) { return pairs_[size_t(j >> 1)]; }
  const JointPair& pair(int j) const { return pairs_[size_t(j >> 1)]; }
  /// The PD inputs of joint j: world orientations of parent and child, the desired child-in-parent rotation,
  /// the relative angular velocity (world frame), the desired one (child frame) and the strength.
  void set_pd_inputs(int j, const Quat& parent, const Quat& child, const Quat& q_d, const Vec3& omega,
                     const Vec3& omega_d, double strength) {
    JointPair& b = pair(j);
    const int l = j & 1;
    b.pw[l] = parent.w(), b.px[l] = parent.x(), b.py[l] = parent.y(), b.pz[l] = parent.z();
    b.cw[l] = child.w(), b.cx[l] = child.x(), b.cy[l] = child.y(), b.cz[l] = child.z();
    b.dw[l] = q_d.w(), b.dx[l] = q_d.x(), b.dy[l] = q_d.y(), b.dz[l] = q_d.z();
    b.ox[l] = omega.x(), b.oy[l] = omega.y(), b.oz[l] = omega.z();
    set_desired_velocity(j, omega_d);
    b.strength[l] = strength;
  }
  void set_desired_velocity(int j, const Vec3& omega_d) {
    JointPair& b = pair(j);
    const int l = j & 1;
    b.odx[l] = omega_d.x(), b.ody[l] = omega_d.y(), b.odz[l] = omega_d.z();
  }
  /// The gravity inputs of joint j besides the parent orientation: the parent's position (x and z are used),
  /// sum m_b p_b (x, z) and sum m_b over the bodies it carries.
  void set_gravity_inputs(int j, const Vec3& parent_position, double moment_x, double moment_z, double mass) {
    JointPair& b = pair(j);
    const int l = j & 1;
    b.ppx[l] = parent_position.x(), b.ppz[l] = parent_position.z();
    b.mx[l] = moment_x, b.mz[l] = moment_z, b.m[l] = mass;
  }
  /// Outputs of joint j: pd()'s world torque, q_r, error rotation and the q_d it was given; gravity()'s torque.
  Vec3 pd_torque(int j) const { return Vec3(pair(j).tx[j & 1], pair(j).ty[j & 1], pair(j).tz[j & 1]); }
  Quat q_r(int j) const { return Quat(pair(j).rw[j & 1], pair(j).rx[j & 1], pair(j).ry[j & 1], pair(j).rz[j & 1]); }
  Quat q_err(int j) const { return Quat(pair(j).ew[j & 1], pair(j).ex[j & 1], pair(j).ey[j & 1], pair(j).ez[j & 1]); }
  Quat q_d(int j) const { return Quat(pair(j).dw[j & 1], pair(j).dx[j & 1], pair(j).dy[j & 1], pair(j).dz[j & 1]); }
  Vec3 gravity_torque(int j) const { return Vec3(pair(j).gx[j & 1], 0.0, pair(j).gz[j & 1]); }
  /// Every joint's q_r, error rotation and world torque from the PD inputs.
  void pd();
  /// Every joint's gravity torque (sum m_b p_b - M joint) x (0, -g, 0) from the gravity inputs and the
  /// parent orientations.
  void gravity();

 private:
  int n_ = 0;
  std::vector<JointPair> pairs_;
};

/// applied[k] += clamp(target[k] - applied[k], -limit, limit) for k < n (docs/controller.md#rate-limit).
void rate_limit_toward(double* applied, const double* target, int n, double limit);

/// The shortest rotation taking the direction of a onto that of b (identity when either is zero or they are
/// parallel; for antiparallel vectors, the angle-axis form with a zero axis, as the original builds it).
Quat rotation_between(const Vec3& a, const Vec3& b);

/// Two-link IK (docs/controller.md#swing-leg-ik), all vectors in the frame of the first link's parent.
/// @param hip joint centre of the first link; @param target where the end of the second link should be
/// @param normal preferred normal of the leg plane; @param thigh, shin link vectors in their own frames
/// @param knee_axis knee axis in the thigh frame
/// @param q_hip, q_knee out: first link relative to its parent, second relative to the first
/// @param knee_out if not null, receives the knee position
void two_link_ik(const Vec3& hip, const Vec3& target, const Vec3& normal, const Vec3& thigh, const Vec3& shin,
                 const Vec3& knee_axis, Quat* q_hip, Quat* q_knee, Vec3* knee_out = nullptr);
/// two_link_ik for two targets at once (the controller's now and look-ahead), one per SSE2 lane; each lane gets
/// exactly what two_link_ik gives for its target. @param knee_out if not null, receives both knee positions
void two_link_ik2(const Vec3& hip, const Vec3 target[2], const Vec3& normal, const Vec3& thigh, const Vec3& shin,
                  const Vec3& knee_axis, Quat q_hip[2], Quat q_knee[2], Vec3 knee_out[2] = nullptr);

/// Inverted-pendulum step (docs/controller.md#inverted-pendulum-step): where, relative to the COM in the
/// character frame, a step would bring the pendulum of height h and velocity v (character frame) to rest. y is 0.
Vec3 ip_step(const Vec3& v, double h);

}  // namespace locotest
