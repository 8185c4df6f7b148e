// Engine option values between Python and C++: one conversion for the World, the registry and Python engines.
#pragma once

#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>

#include "locotest/engine/options.h"

namespace locotest {
namespace bindings {

namespace py = pybind11;

/// A Python bool, int, float or str as an option value; `key` names it in the error.
inline OptionValue option_from_py(py::handle v, const std::string& key) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>();
  if (py::isinstance<py::int_>(v)) {
    // an integer beyond a C++ long (2**63 and up) would not convert: say so with the option named
    int overflow = 0;
    const long l = PyLong_AsLongAndOverflow(v.ptr(), &overflow);
    if (overflow != 0)
      throw std::invalid_argument("option '" + key + "' got " + std::string(py::str(v)) +
                                  ", an integer beyond the range of any option");
    return l;
  }
  if (py::isinstance<py::float_>(v)) return v.cast<double>();
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  throw std::invalid_argument("option '" + key + "' has a value of type " +
                              std::string(py::str(v.get_type().attr("__name__"))) +
                              "; expected a number, an integer, a bool or a string");
}

inline OptionMap options_from_py(const py::dict& d) {
  OptionMap o;
  for (auto kv : d) {
    const std::string key = py::str(kv.first);
    o[key] = option_from_py(kv.second, key);
  }
  return o;
}

inline py::object option_to_py(const OptionValue& v) {
  return std::visit([](const auto& x) { return py::object(py::cast(x)); }, v);
}

inline py::dict options_to_py(const OptionMap& o) {
  py::dict d;
  for (const auto& kv : o) d[py::str(kv.first)] = option_to_py(kv.second);
  return d;
}

}  // namespace bindings
}  // namespace locotest
