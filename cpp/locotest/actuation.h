// What drives one character's joints and bodies besides the engine: its controller, a PD hold, constant
// user torques, pushes, and the benchmark's torque capture and replay. Each source is a small type of its
// own; Actuation gathers them, and World::control applies them in a fixed order each step.
#pragma once

#include <memory>
#include <vector>

#include "locotest/core/character_model.h"
#include "locotest/core/math.h"
#include "locotest/engine/engine.h"

namespace locotest {

class WalkController;

/// A plain PD hold of every joint towards target rotations (tests, ragdoll experiments).
struct PoseHold {
  bool active = false;
  /// pd="engine": the hold goes through the engine's own implicit drive (Engine::set_joint_drives) instead of
  /// adding its torque; pd="explicit" (false) is the torque of add_torques.
  bool engine_drive = false;
  std::vector<Vec3> kp, kd;  ///< per joint, per child-frame axis
  std::vector<Quat> target;  ///< per joint, child in parent
  std::vector<JointDrive> drives;  ///< engine_drive: the drives handed to the engine, filled once by set()
  /// Gains that follow the inertia each joint carries (World::hold_pose documents the law); kd is capped for
  /// explicit stability unless the hold goes through the engine's drive.
  void set(const CharacterModel& m, double frequency, double damping_ratio, const std::vector<Quat>& targets,
           double dt, bool engine);
  /// Adds the hold's torque to each joint's (joint convention: +tau on the parent).
  void add_torques(const CharacterModel& m, const std::vector<BodyState>& state, std::vector<Vec3>& tau) const;
};

/// Constant user joint torques (world frame), added every step.
struct ExtraTorques {
  bool active = false;
  std::vector<Vec3> tau;  ///< per joint
  void add_to(std::vector<Vec3>& out) const {
    for (size_t j = 0; j < out.size(); ++j) out[j] += tau[j];
  }
};

/// A force and torque on one body for a number of steps.
struct Push {
  int body = 0;
  Vec3 force = Vec3::Zero();
  Vec3 torque = Vec3::Zero();
  long steps_left = 0;
};

/// The pushes under way; each applies once a step until its steps run out.
struct Pushes {
  std::vector<Push> active;
  Pushes() { active.reserve(8); }
  void apply(Engine& e, int engine_id);
};

/// Appends the joint torques applied each step into a buffer reserved up front (the benchmark's bare-engine
/// floor); stops when the reserved steps are full, so the stepping loop does not allocate.
struct TorqueCapture {
  std::vector<Vec3> captured;
  bool capturing = false;
  void start(long steps, size_t n_joints);
  void record(const std::vector<Vec3>& tau);
};

/// Applies recorded torques, one step of joints at a time, instead of computing them; zeros after the end.
struct TorqueReplay {
  std::vector<Vec3> torques;
  size_t pos = 0;
  bool active() const { return !torques.empty(); }
  void next(std::vector<Vec3>& out);
};

/// Every actuation source of one character.
struct Actuation {
  std::unique_ptr<WalkController> controller;
  PoseHold hold;
  ExtraTorques extra;
  Pushes pushes;
  TorqueCapture capture;
  TorqueReplay replay;
  Actuation();
  ~Actuation();
  Actuation(Actuation&&) noexcept;
  Actuation& operator=(Actuation&&) noexcept;
};

}  // namespace locotest
