// What WalkController::compute() hands to an attached WalkControllerTrace, stage by stage, from the
// BehaviourController (its plan) and the PoseController (everything after). Each function copies values the
// stage computed (or members it left behind); none computes anything the controller uses.
#include "locotest/controller/behaviour_controller.h"
#include "locotest/controller/pose_controller.h"

namespace locotest {

void PoseController::trace_torques(const WalkControllerState& s, TorqueStage stage) {
  WalkControllerTrace& t = *trace_;
  switch (stage) {
    case TorqueStage::kBubbled:
      t.after_bubbling = tau_;
      break;
    case TorqueStage::kGravity:
      t.gravity_terms = gravity_;
      t.after_gravity = tau_;
      break;
    case TorqueStage::kBeforeVirtualForce:
      for (int j = 0; j < style_->n_joints; ++j) t.virtual_force_added[j] = Vec3::Zero();
      t.virtual_force_applied = has_contacts_;
      break;
    case TorqueStage::kAfterVirtualForce:
      t.after_virtual_force = tau_;
      t.root_feedforward = root_feedforward_;
      break;
    case TorqueStage::kFinal:
      t.final_torque = tau_;
      t.previous_applied = s.applied;
      t.has_previous_applied = s.has_applied;
      break;
    case TorqueStage::kApplied:
      t.applied = s.applied;
      break;
  }
}

void PoseController::trace_contacts(const WalkControllerState& s, int n_contacts) {
  WalkControllerTrace& t = *trace_;
  const int st = s.stance;
  t.n_contacts = n_contacts;
  t.stance_foot_force = foot_force_[st];
  t.swing_foot_force = foot_force_[1 - st];
  t.stance_heel = heel_[st];
  t.stance_toe = toe_[st];
  t.swing_heel = heel_[1 - st];
  t.swing_toe = toe_[1 - st];
  t.weight_ratio = weight_ratio_;
}

void BehaviourController::trace_plan(const WalkControllerState& s, const PoseController& pose,
                                     const Vec3& swing_start_before, bool swing_start_refreshed) {
  WalkControllerTrace& t = *trace_;
  const WalkRequests& rq = s.requests;
  t.swing_start_before = swing_start_before;
  t.swing_start = s.swing_start;
  t.swing_start_refreshed = swing_start_refreshed;
  for (int i = 0; i < 2; ++i) {
    t.swing_sagittal[i] = s.swing_sagittal[i];
    t.swing_coronal[i] = s.swing_coronal[i];
  }
  for (int i = 0; i < 3; ++i) t.swing_height[i] = s.swing_height[i];
  t.coronal_com_offset = s.coronal_com_offset;
  t.panic_height = pose.panic_height();
  t.unplanned_height = pose.unplanned_height();
  t.unplanned_probe = terrain_ ? unplanned_probe_ : Vec3::Zero();
  t.terrain_lean = terrain_lean_;
  t.slope_force = pose.slope_force();
  t.leg_plane_normal = PoseController::leg_plane_normal(s.leg_plane_angle);
  t.desired_heading = s.desired_heading;
  t.desired_sagittal_speed = s.desired_sagittal_speed;
  t.desired_coronal_speed = s.desired_coronal_speed;
  t.requested_step_width = rq.step_width;
  t.requested_step_duration = rq.cycle_duration;
  t.stance_hip_damping = style_->stance_hip_damping;
  t.stance_hip_max_velocity = style_->stance_hip_max_velocity;
  t.total_mass = style_->total_mass;
}

void PoseController::trace_targets(const WalkControllerState& s, double phase, bool swing_hip_has_trajectory) {
  WalkControllerTrace& t = *trace_;
  t.heading_frame = s.heading_frame;
  t.heading_angle = heading_angle(s.heading_frame);
  t.com = s.com;
  t.com_velocity = s.com_velocity;
  t.d = s.d;
  t.v = s.v;
  t.phase_used = phase;
  t.root_target = root_target_;
  t.root_strength = root_strength_;
  for (int j = 0; j < style_->n_joints; ++j) {
    t.target_before_ik[j] = q_target_[j];
    t.character_frame_before_ik[j] = character_frame_[j];
    t.strength[j] = s.strength[j];
  }
  // the original marks the swing hip as character-frame before its IK resets it (docs/controller.md#swing-leg-ik)
  if (swing_hip_has_trajectory) t.character_frame_before_ik[style_->hip[1 - s.stance]] = 1;
}

void PoseController::trace_swing_leg_ik(const WalkControllerState& s, double phase, const Vec3& now,
                                        const Vec3& future, const Vec3& target_in_pelvis,
                                        const Vec3& future_target_in_pelvis, const Vec3& hip_point_velocity,
                                        const Vec3& normal) {
  WalkControllerTrace& t = *trace_;
  const int sw = 1 - s.stance;
  const int hip = style_->hip[sw], knee = style_->knee[sw], ankle = style_->ankle[sw];
  t.swing_hip = hip;
  t.swing_knee = knee;
  t.target_now_world = now;
  t.target_future_world = future;
  const double sigma = s.stance == 0 ? 1.0 : -1.0;
  t.style_delta = Vec3(sigma * catmull_rom(style_->delta_coronal, phase), catmull_rom(style_->delta_height, phase),
                       catmull_rom(style_->delta_sagittal, phase));
  t.height_curve_value = catmull_rom(s.swing_height.data(), 3, phase);
  t.target_in_pelvis = target_in_pelvis;
  t.future_target_in_pelvis = future_target_in_pelvis;
  t.hip_point_velocity = hip_point_velocity;
  t.hip_anchor = style_->anchor_parent[hip];
  t.thigh_vector = style_->anchor_parent[knee] - style_->anchor_child[hip];
  t.shin_vector = style_->anchor_parent[ankle] - style_->anchor_child[knee];
  t.plane_normal = normal;
  t.q_hip = q_target_[hip];
  t.q_knee = q_target_[knee];
  t.omega_hip = omega_d_[hip];
  t.omega_knee = omega_d_[knee];
}

void PoseController::trace_pd(const WalkControllerState& s, const BodyState* bodies) {
  for (int j = 0; j < style_->n_joints; ++j) {
    const BodyState& p = bodies[style_->parent[j]];
    const BodyState& c = bodies[style_->child[j]];
    PdTrace& t = trace_->pd[j];
    t.character_frame = character_frame_[j];
    t.q_r = joints_.q_r(j);
    t.q_d = joints_.q_d(j);
    t.omega_r = character_frame_[j] ? rotate_inv(p.orientation, c.angular_velocity)
                                    : rotate_inv(p.orientation, c.angular_velocity - p.angular_velocity);
    t.omega_d = character_frame_[j] ? Vec3::Zero() : omega_d_[j];
    t.q_err = joints_.q_err(j);
    t.kp = style_->gains[j].kp;
    t.kd = style_->gains[j].kd;
    t.torque_limit = style_->gains[j].torque_limit;
    t.scale = style_->gains[j].scale;
    t.strength = s.strength[j];
    trace_->pd_torque[j] = tau_[j];
  }
}

void PoseController::trace_virtual_force(const WalkControllerState& s, const Vec3& f_world, const Vec3& f_character,
                                         const Vec3& ankle_position, const Vec3& f1, const Vec3& ankle_unfiltered,
                                         const int (&joints)[5], const Vec3 (&added)[5]) {
  WalkControllerTrace& t = *trace_;
  t.virtual_force_world = f_world;
  t.virtual_force_character = f_character;
  t.chain_mass = style_->chain_mass[s.stance];
  t.stance_ankle_position = ankle_position;
  t.f1 = f1;
  t.ankle_torque_unfiltered = ankle_unfiltered;
  t.ankle_torque_filtered = added[0];
  for (int i = 0; i < 5; ++i) t.virtual_force_added[joints[i]] += added[i];
}

void PoseController::trace_root_control(const WalkControllerState& s, const BodyState* bodies, double strength,
                                        const Quat& target, const Vec3& root_pd, const Vec3& root, const Vec3& makeup,
                                        const Vec3& stance_before_damping, const Vec3& damping,
                                        const Vec3 (&in_thigh)[2]) {
  WalkControllerTrace& t = *trace_;
  const int stance_hip = style_->hip[s.stance], swing_hip = style_->hip[1 - s.stance];
  t.stance_hip = stance_hip;
  t.swing_hip_joint = swing_hip;
  t.root_strength_used = strength;
  t.root_target_world = target;
  t.root_pd_torque = root_pd;
  t.root_torque = root;
  t.makeup_torque = makeup;
  t.stance_hip_before_damping = stance_before_damping;
  t.swing_hip_before_clamp = rotate(bodies[style_->child[swing_hip]].orientation, in_thigh[1]);
  t.stance_hip_damping_term = damping;
  t.stance_hip_before_clamp = rotate(bodies[style_->child[stance_hip]].orientation, in_thigh[0]);
  t.stance_hip_before_clamp_thigh = in_thigh[0];
  t.swing_hip_before_clamp_thigh = in_thigh[1];
  t.stance_hip_after_clamp = tau_[stance_hip];
  t.swing_hip_after_clamp = tau_[swing_hip];
}

}  // namespace locotest
