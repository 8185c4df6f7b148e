#include "locotest/controller/control_math.h"

#include <algorithm>
#include <cmath>

namespace locotest {
namespace {

constexpr double kIkReach = 0.993;  // the leg never stretches beyond 99.3 % of its length
constexpr double kIpGainCoronal = 1.3, kIpGainSagittal = 1.1;

double angle_between(const Vec3& a, const Vec3& b) {
  const double n = a.norm() * b.norm();
  if (!(n > 0.0)) return 0.0;
  return std::acos(clampd(a.dot(b) / n, -1.0, 1.0));
}

// 2 asin(l) / l, the rotation angle per unit of |vec(q)|: the Maclaurin series of asin(l) / l for small l
// (every joint that tracks its target; through l^12 the error is below one ulp for l < 0.05), asin beyond
double angle_per_sine(double l) {
  if (l < 0.05) {
    const double x = l * l;
    return 2.0 * (1.0 + x * (1.0 / 6 + x * (3.0 / 40 + x * (5.0 / 112 + x * (35.0 / 1152 + x * (63.0 / 2816 +
                                                                                               x * (231.0 / 13312)))))));
  }
  return 2.0 * std::asin(l) / l;
}

}  // namespace

Vec3 pd_torque_child(const Quat& q_r, const Quat& q_d, const Vec3& omega_r, const Vec3& omega_d, const PdGains& g,
                     double strength, Quat* q_err_out) {
  const Quat q_e = q_r.conjugate() * q_d;
  if (q_err_out) *q_err_out = q_e;
  const Vec3 v_e = q_e.vec();
  const double len = v_e.norm();
  Vec3 tc = g.kd * (omega_r - omega_d);
  if (len >= 1e-10) {
    // the short way round: flip with the sign of the scalar part (sgn(0) = +1); the rotation vector of
    // q_e is already in the child frame
    const double lambda = std::min(len, 1.0);
    tc -= (g.kp * (q_e.w() < 0.0 ? -1.0 : 1.0) * angle_per_sine(lambda)) * v_e;
  }
  for (int i = 0; i < 3; ++i) {
    const double lim = g.scale[i] * g.torque_limit;
    tc[i] = clampd(g.scale[i] * (strength * tc[i]), -lim, lim);
  }
  return tc;
}

Vec3 pd_torque(const Quat& q_r, const Quat& q_d, const Vec3& omega_r, const Vec3& omega_d, const PdGains& g,
               double strength, Quat* q_err_out) {
  return rotate(q_r, pd_torque_child(q_r, q_d, rotate_inv(q_r, omega_r), rotate_inv(q_r, omega_d), g, strength,
                                     q_err_out));
}

Quat rotation_between(const Vec3& a, const Vec3& b) {
  // (|a||b| + a.b, a x b) is the half-angle rotation unnormalised: no acos, no sine and cosine
  const Vec3 axis = a.cross(b);
  const double w = std::sqrt(a.squaredNorm() * b.squaredNorm()) + a.dot(b);
  const double n = std::sqrt(w * w + axis.squaredNorm());
  if (!(n > 0.0) || axis.squaredNorm() == 0.0) {
    // parallel, antiparallel or a zero vector: the angle-axis form, whose axis is then zero
    return axis_angle(angle_between(a, b), Vec3::Zero());
  }
  return Quat(w / n, axis.x() / n, axis.y() / n, axis.z() / n);
}

void two_link_ik(const Vec3& hip, const Vec3& target, const Vec3& normal, const Vec3& thigh, const Vec3& shin,
                 const Vec3& knee_axis, Quat* q_hip, Quat* q_knee, Vec3* knee_out) {
  const Vec3 l = target - hip;
  const Vec3 n = unit_or_zero(l.cross(normal.cross(l)));
  const double r1 = thigh.norm(), r2 = shin.norm();
  const double r = std::min(l.norm(), kIkReach * (r1 + r2));
  const double alpha = (r1 * r1 - r2 * r2 + r * r) / (2.0 * r);
  const double beta = std::sqrt(std::max(0.0, r1 * r1 - alpha * alpha));
  const Vec3 e1 = unit_or_zero(l);
  const Vec3 e2 = unit_or_zero(e1.cross(n));
  const Vec3 knee = hip + alpha * e1 - beta * e2;
  if (knee_out) *knee_out = knee;

  // thigh: first turn the knee axis onto the plane normal, then swing the thigh onto hip->knee
  const Quat q1 = rotation_between(knee_axis, n);
  const Vec3 thigh_now = rotate(q1, thigh);
  const Vec3 hip_to_knee = knee - hip;
  *q_hip = rotation_between(thigh_now, hip_to_knee) * q1;

  // knee: the angle between the two links, signed by the plane normal, about the knee axis
  const Vec3 knee_to_target = target - knee;
  const Vec3 bend = hip_to_knee.cross(knee_to_target);
  const double sine = bend.norm();
  const double w = std::sqrt(hip_to_knee.squaredNorm() * knee_to_target.squaredNorm()) +
                   hip_to_knee.dot(knee_to_target);
  const double len = std::sqrt(w * w + sine * sine);
  if (!(len > 0.0) || sine == 0.0) {
    *q_knee = axis_angle(angle_between(hip_to_knee, knee_to_target), knee_axis);
  } else {
    const double s = (bend.dot(n) < 0.0 ? -sine : sine) / len;
    *q_knee = Quat(w / len, s * knee_axis.x(), s * knee_axis.y(), s * knee_axis.z());
  }
}

Vec3 ip_step(const Vec3& v, double h) {
  const double g2 = 4 * kGravity * kGravity;
  return Vec3(v.x() * std::sqrt(h / kGravity + v.x() * v.x() / g2) * kIpGainCoronal, 0.0,
              v.z() * std::sqrt(h / kGravity + v.z() * v.z() / g2) * kIpGainSagittal);
}

}  // namespace locotest
