#include <pybind11/pybind11.h>

#include "expose.h"
#include "locotest/engine/engine.h"
#include "locotest/world.h"

namespace py = pybind11;

namespace locotest {

void expose_errors(py::module_& m) {
  // std::invalid_argument -> ValueError and std::out_of_range -> IndexError come with pybind11
  py::register_exception<SimulationDiverged>(m, "SimulationDivergedError", PyExc_RuntimeError);
  // a World used by a second thread while another call still runs (World::Use)
  py::register_exception<WorldBusy>(m, "WorldBusyError", PyExc_RuntimeError);
}

}  // namespace locotest
