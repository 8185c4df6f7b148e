// numpy arrays of a World's per-body and per-joint values: helpers the expose files share.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <functional>
#include <vector>

#include "locotest/world.h"

namespace locotest {
namespace bindings {

namespace py = pybind11;
using Array = py::array_t<double>;

/// A push as Python sees it: character, body (its name), force and torque (lists), start and duration (s).
inline py::dict push_dict(const PushRecord& p) {
  py::dict d;
  d["character"] = p.character;
  d["body"] = p.body_name;
  py::list force, torque;
  for (int i = 0; i < 3; ++i) {
    force.append(p.force[i]);
    torque.append(p.torque[i]);
  }
  d["force"] = force;
  d["torque"] = torque;
  d["start"] = p.start;
  d["duration"] = p.duration;
  return d;
}

inline void put3(double* p, const Vec3& v) {
  p[0] = v.x();
  p[1] = v.y();
  p[2] = v.z();
}
inline void put4(double* p, const Quat& q) {
  p[0] = q.w();
  p[1] = q.x();
  p[2] = q.y();
  p[3] = q.z();
}

/// (n_bodies, width) array of character c's body states, one row filled by `fill` per body.
inline Array body_array(const World& w, int c, int width, const std::function<void(const BodyState&, double*)>& fill) {
  const CharacterData& s = w.character(c);
  Array a({py::ssize_t(s.state.size()), py::ssize_t(width)});
  auto r = a.mutable_unchecked<2>();
  for (size_t i = 0; i < s.state.size(); ++i) fill(s.state[i], r.mutable_data(py::ssize_t(i), 0));
  return a;
}

template <typename T>
inline py::array_t<T> vec_to_array(const std::vector<T>& v, std::vector<py::ssize_t> shape) {
  py::array_t<T> a(shape);
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

}  // namespace bindings
}  // namespace locotest
