#include "locotest/engines/mujoco/mj_stops.h"

#include "locotest/core/soft_stops.h"

namespace locotest::mj {

void apply_soft_stops(const std::vector<MjCharacter>& chars, const MjSettings& s, mjData* d, double dt) {
  const bool nearest = s.cardan_branch == "nearest", gradient = s.stop_axes == "gradient";
  for (const MjCharacter& ch : chars)
    for (const SoftStops& st : ch.stops) {
      const Joint& jt = ch.model.joints[st.joint];
      const int bp = ch.body[jt.parent], bc = ch.body[jt.child];
      const Quat qp(d->xquat[4 * bp], d->xquat[4 * bp + 1], d->xquat[4 * bp + 2], d->xquat[4 * bp + 3]);
      const Quat qc(d->xquat[4 * bc], d->xquat[4 * bc + 1], d->xquat[4 * bc + 2], d->xquat[4 * bc + 3]);
      // cvel's rotational part is the world angular velocity
      const Vec3 w_rel = Vec3(d->cvel[6 * bc], d->cvel[6 * bc + 1], d->cvel[6 * bc + 2]) -
                         Vec3(d->cvel[6 * bp], d->cvel[6 * bp + 1], d->cvel[6 * bp + 2]);
      Vec3 tau;
      if (!soft_ball_stop_torque(ch.model, st, qp, qc, w_rel, dt, nearest, gradient, &tau)) continue;
      mjtNum* tp = d->xfrc_applied + 6 * bp + 3;
      mjtNum* tc = d->xfrc_applied + 6 * bc + 3;
      for (int a = 0; a < 3; ++a) {
        tc[a] += tau[a];
        tp[a] -= tau[a];
      }
    }
}

}  // namespace locotest::mj
