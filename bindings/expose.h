#pragma once

#include <pybind11/pybind11.h>

namespace locotest {
void expose_errors(pybind11::module_& m);
void expose_engine(pybind11::module_& m);
void expose_world(pybind11::module_& m);
void expose_controller(pybind11::module_& m);
}  // namespace locotest
