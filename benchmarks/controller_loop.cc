// The controller alone, in a loop: wall time of WalkController::compute + post_step on a fixed bipv3 state
// (style normal, four contacts under the left foot), with its data hot in cache and after 400 KB of other
// data has been touched between calls. CMake's target controller_loop, not built by pip: benchmarks/README.md.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "locotest/controller/controller_spec.h"
#include "locotest/controller/walk_controller.h"
#include "locotest/core/character_model.h"

using namespace locotest;

int main() {
  const CharacterModel model = load_character("python/locotest/data/characters/bipv3.json");
  const ControllerSpec spec = load_controller("python/locotest/data/controllers/normal.json");
  WalkController controller(model, spec);
  const std::vector<BodyState> state = model.pose_from_state(*model.start_state);
  controller.reset(state.data());
  std::vector<Vec3> torques(model.joints.size());
  Contact contact;
  contact.body = model.body_index("lFoot");
  contact.point = state[size_t(contact.body)].position;
  contact.force = Vec3(0, 300, 0);
  const std::vector<Contact> contacts(4, contact);
  std::vector<char> other(400 << 10, 1);

  for (int cold = 0; cold < 2; ++cold) {
    double best = 1e9;
    for (int round = 0; round < 5; ++round) {
      const int calls = 20000;
      double total = 0;
      for (int i = 0; i < calls; ++i) {
        if (cold)
          for (size_t k = 0; k < other.size(); k += 64) other[k]++;
        const auto t0 = std::chrono::steady_clock::now();
        controller.compute(state.data(), contacts.data(), int(contacts.size()), torques.data());
        controller.post_step(state.data(), contacts.data(), int(contacts.size()), 0.0005);
        total += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      }
      best = std::min(best, total / calls);
    }
    std::printf("%s: %.2f us per compute + post_step (best of 5 rounds of 20000)\n",
                cold ? "after touching 400 KB" : "hot", best * 1e6);
  }
  return 0;
}
