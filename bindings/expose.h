#pragma once

#include <pybind11/pybind11.h>

namespace locotest {
void expose_errors(pybind11::module_& m);
/// The engine registry, declared options, build information, engines registered at run time.
void expose_engine(pybind11::module_& m);
/// The WalkController class; before expose_world, whose World.controller returns one.
void expose_controller(pybind11::module_& m);
/// The World class and step_worlds.
void expose_world(pybind11::module_& m);
/// character_summary, and the World's character queries (needs expose_world first).
void expose_character(pybind11::module_& m);
/// The World's recordings (needs expose_world first).
void expose_recording(pybind11::module_& m);
}  // namespace locotest
