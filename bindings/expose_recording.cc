// Recordings: sampling a character at a fixed rate, and the recorded frames as numpy arrays.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "arrays.h"
#include "expose.h"
#include "locotest/world.h"

namespace py = pybind11;

namespace locotest {

using bindings::vec_to_array;

void expose_recording(py::module_& m) {
  auto world = py::reinterpret_borrow<py::class_<World>>(m.attr("World"));
  world.def("record", &World::record, py::arg("character"), py::arg("hz"))
      .def("stop_recording", &World::stop_recording, py::arg("recording"))
      .def("recording_arrays",
           [](World& w, int rid) {
             const Recording& r = w.recording(rid);
             const auto f = py::ssize_t(r.frames()), nb = py::ssize_t(r.n_bodies);
             py::dict d;
             d["time"] = vec_to_array(r.time, {f});
             d["com_world"] = vec_to_array(r.com_world, {f, nb, 3});
             d["com_root"] = vec_to_array(r.com_root, {f, nb, 3});
             d["orientations"] = vec_to_array(r.orientation, {f, nb, 4});
             d["root_position"] = vec_to_array(r.root_position, {f, 3});
             d["root_orientation"] = vec_to_array(r.root_orientation, {f, 4});
             d["heading"] = vec_to_array(r.heading, {f});
             d["stance"] = vec_to_array(r.stance, {f});
             d["phase"] = vec_to_array(r.phase, {f});
             d["cycle"] = vec_to_array(r.cycle, {f});
             d["grf"] = vec_to_array(r.grf, {f, 2, 3});
             d["joint_angles"] = vec_to_array(r.joint_angles, {f, py::ssize_t(r.n_joints), 3});
             return d;
           },
           py::arg("recording"));
}

}  // namespace locotest
