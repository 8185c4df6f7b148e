#include "locotest/actuation.h"

#include <algorithm>
#include <cmath>

#include "locotest/controller/walk_controller.h"

namespace locotest {
namespace {

// the PD of a joint towards a target rotation, per child-frame axis, in the joint convention (+tau on the parent)
Vec3 hold_torque(const BodyState& p, const BodyState& c, const Quat& target, const Vec3& kp, const Vec3& kd) {
  const Quat qr = p.orientation.conjugate() * c.orientation;
  Quat qe = qr.conjugate() * target;
  if (qe.w() < 0) qe.coeffs() *= -1;
  const Vec3 v(qe.x(), qe.y(), qe.z());
  const double s = v.norm();
  const Vec3 e = s < 1e-12 ? Vec3::Zero() : Vec3(2.0 * std::asin(std::min(s, 1.0)) * v / s);
  const Vec3 w_rel = rotate_inv(c.orientation, c.angular_velocity - p.angular_velocity);
  const Vec3 on_child = kp.cwiseProduct(e) - kd.cwiseProduct(w_rel);
  return -rotate(c.orientation, on_child);
}

}  // namespace

void PoseHold::set(const CharacterModel& m, double frequency, double damping_ratio, const std::vector<Quat>& targets,
                   double dt, bool engine) {
  kp.assign(m.joints.size(), Vec3::Zero());
  kd.assign(m.joints.size(), Vec3::Zero());
  for (size_t j = 0; j < m.joints.size(); ++j) {
    const Vec3 at = m.bodies[m.joints[j].parent].position + m.joints[j].anchor_parent;
    Mat3 inertia = Mat3::Zero();
    for (size_t b = 0; b < m.bodies.size(); ++b) {
      // is body b in the subtree hanging from joint j?
      int k = int(b);
      while (k >= 0 && k != m.joints[j].child) k = m.bodies[k].parent_joint < 0 ? -1 : m.joints[m.bodies[k].parent_joint].parent;
      if (k < 0) continue;
      const Vec3 r = m.bodies[b].position - at;
      inertia += Mat3(m.bodies[b].inertia.asDiagonal()) +
                 m.bodies[b].mass * (r.squaredNorm() * Mat3::Identity() - r * r.transpose());
    }
    kp[j] = inertia.diagonal() * frequency * frequency;
    kd[j] = 2.0 * damping_ratio * frequency * inertia.diagonal();
    // explicit damping is stable only while kd dt / I < 2 for the lightest body it acts on (an engine's
    // implicit drive has no such bound)
    if (!engine) {
      const Vec3 own = m.bodies[m.joints[j].child].inertia.cwiseMin(m.bodies[m.joints[j].parent].inertia);
      kd[j] = kd[j].cwiseMin(0.25 * own / dt);
    }
  }
  target = targets.empty() ? std::vector<Quat>(m.joints.size(), Quat::Identity()) : targets;
  engine_drive = engine;
  drives.assign(engine ? m.joints.size() : 0, JointDrive());
  for (size_t j = 0; j < drives.size(); ++j) {
    drives[j].active = true;
    drives[j].target = target[j];
    drives[j].kp = kp[j];
    drives[j].kd = kd[j];
  }
  active = true;
}

void PoseHold::add_torques(const CharacterModel& m, const std::vector<BodyState>& state, std::vector<Vec3>& tau) const {
  for (size_t j = 0; j < m.joints.size(); ++j) {
    const Joint& jt = m.joints[j];
    tau[j] += hold_torque(state[jt.parent], state[jt.child], target[j], kp[j], kd[j]);
  }
}

void Pushes::apply(Engine& e, int engine_id) {
  for (size_t k = 0; k < active.size();) {
    Push& p = active[k];
    e.add_body_wrench(engine_id, p.body, p.force, p.torque);
    if (--p.steps_left <= 0) {
      active[k] = active.back();
      active.pop_back();
    } else {
      ++k;
    }
  }
}

void TorqueCapture::start(long steps, size_t n_joints) {
  captured.clear();
  captured.reserve(size_t(steps) * n_joints);
  capturing = true;
}

void TorqueCapture::record(const std::vector<Vec3>& tau) {
  if (!capturing) return;
  if (captured.size() + tau.size() <= captured.capacity())
    captured.insert(captured.end(), tau.begin(), tau.end());
  else
    capturing = false;  // the reserved steps are done
}

void TorqueReplay::next(std::vector<Vec3>& out) {
  const size_t nj = out.size();
  if (pos + nj <= torques.size()) {
    std::copy(torques.begin() + long(pos), torques.begin() + long(pos + nj), out.begin());
    pos += nj;
  } else {
    std::fill(out.begin(), out.end(), Vec3::Zero());
  }
}

Actuation::Actuation() = default;
Actuation::~Actuation() = default;
Actuation::Actuation(Actuation&&) noexcept = default;
Actuation& Actuation::operator=(Actuation&&) noexcept = default;

}  // namespace locotest
