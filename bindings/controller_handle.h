// A Python handle on one character's WalkController: it goes through its World on every use, so a handle
// kept across set_controller raises instead of reaching a controller that no longer exists, and a use while
// another thread steps the world raises WorldBusy instead of racing.
#pragma once

#include <stdexcept>
#include <string>

#include "locotest/controller/walk_controller.h"
#include "locotest/world.h"

namespace locotest {
namespace bindings {

class ControllerHandle {
 public:
  ControllerHandle(World& w, int character)
      : world_(&w), character_(character), serial_(w.controller_serial(character)) {}

  World& world() const { return *world_; }
  int character() const { return character_; }

  /// The controller, to be called under a World::Use.
  /// @throws std::runtime_error when set_controller has replaced the controller this handle was taken for
  WalkController& get() const {
    WalkController* c = world_->controller(character_);
    if (!c || world_->controller_serial(character_) != serial_)
      throw std::runtime_error("this WalkController handle of character " + std::to_string(character_) +
                               " is stale: set_controller gave the character another controller after the handle "
                               "was taken; take World.controller(" + std::to_string(character_) + ") again");
    return *c;
  }

 private:
  World* world_;  // kept alive by the handle (py::keep_alive)
  int character_;
  uint64_t serial_;
};

}  // namespace bindings
}  // namespace locotest
