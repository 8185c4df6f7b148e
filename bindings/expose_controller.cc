// The walking controller in Python: the WalkController class, a handle on a character's controller reached
// through World.controller (controller_handle.h). The tests' hooks into the controller live in
// locotest._testing (bindings/testing/).
#include <pybind11/pybind11.h>

#include <cmath>
#include <stdexcept>

#include "controller_handle.h"
#include "expose.h"
#include "locotest/controller/walk_controller.h"

namespace py = pybind11;

namespace locotest {
namespace {

using bindings::ControllerHandle;

// every read and write goes through the handle's World, under its Use
template <class R>
auto get(R (WalkController::*f)() const) {
  return [f](const ControllerHandle& h) {
    World::Use use(h.world(), "reading a controller");
    return (h.get().*f)();
  };
}
template <class V>
auto set(void (WalkController::*f)(V)) {
  return [f](const ControllerHandle& h, double v) {
    World::Use use(h.world(), "changing a controller");
    (h.get().*f)(v);
  };
}

}  // namespace

void expose_controller(py::module_& m) {
  py::class_<ControllerHandle>(m, "WalkController",
                               "The walking controller of one character: style parameters and FSM state.")
      .def_property("speed", get(&WalkController::speed), set(&WalkController::set_speed), "Desired forward speed, m/s.")
      .def_property("sideways_speed", get(&WalkController::sideways_speed), set(&WalkController::set_sideways_speed),
                    "Desired sideways speed, m/s (+ = the character's left).")
      .def_property("heading", get(&WalkController::heading), set(&WalkController::set_heading),
                    "Requested heading, rad about +y (a turn starts now if < 1 rad away, else at the next step).")
      .def_property("step_width", get(&WalkController::step_width), set(&WalkController::set_step_width),
                    "Step width, m.")
      .def_property("cycle_duration", get(&WalkController::cycle_duration), set(&WalkController::set_cycle_duration),
                    "Duration of one step (the study's cycle), s; applied at the next stance change.")
      .def_property("step_height", get(&WalkController::step_height), set(&WalkController::set_step_height),
                    "Extra swing-foot height at mid-step, m.")
      .def_property_readonly("phase", get(&WalkController::phase), "Phase of the current step in [0, 1).")
      .def_property_readonly("stance",
                             [](const ControllerHandle& h) {
                               World::Use use(h.world(), "reading a controller");
                               return h.get().stance() == 0 ? "left" : "right";
                             },
                             "The stance foot: 'left' or 'right'.")
      .def_property_readonly("cycle", get(&WalkController::cycle), "Completed steps (stance changes).")
      .def_property_readonly("state_duration", get(&WalkController::state_duration),
                             "Duration of the current step, s (what the FSM runs on).")
      .def_property_readonly("heading_now", get(&WalkController::heading_now), "Current heading of the pelvis, rad.")
      .def_property_readonly("desired_heading", get(&WalkController::desired_heading))
      .def_property_readonly("turning", get(&WalkController::turning))
      .def_property_readonly("style",
                             [](const ControllerHandle& h) {
                               World::Use use(h.world(), "reading a controller");
                               return h.get().style_name();
                             })
      .def("set_upper_body_pose",
           [](const ControllerHandle& h, double lean_sagittal, double lean_coronal, double twist) {
             World::Use use(h.world(), "changing a controller");
             h.get().set_upper_body_pose(lean_sagittal, lean_coronal, twist);
           },
           py::arg("lean_sagittal"), py::arg("lean_coronal"), py::arg("twist"))
      .def("set_knee_bend", set(&WalkController::set_knee_bend), py::arg("angle"))
      .def("set_duck_foot", set(&WalkController::set_duck_foot), py::arg("angle"))
      // the terrain adaptations' numbers (docs/controller.md#terrain); World.add_character(terrain_adaptation=)
      // picks them by name
      .def("_set_terrain_adaptation",
           [](const ControllerHandle& h, bool swing_from_ground, double lean_per_slope, double slope_force,
              double toe_margin, double slope_base) {
             if (!std::isfinite(lean_per_slope) || !std::isfinite(slope_force) || !(toe_margin >= 0 && toe_margin <= 1) ||
                 !(slope_base > 0 && slope_base <= 1))
               throw std::invalid_argument("terrain adaptation: lean_per_slope and slope_force must be finite, "
                                           "toe_margin in [0, 1] m, slope_base in (0, 1] m");
             World::Use use(h.world(), "changing a controller");
             h.get().set_terrain_adaptation(
                 TerrainAdaptation{swing_from_ground, toe_margin, lean_per_slope, slope_force, slope_base});
           },
           py::arg("swing_from_ground"), py::arg("lean_per_slope"), py::arg("slope_force"), py::arg("toe_margin") = 0.1,
           py::arg("slope_base") = 0.1)
      .def_property_readonly("_terrain_adaptation", [](const ControllerHandle& h) {
        World::Use use(h.world(), "reading a controller");
        const TerrainAdaptation& a = h.get().terrain_adaptation();
        py::dict d;
        d["swing_from_ground"] = a.swing_from_ground;
        d["lean_per_slope"] = a.lean_per_slope;
        d["slope_force"] = a.slope_force;
        d["toe_margin"] = a.toe_margin;
        d["slope_base"] = a.slope_base;
        return d;
      });
}

}  // namespace locotest
