// A walking style compiled for one character model: the character's topology and mass tables as the
// controller needs them, and the style's gains and curves laid out flat for the step loop. Immutable once
// built, so every character that walks this style on this model shares one (World caches them); what
// changes from step to step lives in WalkController.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "locotest/controller/controller_spec.h"
#include "locotest/controller/trajectory.h"
#include "locotest/core/character_model.h"
#include "locotest/core/math.h"
#include "locotest/core/reduced_model.h"

namespace locotest {

struct CompiledStyle {
  /// Knots [first, first + n) of CompiledStyle::knots.
  struct KnotSpan {
    int first = 0, n = 0;
    bool empty() const { return n == 0; }
  };
  /// What the step loop reads of a trajectory component every step (WalkController keeps its last angle).
  struct Component {
    KnotSpan base, d_scale, v_scale;
    double constant = 0.0;  ///< with is_constant: the angle is the offset plus this
    ReverseOn reverse_on = ReverseOn::kNever;
    bool has_feedback = false;
    bool is_constant = false;  ///< no scale, no feedback, at most one knot
  };
  /// What it reads only when the angle changed or has feedback (same index as the component).
  struct ComponentRotation {
    Vec3 axis;
    LinearFeedback feedback;
  };
  struct Trajectory {
    int joint[2];  ///< per stance: joint index, or -1 for the root
    TargetFrame frame;
    KnotSpan strength;
    int first = 0, n = 0;  ///< components [first, first + n)
  };

  /// Checks that the style fits the model and compiles it.
  /// @throws std::invalid_argument when a joint of the style is missing in the character, a joint of the
  ///         character has no gains in the style, or a joint or body the controller needs is missing
  static std::shared_ptr<const CompiledStyle> compile(const CharacterModel& model, const ControllerSpec& spec);

  // character topology
  int n_bodies = 0, n_joints = 0, root = 0;
  std::vector<int> parent, child;
  std::vector<int> joint_above;  ///< per joint: the joint of its parent body, -1 when the parent is the root
  std::vector<Vec3> anchor_parent, anchor_child;
  std::vector<int> foot_side;  ///< per body: foot_of (0 left foot or its toes, 1 right, -1 other)
  int hip[2], knee[2], ankle[2], thigh[2], shin[2], foot[2];
  int pelvis_lowerback = -1, lowerback_torso = -1, lower_back = -1, torso = -1;
  std::vector<int> pelvis_joints;  ///< joints whose parent is the root

  /// the reduced-coordinate layout of the model (pd="stable", core/reduced_model.h)
  ReducedModelLayout reduced;

  // mass tables
  std::vector<double> mass;
  double total_mass = 0.0;
  double chain_mass[2] = {0.0, 0.0};  ///< stance shin, thigh, pelvis, lower back, torso (docs/controller.md#virtual-force)
  /// per stance, per joint: the mass its child adds to the gravity-compensation sums (none for the stance
  /// hip, knee and ankle), and the mass the joint carries, summed from the leaves up
  std::vector<double> below_weight[2], below_mass[2];

  // style
  std::string style_name;
  PdGains root_gains;
  std::vector<PdGains> gains;
  std::vector<Trajectory> trajectories;
  std::vector<Component> components;
  std::vector<ComponentRotation> rotations;  ///< per component
  std::vector<Knot> knots;
  int root_traj = -1, stance_knee_traj = -1;
  int pose_traj[4] = {-1, -1, -1, -1};  ///< root, pelvis_lowerback, lowerback_torso, torso_head
  std::vector<Knot> delta_sagittal, delta_coronal, delta_height;
  double stance_hip_damping = 0.0, stance_hip_max_velocity = 0.0;
  StyleDefaults defaults;
  double file_state_duration = 0.6;
};

}  // namespace locotest
