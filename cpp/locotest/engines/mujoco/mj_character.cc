#include "locotest/engines/mujoco/mj_character.h"

#include <algorithm>

namespace locotest::mj {

double SoftStops::violation(const Vec3& phi) const {
  double v = 0;
  for (int k = 0; k < 3; ++k)
    if (active[k]) v += std::max(0.0, std::max(phi[k] - hi[k], lo[k] - phi[k]));
  return v;
}

void chain_layout(const Joint& j, const CharacterQuirks& q, int* n, Vec3 axes[3], int coord[3]) {
  switch (j.type) {
    case JointType::kHinge:
      *n = 1;
      axes[0] = j.axis;
      coord[0] = 0;
      break;
    case JointType::kUniversal:
      *n = 2;
      if (q.universal_axes_reversed) {
        // docs/controller.md, Q1: q_rel = Q(beta, b) Q(alpha, a): first about the child axis b, then about the
        // parent axis a
        axes[0] = j.axis_b;
        coord[0] = 1;
        axes[1] = j.axis_a;
        coord[1] = 0;
      } else {
        axes[0] = j.axis_a;
        coord[0] = 0;
        axes[1] = j.axis_b;
        coord[1] = 1;
      }
      break;
    case JointType::kBall:
      // q_rel = Q(phi0, swing1) Q(phi1, swing2) Q(phi2, twist): the Cardan chain of ODE's Euler motor
      *n = 3;
      axes[0] = j.swing1;
      axes[1] = j.swing2;
      axes[2] = j.twist;
      for (int k = 0; k < 3; ++k) coord[k] = k;
      break;
  }
}

}  // namespace locotest::mj
