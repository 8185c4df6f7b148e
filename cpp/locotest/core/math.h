// Small geometric helpers shared by the model, the controller and the adapters (Eigen only).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace locotest {

using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;  // Eigen stores (x, y, z, w); construct as Quat(w, x, y, z)
using Mat3 = Eigen::Matrix3d;

/// Rotation by angle about a unit axis: (cos a/2, sin a/2 axis).
inline Quat axis_angle(double angle, const Vec3& axis) {
  const double s = std::sin(0.5 * angle);
  return Quat(std::cos(0.5 * angle), s * axis.x(), s * axis.y(), s * axis.z());
}

/// Rotates v by q without building a matrix.
inline Vec3 rotate(const Quat& q, const Vec3& v) { return q._transformVector(v); }
/// Rotates v by the inverse of q.
inline Vec3 rotate_inv(const Quat& q, const Vec3& v) { return q.conjugate()._transformVector(v); }

/// Twist of q about the world up axis (y): (w, 0, y, 0) / |(w, y)|.
inline Quat heading_of(const Quat& q) {
  const double n = std::sqrt(q.w() * q.w() + q.y() * q.y());
  if (n < 1e-300) return Quat::Identity();
  return Quat(q.w() / n, 0.0, q.y() / n, 0.0);
}

/// Heading angle of q about +y, wrapped to (-pi, pi].
inline double heading_angle(const Quat& q) {
  double a = 2.0 * std::atan2(q.y(), q.w());
  if (a > M_PI) a -= 2.0 * M_PI;
  if (a <= -M_PI) a += 2.0 * M_PI;
  return a;
}

inline double clampd(double x, double lo, double hi) { return std::min(std::max(x, lo), hi); }

}  // namespace locotest
