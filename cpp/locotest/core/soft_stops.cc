#include "locotest/core/soft_stops.h"

#include <algorithm>
#include <cmath>

#include "locotest/core/joint_coordinates.h"

namespace locotest {
namespace {

// near phi1 = +-pi/2 the gradients of phi0 and phi2 grow like 1/cos(phi1): capped, so that the explicit
// spring stays stable (k |g|^2 dt^2 / I well below 1 for the lightest limbs)
constexpr double kMaxStopGain = 3.0;

double wrap_angle(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a <= -M_PI) a += 2 * M_PI;
  return a;
}

}  // namespace

double SoftBallStops::violation(const Vec3& phi) const {
  double v = 0;
  for (int k = 0; k < 3; ++k)
    if (active[k]) v += std::max(0.0, std::max(phi[k] - hi[k], lo[k] - phi[k]));
  return v;
}

SoftBallStops soft_ball_stops(const CharacterModel& m, int j) {
  const Joint& jt = m.joints[size_t(j)];
  const Eigen::Matrix<double, 3, 2> lim = joint_coordinate_limits(m, j);
  SoftBallStops st;
  st.joint = j;
  st.erp = jt.limit_erp;
  st.cfm = jt.limit_cfm;
  for (int k = 0; k < 3; ++k) {
    st.lo[k] = lim(k, 0);
    st.hi[k] = lim(k, 1);
    st.active[k] = !(st.lo[k] <= -M_PI && st.hi[k] >= M_PI);
  }
  return st;
}

bool soft_ball_stop_torque(const CharacterModel& m, const SoftBallStops& st, const Quat& qp, const Quat& qc,
                           const Vec3& w_rel, double dt, bool nearest_branch, bool gradient, Vec3* out) {
  const Joint& jt = m.joints[size_t(st.joint)];
  Vec3 phi = joint_coordinates(m, st.joint, qp, qc);
  double over = st.violation(phi);
  if (over <= 0) return false;
  if (nearest_branch) {
    // the same rotation as (phi0 + pi, +-pi - phi1, phi2 + pi): past the Cardan singularity the principal
    // angles jump by pi, and a stop reading them would kick; take the branch nearer the stops
    const Vec3 alt(wrap_angle(phi[0] + M_PI), (phi[1] >= 0 ? M_PI : -M_PI) - phi[1], wrap_angle(phi[2] + M_PI));
    const double over_alt = st.violation(alt);
    if (over_alt < over) {
      phi = alt;
      over = over_alt;
    }
    if (over <= 0) return false;
  }
  const Vec3 u[3] = {rotate(qp, jt.swing1), rotate(qp * axis_angle(phi[0], jt.swing1), jt.swing2),
                     rotate(qc, jt.twist)};
  const double kp = st.erp / (dt * st.cfm), kd = (1 - st.erp) / st.cfm;
  // w_rel = sum_k phi_k' u_k, so phi_k' = g_k . w_rel with g_k the rows of [u0 u1 u2]^-1; a torque s_k g_k
  // does the work s_k phi_k', which keeps the stop springs conservative
  Vec3 g[3] = {u[0], u[1], u[2]};
  if (gradient) {
    Mat3 U;
    for (int k = 0; k < 3; ++k) U.col(k) = u[k];
    if (std::abs(U.determinant()) > 1e-9) {
      const Mat3 inv = U.inverse();
      for (int k = 0; k < 3; ++k) {
        g[k] = inv.row(k).transpose();
        const double n = g[k].norm();
        if (n > kMaxStopGain) g[k] *= kMaxStopGain / n;
      }
    }
  }
  Vec3 tau = Vec3::Zero();
  for (int k = 0; k < 3; ++k) {
    if (!st.active[k]) continue;
    const double rate = g[k].dot(w_rel);
    if (phi[k] > st.hi[k])
      tau += std::min(0.0, -kp * (phi[k] - st.hi[k]) - kd * rate) * g[k];
    else if (phi[k] < st.lo[k])
      tau += std::max(0.0, kp * (st.lo[k] - phi[k]) - kd * rate) * g[k];
  }
  *out = tau;
  return true;
}

void hinge_chain_layout(const Joint& j, const CharacterQuirks& q, int* n, Vec3 axes[3], int coord[3]) {
  switch (j.type) {
    case JointType::kHinge:
      *n = 1;
      axes[0] = j.axis;
      coord[0] = 0;
      break;
    case JointType::kUniversal:
      *n = 2;
      if (q.universal_axes_reversed) {
        // docs/controller.md, Q1: q_rel = Q(beta, b) Q(alpha, a): first about the child axis b, then about the
        // parent axis a
        axes[0] = j.axis_b;
        coord[0] = 1;
        axes[1] = j.axis_a;
        coord[1] = 0;
      } else {
        axes[0] = j.axis_a;
        coord[0] = 0;
        axes[1] = j.axis_b;
        coord[1] = 1;
      }
      break;
    case JointType::kBall:
      // q_rel = Q(phi0, swing1) Q(phi1, swing2) Q(phi2, twist): the Cardan chain of ODE's Euler motor
      *n = 3;
      axes[0] = j.swing1;
      axes[1] = j.swing2;
      axes[2] = j.twist;
      for (int k = 0; k < 3; ++k) coord[k] = k;
      break;
  }
}

}  // namespace locotest
