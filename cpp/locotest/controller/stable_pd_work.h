// The preallocated work of PoseController's pd="stable" (pose_controller_stable.cc).
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <vector>

#include "locotest/controller/compiled_style.h"
#include "locotest/core/math.h"
#include "locotest/core/reduced_model.h"

namespace locotest {

struct StablePdWork {
  explicit StablePdWork(const CompiledStyle& st)
      : layout(st.reduced), dyn(layout), n(layout.n_dofs), nj(st.n_joints) {
    K.setZero(n, n);
    rhs.setZero(n);
    qdd.setZero(n);
    lu = Eigen::PartialPivLU<Eigen::MatrixXd>(n);


    t0.assign(size_t(nj), Vec3::Zero());
    damping.assign(size_t(nj), Vec3::Zero());
    limit.assign(size_t(nj), Vec3::Zero());
    column.assign(size_t(nj), Vec3::Zero());
    absolute.assign(size_t(nj), 0);
  }
  ReducedModelLayout layout;
  ReducedDynamics dyn;
  int n, nj;
  Eigen::MatrixXd K;
  Eigen::VectorXd rhs, qdd;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;


  // per joint, child frame: the PD torque at the predicted position (joint convention), its damping per axis,
  // its clamp; whether it damps the child's absolute angular velocity (a character-frame target)
  std::vector<Vec3> t0, damping, limit;
  std::vector<char> absolute;
  Vec3 root_t0 = Vec3::Zero(), root_damping = Vec3::Zero(), root_limit = Vec3::Zero();
  std::vector<Vec3> column;  // one column of D G through Phi, per joint (world)
};

}  // namespace locotest
