// Characters: a character file's summary, and what a World tells of its characters (names, masses, shapes,
// body states, joint coordinates, contacts) as lists and numpy arrays.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "arrays.h"
#include "expose.h"
#include "locotest/core/joint_coordinates.h"
#include "locotest/world.h"

namespace py = pybind11;

namespace locotest {

using bindings::Array;
using bindings::body_array;
using bindings::put3;
using bindings::put4;
using bindings::vec_to_array;

void expose_character(py::module_& m) {
  m.def("character_summary", [](const std::string& path) {
    const CharacterModel cm = load_character(path);
    py::dict d;
    d["name"] = cm.name;
    std::vector<std::string> bodies, joints, types;
    std::vector<double> masses;
    for (const auto& b : cm.bodies) {
      bodies.push_back(b.name);
      masses.push_back(b.mass);
    }
    for (const auto& j : cm.joints) {
      joints.push_back(j.name);
      types.push_back(j.type == JointType::kBall ? "ball" : j.type == JointType::kHinge ? "hinge" : "universal");
    }
    d["bodies"] = bodies;
    d["masses"] = masses;
    d["joints"] = joints;
    d["joint_types"] = types;
    d["total_mass"] = cm.total_mass();
    d["height"] = cm.height;
    d["has_start_state"] = bool(cm.start_state);
    return d;
  }, py::arg("path"), "Loads and validates a character file; returns its names and masses. Raises ValueError naming "
                      "the file and field on a bad file.");

  auto world = py::reinterpret_borrow<py::class_<World>>(m.attr("World"));
  world.def("body_names",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             std::vector<std::string> n;
             for (const auto& b : w.character(c).model.bodies) n.push_back(b.name);
             return n;
           },
           py::arg("character"))
      .def("foot_bodies",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             std::vector<int> feet;
             const CharacterModel& m = w.character(c).model;
             for (size_t b = 0; b < m.bodies.size(); ++b)
               if (foot_of(m, int(b)) >= 0) feet.push_back(int(b));
             return feet;
           },
           py::arg("character"),
           "Indices of the bodies that are feet (lFoot, rFoot and the bodies below them, the toes), ascending: the "
           "bodies whose contacts count as ground reaction forces and whose ground contact is not a fall.")
      .def("joint_names",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             std::vector<std::string> n;
             for (const auto& j : w.character(c).model.joints) n.push_back(j.name);
             return n;
           },
           py::arg("character"))
      .def("joint_types",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             std::vector<std::string> n;
             for (const auto& j : w.character(c).model.joints)
               n.push_back(j.type == JointType::kBall ? "ball" : j.type == JointType::kHinge ? "hinge" : "universal");
             return n;
           },
           py::arg("character"))
      .def("joint_parents_children",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             std::vector<std::pair<int, int>> n;
             for (const auto& j : w.character(c).model.joints) n.emplace_back(j.parent, j.child);
             return n;
           },
           py::arg("character"))
      .def("character_name", [](const World& w, int c) {
             World::Use use(w, "reading its state"); return w.character(c).model.name; }, py::arg("character"))
      .def("character_height", [](const World& w, int c) {
             World::Use use(w, "reading its state"); return w.character(c).model.height; }, py::arg("character"))
      .def("body_masses",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             std::vector<double> m;
             for (const auto& b : w.character(c).model.bodies) m.push_back(b.mass);
             return vec_to_array(m, {py::ssize_t(m.size())});
           },
           py::arg("character"))
      .def("body_inertias",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             std::vector<double> m;
             for (const auto& b : w.character(c).model.bodies)
               for (int k = 0; k < 3; ++k) m.push_back(b.inertia[k]);
             return vec_to_array(m, {py::ssize_t(m.size() / 3), 3});
           },
           py::arg("character"))
      .def("body_positions",
           [](const World& w, int c) {
             World::Use use(w, "reading its state"); return body_array(w, c, 3, [](const BodyState& b, double* p) { put3(p, b.position); }); },
           py::arg("character"))
      .def("body_orientations",
           [](const World& w, int c) {
             World::Use use(w, "reading its state"); return body_array(w, c, 4, [](const BodyState& b, double* p) { put4(p, b.orientation); }); },
           py::arg("character"))
      .def("body_linear_velocities",
           [](const World& w, int c) {
             World::Use use(w, "reading its state"); return body_array(w, c, 3, [](const BodyState& b, double* p) { put3(p, b.velocity); }); },
           py::arg("character"))
      .def("body_angular_velocities",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             return body_array(w, c, 3, [](const BodyState& b, double* p) { put3(p, b.angular_velocity); });
           },
           py::arg("character"))
      .def("body_states",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             return body_array(w, c, 13, [](const BodyState& b, double* p) {
               put3(p, b.position);
               put4(p + 3, b.orientation);
               put3(p + 7, b.velocity);
               put3(p + 10, b.angular_velocity);
             });
           },
           py::arg("character"))
      .def("character_shapes",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             py::list out;
             for (const auto& b : w.character(c).model.bodies) {
               py::list shapes;
               for (const auto& sh : b.shapes) {
                 py::dict d;
                 if (sh.type == ShapeType::kCapsule) {
                   d["type"] = "capsule";
                   d["p1"] = std::vector<double>{sh.p1.x(), sh.p1.y(), sh.p1.z()};
                   d["p2"] = std::vector<double>{sh.p2.x(), sh.p2.y(), sh.p2.z()};
                 } else {
                   d["type"] = sh.type == ShapeType::kBox ? "box" : "sphere";
                   d["center"] = std::vector<double>{sh.center.x(), sh.center.y(), sh.center.z()};
                 }
                 if (sh.type == ShapeType::kBox) d["size"] = std::vector<double>{sh.size.x(), sh.size.y(), sh.size.z()};
                 else d["radius"] = sh.radius;
                 shapes.append(d);
               }
               out.append(shapes);
             }
             return out;
           },
           py::arg("character"), "Per body, its collision shapes in the body frame (dicts).")
      .def("engine_mass_properties",
           [](const World& w, int c) -> py::object {
             World::Use use(w, "reading its state");
             std::vector<double> m;
             std::vector<Vec3> I;
             if (!w.engine_mass_properties(c, &m, &I)) return py::none();
             Array inertia({py::ssize_t(I.size()), py::ssize_t(3)});
             for (size_t i = 0; i < I.size(); ++i) put3(inertia.mutable_data(py::ssize_t(i), 0), I[i]);
             return py::make_tuple(vec_to_array(m, {py::ssize_t(m.size())}), inertia);
           },
           py::arg("character"), "(masses (n,), principal inertias (n, 3)) as the engine holds them, or None.")
      .def("degrees_of_freedom",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             return w.degrees_of_freedom(c);
           },
           py::arg("character"),
           "Degrees of freedom of the character as the engine built it (-1 if the engine cannot tell).")
      .def("lowest_points",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             const CharacterData& s = w.character(c);
             std::vector<double> low;
             for (size_t i = 0; i < s.state.size(); ++i) low.push_back(lowest_shape_point(s.model.bodies[i], s.state[i]));
             return vec_to_array(low, {py::ssize_t(low.size())});
           },
           py::arg("character"), "(n_bodies,) lowest height (m) of each body's collision shapes.")
      .def("joint_angles",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             const CharacterData& s = w.character(c);
             Array a({py::ssize_t(s.model.joints.size()), py::ssize_t(3)});
             auto r = a.mutable_unchecked<2>();
             for (size_t j = 0; j < s.model.joints.size(); ++j) {
               const Joint& jt = s.model.joints[j];
               put3(r.mutable_data(py::ssize_t(j), 0),
                    joint_coordinates(s.model, int(j), s.state[jt.parent].orientation, s.state[jt.child].orientation));
             }
             return a;
           },
           py::arg("character"))
      .def("joint_limits",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             const CharacterData& s = w.character(c);
             Array a({py::ssize_t(s.model.joints.size()), py::ssize_t(3), py::ssize_t(2)});
             auto r = a.mutable_unchecked<3>();
             for (size_t j = 0; j < s.model.joints.size(); ++j) {
               const auto L = joint_coordinate_limits(s.model, int(j));
               for (int k = 0; k < 3; ++k) {
                 r(py::ssize_t(j), k, 0) = L(k, 0);
                 r(py::ssize_t(j), k, 1) = L(k, 1);
               }
             }
             return a;
           },
           py::arg("character"))
      .def("joint_torques",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             const CharacterData& s = w.character(c);
             Array a({py::ssize_t(s.torques.size()), py::ssize_t(3)});
             auto r = a.mutable_unchecked<2>();
             for (size_t j = 0; j < s.torques.size(); ++j) put3(r.mutable_data(py::ssize_t(j), 0), s.torques[j]);
             return a;
           },
           py::arg("character"))
      .def("contacts",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             const auto& cs = w.contacts(c);
             const auto k = py::ssize_t(cs.size());
             py::array_t<int> body({k});
             Array point({k, py::ssize_t(3)}), force({k, py::ssize_t(3)});
             for (py::ssize_t i = 0; i < k; ++i) {
               body.mutable_at(i) = cs[size_t(i)].body;
               put3(point.mutable_data(i, 0), cs[size_t(i)].point);
               put3(force.mutable_data(i, 0), cs[size_t(i)].force);
             }
             py::dict d;
             d["body"] = body;
             d["point"] = point;
             d["force"] = force;
             return d;
           },
           py::arg("character"));
}

}  // namespace locotest
