#include "locotest/recording.h"

#include <algorithm>
#include <thread>

#include "locotest/controller/walk_controller.h"
#include "locotest/core/joint_coordinates.h"

namespace locotest {

void Recording::reserve(size_t extra) {
  // grow geometrically, so many short runs do not reallocate every time
  size_t f = frames() + extra;
  if (f <= time.capacity()) return;
  f = std::max(f, 2 * time.capacity());
  // the buffers move: no snapshot reader may be copying from them meanwhile
  open.store(false);
  while (readers.load() > 0) std::this_thread::yield();
  time.reserve(f);
  com_world.reserve(f * n_bodies * 3);
  com_root.reserve(f * n_bodies * 3);
  orientation.reserve(f * n_bodies * 4);
  root_position.reserve(f * 3);
  root_orientation.reserve(f * 4);
  heading.reserve(f);
  stance.reserve(f);
  phase.reserve(f);
  cycle.reserve(f);
  grf.reserve(f * 6);
  grf_mean.reserve(f * 6);
  joint_angles.reserve(f * n_joints * 3);
  capacity_frames = f;
  open.store(true);
}

void foot_forces(const CharacterData& s, Vec3 out[2]) {
  out[0] = out[1] = Vec3::Zero();
  for (const Contact& ct : s.engine->contacts(s.engine_id)) {
    // toes count with their foot
    const int side = ct.body >= 0 ? s.foot_side[size_t(ct.body)] : -1;
    if (side >= 0) out[side] += ct.force;
  }
}

void add_step(Recording& r, const Vec3 f[2]) {
  r.grf_sum[0] += f[0];
  r.grf_sum[1] += f[1];
  ++r.grf_steps;
}

void sample(Recording& r, const CharacterData& s, const WalkController* controller, double time) {
  const BodyState& root = s.state[s.model.root];
  const Quat H = heading_of(root.orientation);
  r.time.push_back(time);
  for (const BodyState& b : s.state) {
    const Vec3 rel = rotate_inv(H, b.position - root.position);
    for (int k = 0; k < 3; ++k) {
      r.com_world.push_back(b.position[k]);
      r.com_root.push_back(rel[k]);
    }
    r.orientation.push_back(b.orientation.w());
    r.orientation.push_back(b.orientation.x());
    r.orientation.push_back(b.orientation.y());
    r.orientation.push_back(b.orientation.z());
  }
  for (int k = 0; k < 3; ++k) r.root_position.push_back(root.position[k]);
  r.root_orientation.push_back(root.orientation.w());
  r.root_orientation.push_back(root.orientation.x());
  r.root_orientation.push_back(root.orientation.y());
  r.root_orientation.push_back(root.orientation.z());
  r.heading.push_back(heading_angle(root.orientation));
  if (controller) {
    r.stance.push_back(controller->stance());
    r.phase.push_back(controller->phase());
    r.cycle.push_back(controller->cycle());
  } else {
    r.stance.push_back(-1);
    r.phase.push_back(0.0);
    r.cycle.push_back(0);
  }
  Vec3 f[2];
  foot_forces(s, f);
  for (int side = 0; side < 2; ++side)
    for (int k = 0; k < 3; ++k) r.grf.push_back(f[side][k]);
  // over one step the mean is that step's force, bit for bit (the sum starts from +0 and f is never -0)
  for (int side = 0; side < 2; ++side) {
    const Vec3 mean = r.grf_steps > 0 ? Vec3(r.grf_sum[side] / double(r.grf_steps)) : f[side];
    for (int k = 0; k < 3; ++k) r.grf_mean.push_back(mean[k]);
    r.grf_sum[side] = Vec3::Zero();
  }
  r.grf_steps = 0;
  for (size_t j = 0; j < s.model.joints.size(); ++j) {
    const Joint& jt = s.model.joints[j];
    const Vec3 a = joint_coordinates(s.model, int(j), s.state[jt.parent].orientation, s.state[jt.child].orientation);
    for (int k = 0; k < 3; ++k) r.joint_angles.push_back(a[k]);
  }
  r.next_time += 1.0 / r.hz;
  r.published.store(r.time.size(), std::memory_order_release);
}

}  // namespace locotest
