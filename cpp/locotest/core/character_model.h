// The engine-neutral description of an articulated character: bodies, shapes, joints, ground, start state.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "locotest/core/math.h"

namespace locotest {

enum class ShapeType { kCapsule, kBox, kSphere };

/// One collision shape in its body's frame (the body frame is the CM frame).
struct Shape {
  ShapeType type = ShapeType::kSphere;
  Vec3 p1 = Vec3::Zero(), p2 = Vec3::Zero();  ///< capsule segment end points
  Vec3 center = Vec3::Zero();                 ///< box and sphere centre; capsule: (p1 + p2) / 2
  Vec3 size = Vec3::Zero();                   ///< box full lengths along x, y, z
  double radius = 0.0;                        ///< capsule and sphere radius
};

struct Body {
  std::string name;
  double mass = 0.0;
  Vec3 inertia = Vec3::Zero();   ///< principal moments, diagonal in the body frame
  Vec3 position = Vec3::Zero();  ///< CM in the identity pose (every orientation identity), world frame
  double friction = 0.8;
  double restitution = 0.35;
  double soft_cfm = 1e-5;  ///< contact softness as the original's ODE world gives it
  double soft_erp = 0.2;
  std::vector<Shape> shapes;
  int parent_joint = -1;  ///< index of the joint whose child this body is; -1 for the root
};

enum class JointType { kBall, kHinge, kUniversal };

struct Range {
  double lo = 0.0, hi = 0.0;
};

/// A joint between a parent and a child body. Zero angles are the identity pose.
struct Joint {
  std::string name;
  JointType type = JointType::kHinge;
  int parent = -1, child = -1;
  Vec3 anchor_parent = Vec3::Zero();  ///< joint centre in the parent's body frame
  Vec3 anchor_child = Vec3::Zero();   ///< joint centre in the child's body frame

  // hinge: the child's rotation about +axis relative to the parent lies in `limit`
  Vec3 axis = Vec3::UnitX();
  Range limit;

  // universal: axis_a fixed in the parent, axis_b fixed in the child; limits on each angle
  Vec3 axis_a = Vec3::UnitZ(), axis_b = Vec3::UnitX();
  Range limit_a, limit_b;

  // ball: swing1 fixed in the parent, twist fixed in the child, swing2 = unit(swing1 x twist).
  // The limits are as the reference character specifies them (its Euler-motor convention);
  // ball_stops() turns them into the stops an engine enforces.
  Vec3 swing1 = Vec3::UnitX(), twist = Vec3::UnitZ(), swing2 = -Vec3::UnitY();
  Range limit_swing1, limit_swing2, limit_twist;
  double limit_cfm = 0.1;  ///< ball-joint stops are soft in the original (stop CFM)
  double limit_erp = 0.2;
};

/// Quirks of the original that change the motion; each adapter reproduces them where its engine can.
struct CharacterQuirks {
  /// docs/controller.md, Q2: the high stop of a ball joint's middle Euler axis is taken from swing1's high limit.
  bool ball_swing2_high_from_swing1 = true;
  /// docs/controller.md, Q1: the universal joint's reachable rotations are Q(b) * Q(a) (axis a fixed in the child).
  bool universal_axes_reversed = true;
};

/// The engine-facing stops of a ball joint, in the ODE Euler-motor convention of the original:
/// axis 0 = swing1 (parent), axis 2 = twist (child), axis 1 = twist x swing1.
struct BallStops {
  Range axis[3];
};
BallStops ball_stops(const Joint& j, const CharacterQuirks& quirks);

struct Ground {
  double friction = 2.5;
  double restitution = 0.35;
  double soft_cfm = 1e-5;
  double soft_erp = 0.2;
};

/// A reduced state: root pose and velocity, then each joint's relative rotation and angular velocity
/// (child in parent frame), indexed by joint index. A heading re-heads the root when applied.
struct ReducedState {
  Vec3 root_position = Vec3::Zero();
  Quat root_orientation = Quat::Identity();
  Vec3 root_velocity = Vec3::Zero();
  Vec3 root_angular_velocity = Vec3::Zero();
  std::vector<Quat> joint_rotation;          ///< q_p* q_c, per joint index
  std::vector<Vec3> joint_angular_velocity;  ///< R(q_p)^T (w_c - w_p), per joint index
  double heading = 0.0;
};

/// World state of one rigid body: CM position, orientation (body to world), velocities.
struct BodyState {
  Vec3 position = Vec3::Zero();
  Quat orientation = Quat::Identity();
  Vec3 velocity = Vec3::Zero();
  Vec3 angular_velocity = Vec3::Zero();
};

struct CharacterModel {
  std::string name;
  std::string source;  ///< the file it was loaded from
  /// text_fingerprint of the text it was parsed from; 0 when built in code (reset it after editing a parsed one)
  uint64_t fingerprint = 0;
  std::vector<Body> bodies;
  std::vector<Joint> joints;
  int root = 0;
  double height = 0.0;  ///< standing height used to normalise distances
  Ground ground;
  CharacterQuirks quirks;
  std::optional<ReducedState> start_state;  ///< the start state the reference gives, if any

  int body_index(const std::string& name) const;   ///< -1 if absent
  int joint_index(const std::string& name) const;  ///< -1 if absent
  double total_mass() const;
  /// Joint indices in breadth-first order from the root (children in declaration order).
  std::vector<int> breadth_first_joints() const;
  /// Body states of the identity pose with the root moved to root_position and turned by heading.
  std::vector<BodyState> identity_pose(const Vec3& root_position, double heading) const;
  /// Body states of a reduced state (the original's restore rule, re-heading included).
  std::vector<BodyState> pose_from_state(const ReducedState& s) const;
};

/// What a character file may hold (docs/character_format.md#limits): every figure is checked against these
/// on load, so that what one engine accepts every engine accepts, and none gets a number it cannot take.
struct CharacterLimits {
  /// ODE's Dantzig step grows with the cube of a character's constraint rows: a 64-body chain takes about 30 ms
  /// a step on a 2-core machine, 128 bodies 230 ms, 256 bodies 2.7 s (the study's characters have 16)
  static constexpr size_t kMaxBodies = 64;
  static constexpr size_t kMaxShapesPerBody = 16;
  static constexpr size_t kMaxNameBytes = 128;     ///< body and joint names
  static constexpr double kMaxCoordinate = 1000;  ///< m, any position, anchor or shape point
  static constexpr double kMinMass = 1e-3, kMaxMass = 1e5;        ///< kg
  static constexpr double kMinInertia = 1e-8, kMaxInertia = 1e5;  ///< kg m^2, each principal moment
  static constexpr double kMinSize = 1e-3, kMaxSize = 100;        ///< m, radii and box lengths
  static constexpr double kMinHeight = 0.01, kMaxHeight = 100;    ///< m
  static constexpr double kMaxFriction = 100;
  static constexpr double kMaxLimit = 1000;           ///< rad, either end of a joint range
  static constexpr double kMaxSpeed = 100;            ///< m/s, start-state velocities (World's max_speed)
  static constexpr double kMaxAngularSpeed = 1000;    ///< rad/s, start-state angular velocities
  static constexpr double kMaxHeading = 1000;         ///< rad
};

/// The bodies that are the feet, left then right.
inline constexpr const char* kFootBodies[2] = {"lFoot", "rFoot"};

/// The foot a body belongs to: 0 left, 1 right, -1 none. A foot is the body named lFoot or rFoot with every
/// body below it (the toes). This is the one definition of a foot: the controller's contact reading and step
/// transitions, the World's ground forces and fall test, and Python's World.foot_bodies all use it.
/// @throws std::out_of_range if body is not a body index of m
int foot_of(const CharacterModel& m, int body);
/// foot_of of every body, in body order.
std::vector<int> foot_sides(const CharacterModel& m);

/// The lowest world height (y) of a body's collision shapes in the given state.
double lowest_shape_point(const Body& body, const BodyState& state);

/// Loads and validates a character file.
/// @throws std::invalid_argument naming the file, the field and what was expected.
CharacterModel load_character(const std::string& path);
/// Parses a character from JSON text; `source` names it in error messages.
CharacterModel parse_character(const std::string& text, const std::string& source);

}  // namespace locotest
