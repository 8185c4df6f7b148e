#include "locotest/core/joint_coordinates.h"

namespace locotest {
namespace {

// intrinsic X-Y-Z angles of R expressed in the orthonormal right-handed basis (e1, e2, e1 x e2)
Vec3 xyz_angles(const Mat3& R, const Vec3& e1, const Vec3& e2) {
  Mat3 B;
  B.col(0) = e1;
  B.col(1) = e2;
  B.col(2) = e1.cross(e2);
  const Mat3 r = B.transpose() * R * B;
  return Vec3(std::atan2(-r(1, 2), r(2, 2)), std::asin(clampd(r(0, 2), -1.0, 1.0)), std::atan2(-r(0, 1), r(0, 0)));
}

}  // namespace

Vec3 joint_coordinates(const CharacterModel& m, int joint, const Quat& q_parent, const Quat& q_child) {
  const Joint& j = m.joints.at(joint);
  const Quat q = q_parent.conjugate() * q_child;
  switch (j.type) {
    case JointType::kHinge: {
      const Vec3 v(q.x(), q.y(), q.z());
      return Vec3(2.0 * std::atan2(v.dot(j.axis), q.w()), 0, 0);
    }
    case JointType::kUniversal: {
      const Mat3 R = q.toRotationMatrix();
      if (m.quirks.universal_axes_reversed) {
        const Vec3 e = xyz_angles(R, j.axis_b, j.axis_a);  // q = Q(beta, b) Q(alpha, a)
        return Vec3(e.y(), e.x(), 0);
      }
      const Vec3 e = xyz_angles(R, j.axis_a, j.axis_b);  // q = Q(alpha, a) Q(beta, b)
      return Vec3(e.x(), e.y(), 0);
    }
    case JointType::kBall: {
      // swing1 x swing2 = -twist, so the third angle is about -twist
      const Vec3 e = xyz_angles(q.toRotationMatrix(), j.swing1, j.swing2);
      return Vec3(e.x(), e.y(), -e.z());
    }
  }
  return Vec3::Zero();
}

Eigen::Matrix<double, 3, 2> joint_coordinate_limits(const CharacterModel& m, int joint) {
  const Joint& j = m.joints.at(joint);
  Eigen::Matrix<double, 3, 2> L = Eigen::Matrix<double, 3, 2>::Zero();
  switch (j.type) {
    case JointType::kHinge:
      L.row(0) << j.limit.lo, j.limit.hi;
      break;
    case JointType::kUniversal:
      L.row(0) << j.limit_a.lo, j.limit_a.hi;
      L.row(1) << j.limit_b.lo, j.limit_b.hi;
      break;
    case JointType::kBall: {
      // the Euler motor reads (-phi0, +phi1, -phi2): its stops bound those (docs/controller.md, Q3)
      const BallStops s = ball_stops(j, m.quirks);
      L.row(0) << -s.axis[0].hi, -s.axis[0].lo;
      L.row(1) << s.axis[1].lo, s.axis[1].hi;
      L.row(2) << -s.axis[2].hi, -s.axis[2].lo;
      break;
    }
  }
  return L;
}

}  // namespace locotest
