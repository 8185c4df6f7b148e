// The walking controller's stateless formulas: the PD law, the swing-leg two-link IK and the
// inverted-pendulum step. WalkController composes them; tests check them against reference values.
#pragma once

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
/// CONTROLLER.md 7.2: error rotation q_r* q_d taken the short way, strength-scaled, then scaled and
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

/// The shortest rotation taking the direction of a onto that of b (identity when either is zero or they are
/// parallel; for antiparallel vectors, the angle-axis form with a zero axis, as the original builds it).
Quat rotation_between(const Vec3& a, const Vec3& b);

/// Two-link IK (CONTROLLER.md 8.6), all vectors in the frame of the first link's parent.
/// @param hip joint centre of the first link; @param target where the end of the second link should be
/// @param normal preferred normal of the leg plane; @param thigh, shin link vectors in their own frames
/// @param knee_axis knee axis in the thigh frame
/// @param q_hip, q_knee out: first link relative to its parent, second relative to the first
/// @param knee_out if not null, receives the knee position
void two_link_ik(const Vec3& hip, const Vec3& target, const Vec3& normal, const Vec3& thigh, const Vec3& shin,
                 const Vec3& knee_axis, Quat* q_hip, Quat* q_knee, Vec3* knee_out = nullptr);

/// Inverted-pendulum step (CONTROLLER.md 8.1): where, relative to the COM in the character frame,
/// a step would bring the pendulum of height h and velocity v (character frame) to rest. y is 0.
Vec3 ip_step(const Vec3& v, double h);

}  // namespace locotest
