#include "locotest/engines/mujoco/mj_stops.h"

#include <algorithm>
#include <cmath>

#include "locotest/core/joint_coordinates.h"

namespace locotest::mj {
namespace {

constexpr double kMaxStopGain = 3.0;

double wrap_angle(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a <= -M_PI) a += 2 * M_PI;
  return a;
}

}  // namespace

SoftStops soft_stops_of(const CharacterModel& cm, int j) {
  const Joint& jt = cm.joints[j];
  const Eigen::Matrix<double, 3, 2> lim = joint_coordinate_limits(cm, j);
  SoftStops st;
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

void apply_soft_stops(const std::vector<MjCharacter>& chars, const MjSettings& s, mjData* d, double dt) {
  for (const MjCharacter& ch : chars)
    for (const SoftStops& st : ch.stops) {
      const Joint& jt = ch.model.joints[st.joint];
      const int bp = ch.body[jt.parent], bc = ch.body[jt.child];
      const Quat qp(d->xquat[4 * bp], d->xquat[4 * bp + 1], d->xquat[4 * bp + 2], d->xquat[4 * bp + 3]);
      const Quat qc(d->xquat[4 * bc], d->xquat[4 * bc + 1], d->xquat[4 * bc + 2], d->xquat[4 * bc + 3]);
      Vec3 phi = joint_coordinates(ch.model, st.joint, qp, qc);
      double over = st.violation(phi);
      if (over <= 0) continue;
      if (s.cardan_branch == "nearest") {
        // the same rotation as (phi0 + pi, +-pi - phi1, phi2 + pi): past the Cardan singularity the
        // principal angles jump by pi, and a stop reading them would kick; take the branch nearer the stops
        const Vec3 alt(wrap_angle(phi[0] + M_PI), (phi[1] >= 0 ? M_PI : -M_PI) - phi[1], wrap_angle(phi[2] + M_PI));
        const double over_alt = st.violation(alt);
        if (over_alt < over) {
          phi = alt;
          over = over_alt;
        }
        if (over <= 0) continue;
      }
      // cvel's rotational part is the world angular velocity
      const Vec3 w_rel = Vec3(d->cvel[6 * bc], d->cvel[6 * bc + 1], d->cvel[6 * bc + 2]) -
                         Vec3(d->cvel[6 * bp], d->cvel[6 * bp + 1], d->cvel[6 * bp + 2]);
      const Vec3 u[3] = {rotate(qp, jt.swing1), rotate(qp * axis_angle(phi[0], jt.swing1), jt.swing2),
                         rotate(qc, jt.twist)};
      const double kp = st.erp / (dt * st.cfm), kd = (1 - st.erp) / st.cfm;
      // w_rel = sum_k phi_k' u_k, so phi_k' = g_k . w_rel with g_k the rows of [u0 u1 u2]^-1; a torque
      // s_k g_k does the work s_k phi_k', which keeps the stop springs conservative
      Vec3 g[3] = {u[0], u[1], u[2]};
      if (s.stop_axes == "gradient") {
        Mat3 U;
        for (int k = 0; k < 3; ++k) U.col(k) = u[k];
        // near phi1 = +-pi/2 the gradients of phi0 and phi2 grow like 1/cos(phi1): capped, so that the
        // explicit spring stays stable (k |g|^2 dt^2 / I well below 1 for the lightest limbs)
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
      mjtNum* tp = d->xfrc_applied + 6 * bp + 3;
      mjtNum* tc = d->xfrc_applied + 6 * bc + 3;
      for (int a = 0; a < 3; ++a) {
        tc[a] += tau[a];
        tp[a] -= tau[a];
      }
    }
}

}  // namespace locotest::mj
