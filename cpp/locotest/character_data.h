// What a World knows of one character besides what drives it (actuation.h): its model, where it lives in
// the engine, the mirror of its body states, and how its stepping went.
#pragma once

#include <exception>
#include <string>
#include <vector>

#include "locotest/core/character_model.h"
#include "locotest/core/math.h"
#include "locotest/engine/engine.h"

namespace locotest {

/// How a character's last stepping went: a divergence or an exception is kept here and reported, in step
/// order across characters, after the block of steps (World::raise_failures).
struct StepFailure {
  std::string error;           ///< a divergence found while stepping
  std::exception_ptr failure;  ///< an exception the engine or controller threw while stepping
  long failed_at = 0;          ///< the step (world step count) at which error or failure arose
  bool any() const { return !error.empty() || bool(failure); }
};

struct CharacterData {
  CharacterModel model;
  std::vector<int> foot_side;  ///< per body: foot_of (0 left, 1 right, -1 not a foot)
  Engine* engine = nullptr;    ///< the engine world this character lives in (its own unless the world is shared)
  int engine_id = 0;
  std::vector<BodyState> state;  ///< mirror of the engine's bodies after the last step
  bool state_seen = false;       ///< the controller's post_step saw `state` as it is now
  std::vector<Vec3> torques;     ///< joint torques applied in the last step
  std::vector<int> recordings;   ///< indices of this character's recordings
  double fall_time = -1;         ///< simulated time of the fall, -1 while standing
  long block_steps = 0;          ///< steps this character took in the last block
  StepFailure failure;
};

}  // namespace locotest
