#include "locotest/engines/mujoco/mj_character.h"

#include <algorithm>

namespace locotest::mj {

}  // namespace locotest::mj
