// The walking controller in Python: the WalkController class, a character's controller reached through
// World.controller. The tests' hooks into the controller live in locotest._testing (bindings/testing/).
#include <pybind11/pybind11.h>

#include "expose.h"
#include "locotest/controller/walk_controller.h"

namespace py = pybind11;

namespace locotest {

void expose_controller(py::module_& m) {
  py::class_<WalkController>(m, "WalkController",
                             "The walking controller of one character: style parameters and FSM state.")
      .def_property("speed", &WalkController::speed, &WalkController::set_speed, "Desired forward speed, m/s.")
      .def_property("sideways_speed", &WalkController::sideways_speed, &WalkController::set_sideways_speed,
                    "Desired sideways speed, m/s (+ = the character's left).")
      .def_property("heading", &WalkController::heading, &WalkController::set_heading,
                    "Requested heading, rad about +y (a turn starts now if < 1 rad away, else at the next step).")
      .def_property("step_width", &WalkController::step_width, &WalkController::set_step_width, "Step width, m.")
      .def_property("cycle_duration", &WalkController::cycle_duration, &WalkController::set_cycle_duration,
                    "Duration of one step (the study's cycle), s; applied at the next stance change.")
      .def_property("step_height", &WalkController::step_height, &WalkController::set_step_height,
                    "Extra swing-foot height at mid-step, m.")
      .def_property_readonly("phase", &WalkController::phase, "Phase of the current step in [0, 1).")
      .def_property_readonly("stance", [](const WalkController& c) { return c.stance() == 0 ? "left" : "right"; },
                             "The stance foot: 'left' or 'right'.")
      .def_property_readonly("cycle", &WalkController::cycle, "Completed steps (stance changes).")
      .def_property_readonly("state_duration", &WalkController::state_duration,
                             "Duration of the current step, s (what the FSM runs on).")
      .def_property_readonly("heading_now", &WalkController::heading_now, "Current heading of the pelvis, rad.")
      .def_property_readonly("desired_heading", &WalkController::desired_heading)
      .def_property_readonly("turning", &WalkController::turning)
      .def_property_readonly("style", &WalkController::style_name)
      .def("set_upper_body_pose", &WalkController::set_upper_body_pose, py::arg("lean_sagittal"),
           py::arg("lean_coronal"), py::arg("twist"))
      .def("set_knee_bend", &WalkController::set_knee_bend, py::arg("angle"))
      .def("set_duck_foot", &WalkController::set_duck_foot, py::arg("angle"));
}

}  // namespace locotest
