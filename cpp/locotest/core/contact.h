// A contact between a character body and the ground, as the engine reports it after a step.
#pragma once

#include "locotest/core/math.h"

namespace locotest {

struct Contact {
  int body = -1;                    ///< body index within its character
  Vec3 point = Vec3::Zero();        ///< contact point, world frame
  Vec3 force = Vec3::Zero();        ///< force the ground applied to the body, world frame, N
};

}  // namespace locotest
