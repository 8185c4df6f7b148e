// PoseController's pd="stable" and pd="engine" (docs/controller.md#pd-modes).
//
// Stable PD (Tan, Liu & Turk 2011): every joint's PD torque and the root's PD (which root control realises
// through the hips) are evaluated at the next state, tau = -kp (q + dt qd - q_d) - kd (qd + dt qdd - qd_d), with
// qdd from the character's equations of motion over one step. Here the equations include everything the
// controller applies, through the same bubbling and root control the torques go through, and the ground forces
// of the last step:
//   (M + dt B Phi(D G)) qdd = -C + Q_contacts + B A0
// with M and C the reduced model's (core/reduced_model.h), A0 the torques of the whole pipeline with each PD at
// its predicted position error (the explicit part), D G the PD's damping as a torque per unit qdd, Phi the linear
// part of bubbling and root control, and B the generalised force of applied joint torques. The solve neglects the
// clamps; the torques after it go through the pipeline again with their clamps, as the original's do.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include "locotest/controller/control_math.h"
#include "locotest/controller/pose_controller.h"
#include "locotest/controller/stable_pd_work.h"

namespace locotest {
namespace {

Quat yaw_quat_of(double a) { return axis_angle(a, Vec3::UnitY()); }

}  // namespace


PoseController::~PoseController() = default;
PoseController::PoseController(PoseController&&) noexcept = default;
PoseController& PoseController::operator=(PoseController&&) noexcept = default;

void PoseController::set_pd_mode(PdMode mode, double dt) {
  if (!(dt > 0) || !std::isfinite(dt))
    throw std::invalid_argument("the PD mode's time step must be positive and finite");
  pd_mode_ = mode;
  pd_dt_ = dt;
  stable_.reset();
  drives_.clear();
  own_pd_.clear();
  if (mode == PdMode::kStable) stable_ = std::make_unique<StablePdWork>(*style_);
  if (mode == PdMode::kEngine) {
    drives_.assign(size_t(style_->n_joints), JointDrive());
    own_pd_.assign(size_t(style_->n_joints), Vec3::Zero());
  }
}

void PoseController::compute_stable(WalkControllerState& s, const BodyState* bodies, const Contact* contacts,
                                    int n_contacts, Vec3* torques_out) {
  read_contacts(s, bodies, contacts, n_contacts);
  evaluate_targets(s);
  swing_leg_ik(s, bodies);
  // the explicit law once: gravity compensation reads the joints' orientations from its inputs, and a trace
  // gets the law's stage as the explicit mode has it
  pd_torques(s, bodies);
  stable_predict(s, bodies);
  // the explicit part: the pipeline with each PD at its predicted position error
  StablePdWork& w = *stable_;
  for (int j = 0; j < style_->n_joints; ++j) {
    const Vec3 t = w.t0[size_t(j)].cwiseMax(-w.limit[size_t(j)]).cwiseMin(w.limit[size_t(j)]);
    tau_[j] = rotate(bodies[style_->child[j]].orientation, t);
  }
  Vec3 root_pd = rotate(bodies[style_->root].orientation, w.root_t0.cwiseMax(-w.root_limit).cwiseMin(w.root_limit));
  bubble_torques(s);
  gravity_compensation(s, bodies);
  root_feedforward_ = Vec3::Zero();
  if (has_contacts_) virtual_force(s, bodies);
  root_control(s, bodies, &root_pd);
  stable_solve(s, bodies, contacts, n_contacts);
  // the pipeline again, with the PD torques at the next state
  stable_torques(s, bodies, &root_pd);
  bubble_torques(s);
  gravity_compensation(s, bodies);
  if (trace_) trace_torques(s, TorqueStage::kBeforeVirtualForce);
  root_feedforward_ = Vec3::Zero();
  if (has_contacts_) virtual_force(s, bodies);
  if (trace_) trace_torques(s, TorqueStage::kAfterVirtualForce);
  root_control(s, bodies, &root_pd);
  if (trace_) trace_torques(s, TorqueStage::kFinal);
  rate_limit(s, torques_out);
}

// per joint and for the root: the PD torque at the predicted position q + dt qd (child frame, joint convention)
// and its damping, both scaled by the axis scale and strength as the law scales them
void PoseController::stable_predict(const WalkControllerState& s, const BodyState* bodies) {
  StablePdWork& w = *stable_;
  const double dt = pd_dt_;
  const int st = s.stance;
  const int swing_hip = style_->hip[1 - st], swing_knee = style_->knee[1 - st];
  const Quat& h = s.heading_frame;
  for (int j = 0; j < style_->n_joints; ++j) {
    const BodyState& p = bodies[style_->parent[j]];
    const BodyState& c = bodies[style_->child[j]];
    const Quat q_r = p.orientation.conjugate() * c.orientation;
    const bool absolute = character_frame_[j] != 0;
    const Quat q_d = absolute ? Quat(p.orientation.conjugate() * h * q_target_[j]) : q_target_[j];
    const Vec3 omega = rotate_inv(c.orientation, absolute ? c.angular_velocity : Vec3(c.angular_velocity - p.angular_velocity));
    Vec3 omega_d = Vec3::Zero();
    if (!absolute && (j == swing_hip || j == swing_knee)) omega_d = rotate_inv(q_r, omega_d_[j]);
    const Vec3 e = pd_error_vector(q_r.conjugate() * q_d);
    const PdGains& g = style_->gains[j];
    const Vec3 k = g.scale * s.strength[j];
    w.t0[size_t(j)] = k.cwiseProduct(g.kd * (omega - omega_d) + dt * g.kp * omega - g.kp * e);
    w.damping[size_t(j)] = g.kd * k;
    w.limit[size_t(j)] = g.scale * g.torque_limit;
    w.absolute[size_t(j)] = absolute;
  }
  const BodyState& pelvis = bodies[style_->root];
  const Quat target = desired_heading_q_.get(s.desired_heading, yaw_quat_of) * root_target_;
  const Vec3 omega = rotate_inv(pelvis.orientation, pelvis.angular_velocity);
  const Vec3 e = pd_error_vector(pelvis.orientation.conjugate() * target);
  const PdGains& g = style_->root_gains;
  w.root_t0 = g.scale.cwiseProduct(g.kd * omega + dt * g.kp * omega - g.kp * e);
  w.root_damping = g.kd * g.scale;
  w.root_limit = g.scale * g.torque_limit;
}

// qdd of the step from the equations of motion with the PD's damping implicit
void PoseController::stable_solve(const WalkControllerState& s, const BodyState* bodies, const Contact* contacts,
                                  int n_contacts) {
  StablePdWork& w = *stable_;
  ReducedDynamics& dyn = w.dyn;
  const ReducedModelLayout& L = w.layout;
  const double dt = pd_dt_;
  dyn.update(bodies);
  // rhs = -C + Q_contacts + B A0; B: a joint torque tau (+ on the parent, - on the child) is -axis . tau on
  // each of the joint's degrees of freedom
  w.rhs = -dyn.bias();
  // the ground forces of the last step stand in for this step's (docs/controller.md#pd-modes)
  for (int i = 0; i < n_contacts; ++i) {
    const Contact& c = contacts[i];
    if (c.body < 0 || c.body >= style_->n_bodies) continue;
    dyn.add_body_wrench(c.body, c.force, (c.point - bodies[c.body].position).cross(c.force), w.rhs);
  }
  auto add_joint_torques = [&](const Vec3* tau, double scale, Eigen::Ref<Eigen::VectorXd> q) {
    for (int j = 0; j < style_->n_joints; ++j) {
      const int first = L.joint_first_dof[size_t(j)];
      for (int k = first; k < first + L.joint_n_dofs[size_t(j)]; ++k) q[k] -= scale * dyn.dof_axis(k).dot(tau[j]);
    }
  };
  add_joint_torques(tau_.data(), 1.0, w.rhs);

  // K = M + dt (-B) Phi(D G), a column per degree of freedom
  const int st = s.stance;
  const int stance_hip = style_->hip[st], swing_hip = style_->hip[1 - st];
  const int stance_knee = style_->knee[st];
  double strength = clampd(root_strength_, 0.0, 1.0);
  if (weight_ratio_ < 0) strength = 0.0;
  const double r = weight_ratio_;
  w.K = dyn.mass_matrix();
  const int root = style_->root;
  for (int i = 0; i < w.n; ++i) {
    const ReducedModelLayout::Dof& d = L.dofs[size_t(i)];
    bool any = false;
    for (int j = 0; j < style_->n_joints; ++j) {
      const BodyState& c = bodies[style_->child[j]];
      Vec3 axis = Vec3::Zero();
      if (w.absolute[size_t(j)]) {
        // the child's angular velocity, through every degree of freedom on its path
        const std::vector<int>& path = L.path[size_t(style_->child[j])];
        for (size_t k = 0; k < path.size(); ++k)
          if (path[k] == i) axis = dyn.jacobian_angular(style_->child[j], int(k));
      } else if (d.joint == j) {
        axis = dyn.dof_axis(i);
      }
      if (axis.isZero(0.0)) {
        w.column[size_t(j)] = Vec3::Zero();
        continue;
      }
      any = true;
      w.column[size_t(j)] = rotate(c.orientation, w.damping[size_t(j)].cwiseProduct(rotate_inv(c.orientation, axis)));
    }
    Vec3 root_column = Vec3::Zero();
    if (i >= 3 && i < 6) {
      const Quat& q = bodies[root].orientation;
      root_column = rotate(q, w.root_damping.cwiseProduct(rotate_inv(q, dyn.dof_axis(i))));
      any = true;
    }
    if (!any) continue;
    // Phi: bubbling (not through the stance hip and knee), then root control's make-up on the hips
    for (int j = style_->n_joints - 1; j >= 0; --j) {
      if (j == stance_hip || j == stance_knee || style_->joint_above[j] < 0) continue;
      w.column[size_t(style_->joint_above[j])] += w.column[size_t(j)];
    }
    Vec3 attached = Vec3::Zero();
    for (int j : style_->pelvis_joints) attached += w.column[size_t(j)];
    const Vec3 makeup = -attached - root_column;
    w.column[size_t(stance_hip)] += r * strength * makeup;
    w.column[size_t(swing_hip)] += (1 - r) * strength * makeup;
    add_joint_torques(w.column.data(), -dt, w.K.col(i));
  }
  w.lu.compute(w.K);
  w.qdd = w.lu.solve(w.rhs);
}

// each joint's PD at the next state, clamped as the law clamps it, into tau_; the root's into root_pd
void PoseController::stable_torques(const WalkControllerState& s, const BodyState* bodies, Vec3* root_pd) {
  (void)s;
  StablePdWork& w = *stable_;
  const ReducedModelLayout& L = w.layout;
  const ReducedDynamics& dyn = w.dyn;
  const double dt = pd_dt_;
  for (int j = 0; j < style_->n_joints; ++j) {
    const int ci = style_->child[j];
    const BodyState& c = bodies[ci];
    Vec3 alpha = Vec3::Zero();  // world: the damped angular velocity's rate of change
    if (w.absolute[size_t(j)]) {
      const std::vector<int>& path = L.path[size_t(ci)];
      for (size_t k = 0; k < path.size(); ++k) alpha += dyn.jacobian_angular(ci, int(k)) * w.qdd[path[k]];
      alpha += dyn.bias_angular_acceleration(ci);
    } else {
      const int first = L.joint_first_dof[size_t(j)];
      for (int k = first; k < first + L.joint_n_dofs[size_t(j)]; ++k) alpha += dyn.dof_axis(k) * w.qdd[k];
    }
    const Vec3 t = w.t0[size_t(j)] + dt * w.damping[size_t(j)].cwiseProduct(rotate_inv(c.orientation, alpha));
    tau_[j] = rotate(c.orientation, t.cwiseMax(-w.limit[size_t(j)]).cwiseMin(w.limit[size_t(j)]));
  }
  const Vec3 alpha_root(w.qdd[3], w.qdd[4], w.qdd[5]);  // the root's angular dofs are its own frame's
  const Vec3 t = w.root_t0 + dt * w.root_damping.cwiseProduct(alpha_root);
  *root_pd = rotate(bodies[style_->root].orientation, t.cwiseMax(-w.root_limit).cwiseMin(w.root_limit));
}

// pd="engine": each joint's PD goes to the engine's drive (target, velocity, gains as the law scales them); the
// torques keep everything else (bubbled torques, gravity compensation, virtual force, root control)
void PoseController::engine_drives(const WalkControllerState& s, const BodyState* bodies, Vec3* torques_out) {
  const int st = s.stance;
  const int swing_hip = style_->hip[1 - st], swing_knee = style_->knee[1 - st];
  const Quat& h = s.heading_frame;
  for (int j = 0; j < style_->n_joints; ++j) {
    const BodyState& p = bodies[style_->parent[j]];
    const BodyState& c = bodies[style_->child[j]];
    const bool absolute = character_frame_[j] != 0;
    JointDrive& d = drives_[size_t(j)];
    const PdGains& g = style_->gains[j];
    const Vec3 k = g.scale * s.strength[j];
    d.active = true;
    d.target = absolute ? Quat(p.orientation.conjugate() * h * q_target_[j]) : q_target_[j];
    d.target_velocity = Vec3::Zero();
    if (!absolute && (j == swing_hip || j == swing_knee)) {
      const Quat q_r = p.orientation.conjugate() * c.orientation;
      d.target_velocity = rotate_inv(q_r, omega_d_[j]);
    }
    if (absolute) {
      // a character-frame target damps the child's absolute velocity; a joint drive damps the relative one,
      // so the target velocity is minus the parent's
      d.target_velocity = -rotate_inv(c.orientation, p.angular_velocity);
    }
    d.kp = g.kp * k;
    d.kd = g.kd * k;
    d.torque_limit = g.scale * g.torque_limit;
    // the joint's own PD as the explicit law gives it (clamped), which the drive replaces
    own_pd_[size_t(j)] = joints_.pd_torque(j);
    torques_out[j] -= own_pd_[size_t(j)];
  }
}

}  // namespace locotest
