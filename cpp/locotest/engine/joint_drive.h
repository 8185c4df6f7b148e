// What the adapters' implicit joint drives (Engine::set_joint_drives) share: the drive's error as the explicit
// PD computes it, and a drive's gains and torque limit along one axis.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "locotest/core/math.h"
#include "locotest/engine/engine.h"

namespace locotest {

/// The child-frame error of the drive's law: the rotation vector of q_r* target, q_r = q_p* q_c (the
/// explicit PD's, actuation.cc).
inline Vec3 joint_drive_error(const Quat& qp, const Quat& qc, const Quat& target) {
  Quat qe = (qp.conjugate() * qc).conjugate() * target;
  if (qe.w() < 0) qe.coeffs() *= -1;
  const Vec3 v(qe.x(), qe.y(), qe.z());
  const double s = v.norm();
  return s < 1e-12 ? Vec3::Zero() : Vec3(2.0 * std::asin(std::min(s, 1.0)) * v / s);
}

/// The gain of per-axis gains k (child frame) along the unit axis u (child frame): u . (k u).
inline double joint_drive_gain(const Vec3& k, const Vec3& u) { return k.dot(u.cwiseProduct(u)); }

/// The largest torque along the unit axis u (child frame) within the per-axis limit: min_i limit_i / |u_i|.
inline double joint_drive_limit(const Vec3& limit, const Vec3& u) {
  double f = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i)
    if (std::abs(u[i]) > 1e-12) f = std::min(f, limit[i] / std::abs(u[i]));
  return f > 0 ? f : 0.0;
}

/// The drive's whole torque on the child (child frame) at the state given, as the explicit PD's law.
inline Vec3 joint_drive_torque(const JointDrive& d, const Vec3& e, const Vec3& w_r) {
  return d.kp.cwiseProduct(e) + d.kd.cwiseProduct(d.target_velocity - w_r);
}

}  // namespace locotest
