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

}  // namespace

Vec3 pd_torque(const Quat& q_r, const Quat& q_d, const Vec3& omega_r, const Vec3& omega_d, const PdGains& g,
               double strength, Quat* q_err_out) {
  const Quat q_e = q_r.conjugate() * q_d;
  if (q_err_out) *q_err_out = q_e;
  const Vec3 v_e = q_e.vec();
  const double len = v_e.norm();
  Vec3 e = Vec3::Zero();
  if (len >= 1e-10) {
    // the short way round: flip with the sign of the scalar part (sgn(0) = +1)
    const double lambda = std::min(len, 1.0);
    const double theta = 2.0 * std::asin(lambda);
    e = (q_e.w() < 0.0 ? -1.0 : 1.0) * theta * v_e / lambda;
  }
  Vec3 tau = -g.kp * rotate(q_r, e) - g.kd * (omega_d - omega_r);
  tau *= strength;
  Vec3 tc = rotate_inv(q_r, tau);
  for (int i = 0; i < 3; ++i) {
    const double lim = g.scale[i] * g.torque_limit;
    tc[i] = clampd(g.scale[i] * tc[i], -lim, lim);
  }
  return rotate(q_r, tc);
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
  const Quat q1 = axis_angle(angle_between(knee_axis, n), unit_or_zero(knee_axis.cross(n)));
  const Vec3 thigh_now = rotate(q1, thigh);
  const Vec3 hip_to_knee = knee - hip;
  *q_hip = axis_angle(angle_between(thigh_now, hip_to_knee), unit_or_zero(thigh_now.cross(hip_to_knee))) * q1;

  const Vec3 knee_to_target = target - knee;
  double gamma = angle_between(hip_to_knee, knee_to_target);
  if (hip_to_knee.cross(knee_to_target).dot(n) < 0.0) gamma = -gamma;
  *q_knee = axis_angle(gamma, knee_axis);
}

Vec3 ip_step(const Vec3& v, double h) {
  const double g2 = 4 * kGravity * kGravity;
  return Vec3(v.x() * std::sqrt(h / kGravity + v.x() * v.x() / g2) * kIpGainCoronal, 0.0,
              v.z() * std::sqrt(h / kGravity + v.z() * v.z() / g2) * kIpGainSagittal);
}

}  // namespace locotest
