// Recordings: sampling a character at a fixed rate, and the recorded frames as numpy arrays.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>

#include "arrays.h"
#include "expose.h"
#include "locotest/world.h"

namespace py = pybind11;

namespace locotest {
namespace {

// the first `frames` frames of a buffer of `width` values a frame (a snapshot may have more written after them)
template <typename T>
py::array_t<T> frames_of(const std::vector<T>& v, size_t frames, size_t width, std::vector<py::ssize_t> shape) {
  py::array_t<T> a(shape);
  std::copy(v.data(), v.data() + frames * width, a.mutable_data());
  return a;
}

}  // namespace

void expose_recording(py::module_& m) {
  auto world = py::reinterpret_borrow<py::class_<World>>(m.attr("World"));
  world
      .def("record",
           [](World& w, int c, double hz) {
             World::Use use(w, "starting a recording");
             return w.record(c, hz);
           },
           py::arg("character"), py::arg("hz"))
      .def("stop_recording",
           [](World& w, int r) {
             World::Use use(w, "stopping a recording");
             w.stop_recording(r);
           },
           py::arg("recording"))
      .def("recording_pushes",
           [](const World& w, int rid) {
             py::list out;
             for (const PushRecord& p : w.recording_pushes(rid)) out.append(bindings::push_dict(p));
             return out;
           },
           py::arg("recording"), "The pushes on the recorded character while it was recorded, those under way "
           "at its start included (also while another thread steps the world).")
      .def("recording_frames",
           [](const World& w, int rid) {
             size_t n = 0;
             w.read_recording(rid, [&](const Recording&, size_t frames) { n = frames; });
             return n;
           },
           py::arg("recording"), "Frames recorded so far (also while another thread steps the world).")
      .def("recording_arrays",
           [](const World& w, int rid) {
             py::dict d;
             // the copies are made with the GIL held: a snapshot reader is brief and never waits on Python
             w.read_recording(rid, [&](const Recording& r, size_t frames) {
               const auto f = py::ssize_t(frames), nb = py::ssize_t(r.n_bodies), nj = py::ssize_t(r.n_joints);
               const size_t b = r.n_bodies, j = r.n_joints;
               d["time"] = frames_of(r.time, frames, 1, {f});
               d["com_world"] = frames_of(r.com_world, frames, b * 3, {f, nb, 3});
               d["com_root"] = frames_of(r.com_root, frames, b * 3, {f, nb, 3});
               d["orientations"] = frames_of(r.orientation, frames, b * 4, {f, nb, 4});
               d["root_position"] = frames_of(r.root_position, frames, 3, {f, 3});
               d["root_orientation"] = frames_of(r.root_orientation, frames, 4, {f, 4});
               d["heading"] = frames_of(r.heading, frames, 1, {f});
               d["stance"] = frames_of(r.stance, frames, 1, {f});
               d["phase"] = frames_of(r.phase, frames, 1, {f});
               d["cycle"] = frames_of(r.cycle, frames, 1, {f});
               d["grf"] = frames_of(r.grf, frames, 6, {f, 2, 3});
               d["grf_mean"] = frames_of(r.grf_mean, frames, 6, {f, 2, 3});
               d["joint_angles"] = frames_of(r.joint_angles, frames, j * 3, {f, nj, 3});
             });
             return d;
           },
           py::arg("recording"),
           "Every buffer of a recording, as arrays of the frames so far. While another thread steps the world "
           "these are the frames complete at the moment of the call (a consistent snapshot).");
}

}  // namespace locotest
