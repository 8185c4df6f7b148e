// The character in reduced coordinates, engine-neutral: the joint-space mass matrix M and the bias forces C
// (Coriolis, centrifugal and gravity) of M qdd + C = Q, evaluated from the body states an engine reports.
// The stable PD of the controller solves its implicit step with them (docs/controller.md#pd-modes).
//
// Generalised velocities, in this order: the root's CM velocity (world frame, 3), the root's angular velocity
// (its own frame, 3), then per joint in breadth-first order: a ball joint's relative angular velocity in the
// child frame (3), a hinge's rate about its axis (1), a universal joint's two rates in its chain order (2: the
// first axis fixed in the parent, the second in the child). Body frames are CM frames, so each body's
// Jacobian maps them onto its CM velocity and angular velocity, both in the world frame.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "locotest/core/character_model.h"
#include "locotest/core/math.h"

namespace locotest {

/// What of the character the dynamics need, laid out once per model.
struct ReducedModelLayout {
  struct Dof {
    int joint = -1;           ///< -1: a root degree of freedom
    bool in_parent = false;   ///< the axis is fixed in the parent's frame (else in the child's)
    Vec3 axis = Vec3::Zero(); ///< in that body's frame
  };
  int n_bodies = 0, n_dofs = 0, root = 0;
  std::vector<Dof> dofs;
  std::vector<int> joint_first_dof, joint_n_dofs;  ///< per joint index
  std::vector<int> order;                          ///< joints, parents first
  std::vector<int> parent, child;                  ///< per joint
  std::vector<Vec3> anchor_parent, anchor_child;   ///< per joint
  std::vector<double> mass;                        ///< per body
  std::vector<Vec3> inertia;                       ///< per body, principal moments in its frame
  /// per body: the degrees of freedom that move it (root's first, then each joint's from the root down)
  std::vector<std::vector<int>> path;
  Vec3 gravity = Vec3(0.0, -9.8, 0.0);

  /// @throws std::invalid_argument if the model's joints do not form one tree from its root
  explicit ReducedModelLayout(const CharacterModel& m);
  ReducedModelLayout() = default;
};

/// The per-step evaluation: preallocated once, no allocation in update().
class ReducedDynamics {
 public:
  explicit ReducedDynamics(const ReducedModelLayout& layout);

  /// Jacobians, M and C at these body states (n_bodies, the model's body order).
  void update(const BodyState* bodies);

  const ReducedModelLayout& layout() const { return layout_; }
  int n_dofs() const { return layout_.n_dofs; }
  const Eigen::MatrixXd& mass_matrix() const { return M_; }
  /// C of M qdd + C = Q: gravity and the velocity-product terms, as a generalised force to subtract
  const Eigen::VectorXd& bias() const { return C_; }
  /// World axis of each degree of freedom at the last update (root linear dofs: the world axes).
  const Vec3& dof_axis(int k) const { return axis_[size_t(k)]; }
  /// Angular velocity Jacobian of body b, world frame (3 x n_dofs, zero off its path).
  Eigen::Matrix<double, 3, Eigen::Dynamic> angular_jacobian(int b) const;
  /// Linear (CM) velocity Jacobian of body b, world frame (3 x n_dofs).
  Eigen::Matrix<double, 3, Eigen::Dynamic> linear_jacobian(int b) const;
  /// Column k of body b's Jacobian (angular, linear), for k on b's path (path_column), world frame.
  const Vec3& jacobian_angular(int b, int i) const { return jw_[size_t(offset_[size_t(b)] + i)]; }
  const Vec3& jacobian_linear(int b, int i) const { return jv_[size_t(offset_[size_t(b)] + i)]; }
  /// Body b's angular acceleration when every qdd is zero (the velocity-product part), world frame.
  const Vec3& bias_angular_acceleration(int b) const { return alpha_[size_t(b)]; }
  /// Body b's CM acceleration when every qdd is zero, world frame.
  const Vec3& bias_linear_acceleration(int b) const { return accel_[size_t(b)]; }
  /// Degrees of freedom on body b's path (the columns of jacobian_angular / jacobian_linear, in order).
  const std::vector<int>& path(int b) const { return layout_.path[size_t(b)]; }
  /// Adds J_b^T (force, torque about the CM) to q: a wrench on body b as a generalised force.
  void add_body_wrench(int b, const Vec3& force, const Vec3& torque, Eigen::VectorXd& q) const;

 private:
  const ReducedModelLayout& layout_;
  std::vector<int> offset_;          // per body: where its path's columns start in jw_ / jv_
  std::vector<Vec3> jw_, jv_;        // path columns of every body
  std::vector<Vec3> axis_, point_;   // per dof: world axis and the point it turns about
  std::vector<Vec3> alpha_, accel_;  // per body: velocity-product accelerations
  std::vector<Vec3> scratch_w_, scratch_v_;
  Eigen::MatrixXd M_;
  Eigen::VectorXd C_;
};

}  // namespace locotest
