// Every intermediate quantity of one WalkController::compute(), for golden tests and debugging.
// The controller fills it only when one is attached (set_trace); the vectors are sized on attach, so
// a traced compute() still does not allocate.
#pragma once

#include <vector>

#include "locotest/controller/trajectory.h"
#include "locotest/core/math.h"

namespace locotest {

/// One swing-foot location estimate of the behaviour layer (docs/controller.md#swing-foot-placement).
struct SwingEstimateTrace {
  Vec3 com_used = Vec3::Zero();
  double phase_used = 0.0;
  double ip_height = 0.0;
  Vec3 ip_step_raw = Vec3::Zero();
  Vec3 after_speed_adjust = Vec3::Zero();
  Vec3 after_coronal_width_adjust = Vec3::Zero();
  Vec3 after_clamp = Vec3::Zero();
  Vec3 initial_offset = Vec3::Zero();  ///< before its y is zeroed
  double blend_t = 0.0;
  double panic_level = 0.0;
  bool crossing_test_done = false;
  bool crossing_predicted = false;
  Vec3 via_point = Vec3::Zero();  ///< valid when crossing_predicted
  Vec3 result = Vec3::Zero();     ///< character frame, y = 0
};

/// The inputs of one PD evaluation exactly as formed (docs/controller.md#pd-law), in the joint's parent frame.
struct PdTrace {
  bool character_frame = false;
  Quat q_r = Quat::Identity();
  Quat q_d = Quat::Identity();
  Vec3 omega_r = Vec3::Zero();
  Vec3 omega_d = Vec3::Zero();
  Quat q_err = Quat::Identity();
  double kp = 0, kd = 0, torque_limit = 0, strength = 0;
  Vec3 scale = Vec3::Ones();
};

struct WalkControllerTrace {
  // contacts of the previous step, as the controller reads them (docs/controller.md#contacts)
  Vec3 stance_foot_force = Vec3::Zero(), swing_foot_force = Vec3::Zero();
  bool stance_heel = false, stance_toe = false, swing_heel = false, swing_toe = false;
  double weight_ratio = 0.0;
  int n_contacts = 0;

  // behaviour plan (docs/controller.md#behaviour-plan)
  Vec3 swing_start_before = Vec3::Zero(), swing_start = Vec3::Zero();
  bool swing_start_refreshed = false;
  SwingEstimateTrace estimate[2];
  Knot swing_sagittal[2], swing_coronal[2], swing_height[3];
  double coronal_com_offset = 0, panic_height = 0, unplanned_height = 0;
  // on terrain (docs/controller.md#terrain): where the unplanned-for height was read (the swing foot's centre of
  // mass 0.1 s ahead), the adaptations' sagittal lean and virtual-force term
  Vec3 unplanned_probe = Vec3::Zero();
  double terrain_lean = 0, slope_force = 0;
  Vec3 leg_plane_normal = Vec3::Zero();
  double desired_heading = 0, desired_sagittal_speed = 0, desired_coronal_speed = 0;
  double requested_step_width = 0, requested_step_duration = 0;
  double stance_hip_damping = 0, stance_hip_max_velocity = 0, total_mass = 0;

  // targets (docs/controller.md#targets)
  Quat heading_frame = Quat::Identity();
  double heading_angle = 0;
  Vec3 com = Vec3::Zero(), com_velocity = Vec3::Zero(), d = Vec3::Zero(), v = Vec3::Zero();
  double phase_used = 0;
  Quat root_target = Quat::Identity();
  double root_strength = 0;
  std::vector<Quat> target_before_ik;     ///< per joint
  std::vector<char> character_frame_before_ik;
  std::vector<double> strength;

  // swing-leg IK (docs/controller.md#swing-leg-ik)
  int swing_hip = -1, swing_knee = -1;
  Vec3 target_now_world = Vec3::Zero(), target_future_world = Vec3::Zero(), style_delta = Vec3::Zero();
  double height_curve_value = 0;
  Vec3 target_in_pelvis = Vec3::Zero(), future_target_in_pelvis = Vec3::Zero(), hip_point_velocity = Vec3::Zero();
  Vec3 hip_anchor = Vec3::Zero(), thigh_vector = Vec3::Zero(), shin_vector = Vec3::Zero(), plane_normal = Vec3::Zero();
  Quat q_hip = Quat::Identity(), q_knee = Quat::Identity();
  Vec3 omega_hip = Vec3::Zero(), omega_knee = Vec3::Zero();

  // PD and torque stages (docs/controller.md#one-step-in-order), per joint, world frame, joint convention
  std::vector<PdTrace> pd;
  std::vector<Vec3> pd_torque, after_bubbling, gravity_terms, after_gravity, virtual_force_added, after_virtual_force,
      final_torque, previous_applied, applied;
  bool has_previous_applied = false;

  // virtual force (docs/controller.md#virtual-force)
  bool virtual_force_applied = false;
  Vec3 virtual_force_world = Vec3::Zero(), virtual_force_character = Vec3::Zero();
  double chain_mass = 0;
  Vec3 stance_ankle_position = Vec3::Zero(), f1 = Vec3::Zero();
  Vec3 ankle_torque_unfiltered = Vec3::Zero(), ankle_torque_filtered = Vec3::Zero(), root_feedforward = Vec3::Zero();

  // root control (docs/controller.md#root-control)
  int stance_hip = -1, swing_hip_joint = -1;
  double root_strength_used = 0;
  Quat root_target_world = Quat::Identity();
  Vec3 root_pd_torque = Vec3::Zero(), root_torque = Vec3::Zero(), makeup_torque = Vec3::Zero();
  Vec3 stance_hip_before_damping = Vec3::Zero(), swing_hip_before_clamp = Vec3::Zero();
  Vec3 stance_hip_damping_term = Vec3::Zero(), stance_hip_before_clamp = Vec3::Zero();
  Vec3 stance_hip_before_clamp_thigh = Vec3::Zero(), swing_hip_before_clamp_thigh = Vec3::Zero();
  Vec3 stance_hip_after_clamp = Vec3::Zero(), swing_hip_after_clamp = Vec3::Zero();

  /// Sizes the per-joint vectors (called by WalkController::set_trace).
  void resize(int n_joints) {
    target_before_ik.assign(n_joints, Quat::Identity());
    character_frame_before_ik.assign(n_joints, 0);
    strength.assign(n_joints, 0.0);
    pd.assign(n_joints, PdTrace());
    for (auto* v : {&pd_torque, &after_bubbling, &gravity_terms, &after_gravity, &virtual_force_added,
                    &after_virtual_force, &final_torque, &previous_applied, &applied})
      v->assign(n_joints, Vec3::Zero());
  }
};

}  // namespace locotest
