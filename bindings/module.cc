// The locotest._core extension: one expose_* function per concept.
#include <pybind11/pybind11.h>

#include "expose.h"

namespace py = pybind11;

PYBIND11_MODULE(_core, m) {
  m.doc() = "locotest's C++ core: characters, engines, the walking controller and the stepping loop.";
  locotest::expose_errors(m);
  locotest::expose_engine(m);
  locotest::expose_controller(m);
  locotest::expose_world(m);
  locotest::expose_character(m);
  locotest::expose_recording(m);
}
