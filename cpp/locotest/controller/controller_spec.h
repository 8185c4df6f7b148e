// A walking style as our controller files describe it (docs/controller_format.md): gains, target
// trajectories, swing-foot deltas and the style's default requests. Plain data, validated on load.
#pragma once

#include <map>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "locotest/controller/trajectory.h"
#include "locotest/core/math.h"

namespace locotest {

/// The format tag every controller file carries.
inline constexpr const char* kControllerFormat = "locotest-controller/1";

/// PD parameters of one joint (or of the root): torque limit per child-frame axis i is scale[i] * torque_limit.
struct PdGains {
  double kp = 0.0;            ///< N m / rad
  double kd = 0.0;            ///< N m s / rad
  double torque_limit = 0.0;  ///< N m
  Vec3 scale = Vec3::Ones();  ///< per-axis scale of the torque and of its limit, child frame
};

/// Linear balance feedback added to a component angle: cd * clamp(d.axis) + cv * clamp(v.axis).
struct LinearFeedback {
  Vec3 projection_axis = Vec3::UnitZ();  ///< character frame
  double cd = 0.0, cv = 0.0;
  double d_min = -1000.0, d_max = 1000.0;
  double v_min = -1000.0, v_max = 1000.0;
};

/// Which stance negates a component (the style files' reverse-on-stance flag).
enum class ReverseOn { kNever, kLeft, kRight };

/// One rotation of a trajectory: angle(phase, d, v) about a fixed unit axis.
struct TrajectoryComponent {
  Vec3 axis = Vec3::UnitX();
  ReverseOn reverse_on = ReverseOn::kNever;
  std::vector<Knot> base;     ///< (phase, angle) knots, Catmull-Rom; empty: only the run-time offset
  std::vector<Knot> d_scale;  ///< (d sagittal, factor) knots, linear; empty: factor 1
  std::vector<Knot> v_scale;  ///< (v sagittal, factor) knots, linear; empty: factor 1
  std::optional<LinearFeedback> feedback;
};

enum class TargetFrame { kParent, kCharacter };

/// The target of one joint (or of the root) over a step.
struct JointTrajectory {
  /// "root", a literal joint name, or STANCE_<X> / SWING_<X> (resolved to l<X> / r<X> by the stance)
  std::string joint;
  TargetFrame frame = TargetFrame::kParent;
  std::vector<Knot> strength;  ///< (phase, factor) knots, Catmull-Rom; empty: 1
  std::vector<TrajectoryComponent> components;  ///< q = Q_n ... Q_2 Q_1
};

/// The behaviour-layer requests a style starts with (docs/controller.md#behaviour-plan; docs/controller_format.md).
struct StyleDefaults {
  double speed = 0.0;           ///< desired sagittal speed, m/s
  double sideways_speed = 0.0;  ///< desired coronal speed, m/s
  double cycle_duration = 0.6;  ///< duration of one step (one stance), s
  double step_width = 0.1;      ///< coronal step width, m
  double heading = 0.0;         ///< rad about +y
  double step_height = 0.0;     ///< added to the swing height curve's middle knot, m
};

struct ControllerSpec {
  std::string source;  ///< the file it was loaded from (error messages)
  /// text_fingerprint of the text it was parsed from; 0 when built in code (reset it after editing a parsed one)
  uint64_t fingerprint = 0;
  std::string name;
  std::string description;
  std::string origin;  ///< where the figures come from (provenance, free text)
  StyleDefaults defaults;
  double state_duration = 0.6;           ///< the style's own step duration; the request replaces it at a stance change
  double stance_hip_damping = 25.0;      ///< D of docs/controller.md#stance-hip-damping; 0: off
  double stance_hip_max_velocity = 4.0;  ///< W of docs/controller.md#stance-hip-damping, rad/s
  PdGains root_gains;
  std::map<std::string, PdGains> joint_gains;  ///< one entry per joint of the character
  std::vector<JointTrajectory> trajectories;
  std::vector<Knot> swing_delta_sagittal;  ///< world-axis offsets of the swing-ankle target over the phase
  std::vector<Knot> swing_delta_coronal;   ///< mirrored in right stance
  std::vector<Knot> swing_delta_height;
};

/// What a controller file may hold (docs/controller_format.md#limits), checked on load.
struct ControllerLimits {
  static constexpr size_t kMaxGains = 64;           ///< the root and one per joint of the largest character
  static constexpr size_t kMaxTrajectories = 64;
  static constexpr size_t kMaxComponents = 8;       ///< rotations of one trajectory
  static constexpr size_t kMaxKnots = 1024;         ///< of any one curve
  static constexpr double kMaxGain = 1e6;           ///< kp (N m/rad), kd (N m s/rad)
  static constexpr double kMaxTorque = 1e5;         ///< N m, a torque limit
  static constexpr double kMaxScale = 100;          ///< a per-axis torque scale
  static constexpr double kMaxKnotValue = 1000;     ///< t and value of any knot; also feedback gains and limits
  static constexpr double kMaxSpeed = 100;          ///< m/s, the default speeds
  static constexpr double kMinDuration = 0.01, kMaxDuration = 100;  ///< s, step durations
  static constexpr double kMaxStepWidth = 10;       ///< m
  static constexpr double kMaxStepHeight = 10;      ///< m
  static constexpr double kMaxHeading = 1000;       ///< rad
  static constexpr double kMaxDamping = 1e4;        ///< stance-hip damping
  static constexpr double kMaxAngularSpeed = 1000;  ///< rad/s, the stance hip's max_velocity
};

/// The joint a trajectory name stands for in one stance (0 left, 1 right): STANCE_<X> -> l<X> / r<X>,
/// SWING_<X> -> r<X> / l<X>; any other name (and "root") is returned unchanged.
std::string resolve_joint_name(const std::string& name, int stance);

/// Loads and validates a controller file.
/// @throws std::invalid_argument "<file>: <field path>: expected ..., got ..." on any malformed,
///         unknown or inconsistent field, and when the file cannot be read
ControllerSpec load_controller(const std::string& path);

/// Parses controller JSON text; `source` names it in error messages.
/// @throws std::invalid_argument as load_controller
ControllerSpec parse_controller(const std::string& json_text, const std::string& source);

}  // namespace locotest
