#include "locotest/core/reduced_model.h"

#include <stdexcept>
#include <string>

#include "locotest/core/soft_stops.h"

namespace locotest {

ReducedModelLayout::ReducedModelLayout(const CharacterModel& m) {
  n_bodies = int(m.bodies.size());
  root = m.root;
  const size_t nj = m.joints.size();
  order = m.breadth_first_joints();
  if (order.size() != nj)
    throw std::invalid_argument("reduced model of '" + m.name + "': its joints do not form one tree from the root");
  joint_first_dof.assign(nj, -1);
  joint_n_dofs.assign(nj, 0);
  parent.resize(nj), child.resize(nj), anchor_parent.resize(nj), anchor_child.resize(nj);
  for (int k = 0; k < 6; ++k) {
    Dof d;
    d.axis = Vec3::Unit(k % 3);
    dofs.push_back(d);
  }
  for (int j : order) {
    const Joint& jt = m.joints[size_t(j)];
    parent[size_t(j)] = jt.parent, child[size_t(j)] = jt.child;
    anchor_parent[size_t(j)] = jt.anchor_parent, anchor_child[size_t(j)] = jt.anchor_child;
    joint_first_dof[size_t(j)] = int(dofs.size());
    if (jt.type == JointType::kBall) {
      for (int a = 0; a < 3; ++a) dofs.push_back(Dof{j, false, Vec3::Unit(a)});
    } else {
      int n = 0, coord[3];
      Vec3 axes[3];
      hinge_chain_layout(jt, m.quirks, &n, axes, coord);
      // a chain of hinges: the first turns in the parent's frame, the last with the child
      for (int a = 0; a < n; ++a) dofs.push_back(Dof{j, n > 1 && a == 0, axes[a]});
    }
    joint_n_dofs[size_t(j)] = int(dofs.size()) - joint_first_dof[size_t(j)];
  }
  n_dofs = int(dofs.size());
  mass.resize(size_t(n_bodies)), inertia.resize(size_t(n_bodies));
  for (int b = 0; b < n_bodies; ++b) mass[size_t(b)] = m.bodies[size_t(b)].mass, inertia[size_t(b)] = m.bodies[size_t(b)].inertia;
  path.assign(size_t(n_bodies), {});
  path[size_t(root)] = {0, 1, 2, 3, 4, 5};
  for (int j : order) {
    std::vector<int> p = path[size_t(parent[size_t(j)])];
    for (int k = 0; k < joint_n_dofs[size_t(j)]; ++k) p.push_back(joint_first_dof[size_t(j)] + k);
    path[size_t(child[size_t(j)])] = p;
  }
}

ReducedDynamics::ReducedDynamics(const ReducedModelLayout& layout) : layout_(layout) {
  int total = 0;
  for (int b = 0; b < layout.n_bodies; ++b) {
    offset_.push_back(total);
    total += int(layout.path[size_t(b)].size());
  }
  jw_.assign(size_t(total), Vec3::Zero());
  jv_.assign(size_t(total), Vec3::Zero());
  axis_.assign(size_t(layout.n_dofs), Vec3::Zero());
  point_.assign(size_t(layout.n_dofs), Vec3::Zero());
  alpha_.assign(size_t(layout.n_bodies), Vec3::Zero());
  accel_.assign(size_t(layout.n_bodies), Vec3::Zero());
  scratch_w_.assign(size_t(layout.n_dofs), Vec3::Zero());
  scratch_v_.assign(size_t(layout.n_dofs), Vec3::Zero());
  M_.setZero(layout.n_dofs, layout.n_dofs);
  C_.setZero(layout.n_dofs);
}

namespace {

Mat3 world_inertia(const Quat& q, const Vec3& principal) {
  const Mat3 R = q.toRotationMatrix();
  return R * principal.asDiagonal() * R.transpose();
}

}  // namespace

void ReducedDynamics::update(const BodyState* bodies) {
  const ReducedModelLayout& L = layout_;
  const BodyState& rs = bodies[L.root];
  for (int k = 0; k < 3; ++k) axis_[size_t(k)] = Vec3::Unit(k);
  for (int k = 3; k < 6; ++k) {
    axis_[size_t(k)] = rotate(rs.orientation, Vec3::Unit(k - 3));
    point_[size_t(k)] = rs.position;
  }
  for (int j : L.order) {
    const BodyState& p = bodies[L.parent[size_t(j)]];
    const BodyState& c = bodies[L.child[size_t(j)]];
    const Vec3 at = c.position + rotate(c.orientation, L.anchor_child[size_t(j)]);
    for (int k = L.joint_first_dof[size_t(j)], e = k + L.joint_n_dofs[size_t(j)]; k < e; ++k) {
      const ReducedModelLayout::Dof& d = L.dofs[size_t(k)];
      axis_[size_t(k)] = rotate(d.in_parent ? p.orientation : c.orientation, d.axis);
      point_[size_t(k)] = at;
    }
  }

  // Jacobian columns along each body's path, and M = sum_b m Jv^T Jv + Jw^T I Jw
  M_.setZero();
  for (int b = 0; b < L.n_bodies; ++b) {
    const std::vector<int>& path = L.path[size_t(b)];
    const BodyState& s = bodies[b];
    const Mat3 I = world_inertia(s.orientation, L.inertia[size_t(b)]);
    const double m = L.mass[size_t(b)];
    Vec3* jw = jw_.data() + offset_[size_t(b)];
    Vec3* jv = jv_.data() + offset_[size_t(b)];
    const int n = int(path.size());
    for (int i = 0; i < n; ++i) {
      const int k = path[size_t(i)];
      if (k < 3) {
        jw[i] = Vec3::Zero();
        jv[i] = axis_[size_t(k)];
      } else {
        jw[i] = axis_[size_t(k)];
        jv[i] = axis_[size_t(k)].cross(s.position - point_[size_t(k)]);
      }
      scratch_w_[size_t(i)] = I * jw[i];
      scratch_v_[size_t(i)] = m * jv[i];
    }
    for (int i = 0; i < n; ++i) {
      const int ki = path[size_t(i)];
      for (int l = 0; l <= i; ++l) {
        const int kl = path[size_t(l)];
        M_(ki, kl) += jv[i].dot(scratch_v_[size_t(l)]) + jw[i].dot(scratch_w_[size_t(l)]);
      }
    }
  }
  for (int i = 0; i < L.n_dofs; ++i)
    for (int l = 0; l < i; ++l) M_(l, i) = M_(i, l);

  // velocity-product accelerations, parents first: the body accelerations when every qdd is zero
  alpha_[size_t(L.root)] = Vec3::Zero();
  accel_[size_t(L.root)] = Vec3::Zero();
  for (int j : L.order) {
    const int pi = L.parent[size_t(j)], ci = L.child[size_t(j)];
    const BodyState& p = bodies[pi];
    const BodyState& c = bodies[ci];
    const Vec3 w_rel = c.angular_velocity - p.angular_velocity;
    const int first = L.joint_first_dof[size_t(j)], n = L.joint_n_dofs[size_t(j)];
    // the joint's rates: least squares of w_rel on its world axes (exact for orthonormal ball axes)
    Vec3 rate = Vec3::Zero();
    if (n == 3) {
      for (int a = 0; a < 3; ++a) rate[a] = axis_[size_t(first + a)].dot(w_rel);
    } else if (n == 1) {
      rate[0] = axis_[size_t(first)].dot(w_rel);
    } else {
      const Vec3 &a0 = axis_[size_t(first)], &a1 = axis_[size_t(first + 1)];
      const double g00 = a0.dot(a0), g01 = a0.dot(a1), g11 = a1.dot(a1);
      const double det = g00 * g11 - g01 * g01;
      const double b0 = a0.dot(w_rel), b1 = a1.dot(w_rel);
      if (std::abs(det) > 1e-12) rate[0] = (g11 * b0 - g01 * b1) / det, rate[1] = (g00 * b1 - g01 * b0) / det;
    }
    Vec3 alpha = alpha_[size_t(pi)];
    for (int a = 0; a < n; ++a) {
      const ReducedModelLayout::Dof& d = L.dofs[size_t(first + a)];
      const Vec3& w_frame = d.in_parent ? p.angular_velocity : c.angular_velocity;
      alpha += w_frame.cross(axis_[size_t(first + a)]) * rate[a];
    }
    alpha_[size_t(ci)] = alpha;
    const Vec3 at = point_[size_t(first)];
    const Vec3 rp = at - p.position, rc = c.position - at;
    const Vec3& wp = p.angular_velocity;
    const Vec3& wc = c.angular_velocity;
    accel_[size_t(ci)] = accel_[size_t(pi)] + alpha_[size_t(pi)].cross(rp) + wp.cross(wp.cross(rp)) + alpha.cross(rc) +
                         wc.cross(wc.cross(rc));
  }

  // C = sum_b J_b^T (m (a_b - g), I alpha_b + w x I w)
  C_.setZero();
  for (int b = 0; b < L.n_bodies; ++b) {
    const BodyState& s = bodies[b];
    const Mat3 I = world_inertia(s.orientation, L.inertia[size_t(b)]);
    const Vec3 f = L.mass[size_t(b)] * (accel_[size_t(b)] - L.gravity);
    const Vec3 t = I * alpha_[size_t(b)] + s.angular_velocity.cross(I * s.angular_velocity);
    add_body_wrench(b, f, t, C_);
  }
}

void ReducedDynamics::add_body_wrench(int b, const Vec3& force, const Vec3& torque, Eigen::VectorXd& q) const {
  const std::vector<int>& path = layout_.path[size_t(b)];
  const Vec3* jw = jw_.data() + offset_[size_t(b)];
  const Vec3* jv = jv_.data() + offset_[size_t(b)];
  for (size_t i = 0; i < path.size(); ++i) q[path[i]] += jv[i].dot(force) + jw[i].dot(torque);
}

Eigen::Matrix<double, 3, Eigen::Dynamic> ReducedDynamics::angular_jacobian(int b) const {
  Eigen::Matrix<double, 3, Eigen::Dynamic> J = Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, layout_.n_dofs);
  const std::vector<int>& path = layout_.path[size_t(b)];
  for (size_t i = 0; i < path.size(); ++i) J.col(path[i]) = jw_[size_t(offset_[size_t(b)]) + i];
  return J;
}

Eigen::Matrix<double, 3, Eigen::Dynamic> ReducedDynamics::linear_jacobian(int b) const {
  Eigen::Matrix<double, 3, Eigen::Dynamic> J = Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, layout_.n_dofs);
  const std::vector<int>& path = layout_.path[size_t(b)];
  for (size_t i = 0; i < path.size(); ++i) J.col(path[i]) = jv_[size_t(offset_[size_t(b)]) + i];
  return J;
}

}  // namespace locotest
