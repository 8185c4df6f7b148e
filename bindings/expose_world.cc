// World, its characters, states as numpy arrays, recordings, build information.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "expose.h"
#include "locotest/controller/controller_spec.h"
#include "locotest/controller/walk_controller.h"
#include "locotest/core/joint_coordinates.h"
#include "locotest/world.h"
#ifdef LOCOTEST_HAVE_ODE
#include "locotest/engines/ode/ode_engine.h"
#endif

namespace py = pybind11;

namespace locotest {
namespace {

using Array = py::array_t<double>;

OptionMap to_options(const py::dict& d) {
  OptionMap o;
  for (auto kv : d) {
    const std::string key = py::str(kv.first);
    py::handle v = kv.second;
    if (py::isinstance<py::bool_>(v))
      o[key] = v.cast<bool>();
    else if (py::isinstance<py::int_>(v))
      o[key] = v.cast<long>();
    else if (py::isinstance<py::float_>(v))
      o[key] = v.cast<double>();
    else if (py::isinstance<py::str>(v))
      o[key] = v.cast<std::string>();
    else
      throw std::invalid_argument("option '" + key + "' has a value of type " +
                                  std::string(py::str(v.get_type().attr("__name__"))) +
                                  "; expected a number, an integer, a bool or a string");
  }
  return o;
}

py::dict from_options(const OptionMap& o) {
  py::dict d;
  for (const auto& kv : o) std::visit([&](const auto& v) { d[py::str(kv.first)] = v; }, kv.second);
  return d;
}

Array body_array(const World& w, int c, int width, const std::function<void(const BodyState&, double*)>& fill) {
  const CharacterData& s = w.character(c);
  Array a({py::ssize_t(s.state.size()), py::ssize_t(width)});
  auto r = a.mutable_unchecked<2>();
  for (size_t i = 0; i < s.state.size(); ++i) fill(s.state[i], r.mutable_data(py::ssize_t(i), 0));
  return a;
}

void put3(double* p, const Vec3& v) {
  p[0] = v.x();
  p[1] = v.y();
  p[2] = v.z();
}
void put4(double* p, const Quat& q) {
  p[0] = q.w();
  p[1] = q.x();
  p[2] = q.y();
  p[3] = q.z();
}

Vec3 vec3_arg(const std::vector<double>& v, const char* what) {
  if (v.size() != 3) throw std::invalid_argument(std::string(what) + " must have 3 components, got " + std::to_string(v.size()));
  return Vec3(v[0], v[1], v[2]);
}

template <typename T>
py::array_t<T> vec_to_array(const std::vector<T>& v, std::vector<py::ssize_t> shape) {
  py::array_t<T> a(shape);
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

void check_signals() {
  py::gil_scoped_acquire gil;
  if (PyErr_CheckSignals() != 0) throw py::error_already_set();
}

}  // namespace

void expose_world(py::module_& m) {
  m.def("engines", [] { return EngineRegistry::builtin().names(); },
        "Engine names this build can create, e.g. ['ode', 'ode-quick'].");
  m.def("engines_not_built", &engines_not_built, "Engines this source knows but this build left out, with why.");
  m.def("build_info", [] {
    py::dict d;
    d["version"] = LOCOTEST_VERSION;
    d["source_hash"] = LOCOTEST_SOURCE_HASH;
    d["build_type"] = LOCOTEST_BUILD_TYPE;
    d["cxx_flags"] = LOCOTEST_CXX_FLAGS;
    d["compiler"] = __VERSION__;
#ifdef LOCOTEST_ODE_VERSION
    d["ode"] = LOCOTEST_ODE_VERSION;
#endif
#ifdef LOCOTEST_BULLET_VERSION
    d["bullet"] = LOCOTEST_BULLET_VERSION;
#endif
#ifdef LOCOTEST_MUJOCO_VERSION
    d["mujoco"] = LOCOTEST_MUJOCO_VERSION;
#endif
    d["engines"] = EngineRegistry::builtin().names();
    return d;
  }, "Versions, precisions and compile flags of this build, as a dict.");

#ifdef LOCOTEST_HAVE_ODE
  m.def("ode_quickstep_rng", &ode_quickstep_rng,
        "How ode-quick worlds draw quickstep's random row order: 'per-thread streams' (they step in parallel) "
        "or 'serialised: <why>'.");
#endif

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

  py::class_<World>(m, "World", "One physics engine with its characters (the C++ core; see locotest.World).")
      .def(py::init([](const std::string& engine, double dt, const py::dict& options, int threads, bool shared) {
             WorldLayout layout;
             layout.threads = threads;
             layout.shared = shared;
             return std::make_unique<World>(engine, dt, to_options(options), layout);
           }),
           py::arg("engine"), py::arg("dt"), py::arg("options") = py::dict(), py::arg("threads") = 0,
           py::arg("shared") = false)
      .def_property_readonly("threads", &World::threads, "Threads that step independent characters.")
      .def_property_readonly("shared", &World::shared, "Whether all characters share one engine world.")
      .def_property_readonly("engine", &World::engine_name)
      .def_property_readonly("dt", &World::dt)
      .def_property_readonly("time", &World::time)
      .def_property_readonly("steps_taken", &World::steps_taken)
      .def_property_readonly("options", [](const World& w) { return from_options(w.options()); })
      .def_property_readonly("engine_info", [](const World& w) {
        const EngineInfo& i = w.engine_info();
        py::dict d;
        d["name"] = i.name;
        d["library"] = i.library;
        d["solver"] = i.solver;
        d["precision"] = i.precision;
        return d;
      })
      .def_readwrite("max_speed", &World::max_speed, "A body faster than this (m/s) counts as a blow-up.")
      .def_readwrite("fall_height", &World::fall_height, "A root CM below this height (m) counts as a fall.")
      .def_property_readonly("n_characters", &World::n_characters)
      .def("add_character",
           [](World& w, const std::string& path, std::optional<std::vector<double>> position, double heading,
              bool use_start_state, std::optional<std::vector<double>> offset) {
             std::optional<Vec3> p;
             if (position) p = vec3_arg(*position, "position");
             return w.add_character(load_character(path), p, heading, use_start_state,
                                    offset ? vec3_arg(*offset, "offset") : Vec3::Zero());
           },
           py::arg("path"), py::arg("position") = py::none(), py::arg("heading") = 0.0,
           py::arg("use_start_state") = true, py::arg("offset") = py::none())
      .def("set_controller",
           [](World& w, int c, const std::string& path) { w.set_controller(c, load_controller(path)); },
           py::arg("character"), py::arg("path"))
      .def("controller", &World::controller, py::arg("character"), py::return_value_policy::reference_internal,
           "The character's WalkController, or None.")
      .def("step",
           [](World& w, long n) {
             py::gil_scoped_release nogil;
             w.step(n, check_signals, 2000);
           },
           py::arg("n") = 1, "Advance n fixed steps of dt seconds (in C++, without the GIL).")
      .def("run",
           [](World& w, double seconds, bool stop_on_fall) {
             py::gil_scoped_release nogil;
             return w.run(seconds, stop_on_fall, check_signals, 2000);
           },
           py::arg("seconds"), py::arg("stop_on_fall") = false)
      .def("fix_root", &World::fix_root, py::arg("character"), py::arg("fixed") = true)
      .def("hold_pose",
           [](World& w, int c, double frequency, double damping_ratio) { w.hold_pose(c, frequency, damping_ratio, {}); },
           py::arg("character"), py::arg("frequency") = 30.0, py::arg("damping_ratio") = 1.0,
           "Holds every joint at the identity pose with a PD sized to the inertia it carries (kp = I w^2, "
           "kd = 2 zeta I w).")
      .def("release_pose", &World::release_pose, py::arg("character"))
      .def("set_joint_torques",
           [](World& w, int c, std::optional<py::array_t<double, py::array::c_style | py::array::forcecast>> tau) {
             std::vector<Vec3> t;
             if (tau) {
               if (tau->ndim() != 2 || tau->shape(1) != 3)
                 throw std::invalid_argument("joint torques must have shape (n_joints, 3)");
               auto r = tau->unchecked<2>();
               for (py::ssize_t i = 0; i < r.shape(0); ++i) t.emplace_back(r(i, 0), r(i, 1), r(i, 2));
             }
             w.set_joint_torques(c, t);
           },
           py::arg("character"), py::arg("torques"))
      .def("set_state",
           [](World& w, int c, py::array_t<double, py::array::c_style | py::array::forcecast> st) {
             if (st.ndim() != 2 || st.shape(1) != 13)
               throw std::invalid_argument("states must have shape (n_bodies, 13)");
             auto r = st.unchecked<2>();
             std::vector<BodyState> b(size_t(r.shape(0)));
             for (size_t i = 0; i < b.size(); ++i) {
               const auto k = py::ssize_t(i);
               b[i].position = Vec3(r(k, 0), r(k, 1), r(k, 2));
               b[i].orientation = Quat(r(k, 3), r(k, 4), r(k, 5), r(k, 6)).normalized();
               b[i].velocity = Vec3(r(k, 7), r(k, 8), r(k, 9));
               b[i].angular_velocity = Vec3(r(k, 10), r(k, 11), r(k, 12));
             }
             w.set_state(c, b);
           },
           py::arg("character"), py::arg("states"))
      .def("push",
           [](World& w, int c, int body, const std::vector<double>& f, const std::vector<double>& t, double dur) {
             w.push(c, body, vec3_arg(f, "force"), vec3_arg(t, "torque"), dur);
           },
           py::arg("character"), py::arg("body"), py::arg("force"), py::arg("torque"), py::arg("duration"))
      .def("capture_torques", &World::capture_torques, py::arg("character"), py::arg("steps"),
           "Records the joint torques applied in each of the next `steps` steps.")
      .def("captured_torques",
           [](const World& w, int c) {
             const auto& t = w.captured_torques(c);
             const auto nj = py::ssize_t(w.character(c).model.joints.size());
             Array a({py::ssize_t(t.size()) / nj, nj, py::ssize_t(3)});
             double* p = a.mutable_data();
             for (size_t i = 0; i < t.size(); ++i) put3(p + 3 * i, t[i]);
             return a;
           },
           py::arg("character"), "(steps, joints, 3) the torques captured so far.")
      .def("replay_torques",
           [](World& w, int c, py::array_t<double, py::array::c_style | py::array::forcecast> a) {
             if (a.ndim() != 3 || a.shape(2) != 3) throw std::invalid_argument("torques must have shape (steps, joints, 3)");
             std::vector<Vec3> t(size_t(a.shape(0) * a.shape(1)));
             const double* p = a.data();
             for (size_t i = 0; i < t.size(); ++i) t[i] = Vec3(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
             w.replay_torques(c, std::move(t));
           },
           py::arg("character"), py::arg("torques"),
           "Applies these (steps, joints, 3) torques, one row per step, instead of the character's own.")
      .def("fallen", &World::fallen, py::arg("character"))
      .def("fall_time", &World::fall_time, py::arg("character"))
      .def("state_hash", &World::state_hash)
      .def("body_names",
           [](const World& w, int c) {
             std::vector<std::string> n;
             for (const auto& b : w.character(c).model.bodies) n.push_back(b.name);
             return n;
           },
           py::arg("character"))
      .def("foot_bodies",
           [](const World& w, int c) {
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
             std::vector<std::string> n;
             for (const auto& j : w.character(c).model.joints) n.push_back(j.name);
             return n;
           },
           py::arg("character"))
      .def("joint_types",
           [](const World& w, int c) {
             std::vector<std::string> n;
             for (const auto& j : w.character(c).model.joints)
               n.push_back(j.type == JointType::kBall ? "ball" : j.type == JointType::kHinge ? "hinge" : "universal");
             return n;
           },
           py::arg("character"))
      .def("joint_parents_children",
           [](const World& w, int c) {
             std::vector<std::pair<int, int>> n;
             for (const auto& j : w.character(c).model.joints) n.emplace_back(j.parent, j.child);
             return n;
           },
           py::arg("character"))
      .def("character_name", [](const World& w, int c) { return w.character(c).model.name; }, py::arg("character"))
      .def("character_height", [](const World& w, int c) { return w.character(c).model.height; }, py::arg("character"))
      .def("body_masses",
           [](const World& w, int c) {
             std::vector<double> m;
             for (const auto& b : w.character(c).model.bodies) m.push_back(b.mass);
             return vec_to_array(m, {py::ssize_t(m.size())});
           },
           py::arg("character"))
      .def("body_inertias",
           [](const World& w, int c) {
             std::vector<double> m;
             for (const auto& b : w.character(c).model.bodies)
               for (int k = 0; k < 3; ++k) m.push_back(b.inertia[k]);
             return vec_to_array(m, {py::ssize_t(m.size() / 3), 3});
           },
           py::arg("character"))
      .def("body_positions",
           [](const World& w, int c) { return body_array(w, c, 3, [](const BodyState& b, double* p) { put3(p, b.position); }); },
           py::arg("character"))
      .def("body_orientations",
           [](const World& w, int c) { return body_array(w, c, 4, [](const BodyState& b, double* p) { put4(p, b.orientation); }); },
           py::arg("character"))
      .def("body_linear_velocities",
           [](const World& w, int c) { return body_array(w, c, 3, [](const BodyState& b, double* p) { put3(p, b.velocity); }); },
           py::arg("character"))
      .def("body_angular_velocities",
           [](const World& w, int c) {
             return body_array(w, c, 3, [](const BodyState& b, double* p) { put3(p, b.angular_velocity); });
           },
           py::arg("character"))
      .def("body_states",
           [](const World& w, int c) {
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
             std::vector<double> m;
             std::vector<Vec3> I;
             if (!w.engine_mass_properties(c, &m, &I)) return py::none();
             Array inertia({py::ssize_t(I.size()), py::ssize_t(3)});
             for (size_t i = 0; i < I.size(); ++i) put3(inertia.mutable_data(py::ssize_t(i), 0), I[i]);
             return py::make_tuple(vec_to_array(m, {py::ssize_t(m.size())}), inertia);
           },
           py::arg("character"), "(masses (n,), principal inertias (n, 3)) as the engine holds them, or None.")
      .def("degrees_of_freedom", &World::degrees_of_freedom, py::arg("character"),
           "Degrees of freedom of the character as the engine built it (-1 if the engine cannot tell).")
      .def("lowest_points",
           [](const World& w, int c) {
             const CharacterData& s = w.character(c);
             std::vector<double> low;
             for (size_t i = 0; i < s.state.size(); ++i) low.push_back(lowest_shape_point(s.model.bodies[i], s.state[i]));
             return vec_to_array(low, {py::ssize_t(low.size())});
           },
           py::arg("character"), "(n_bodies,) lowest height (m) of each body's collision shapes.")
      .def("joint_angles",
           [](const World& w, int c) {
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
             const CharacterData& s = w.character(c);
             Array a({py::ssize_t(s.torques.size()), py::ssize_t(3)});
             auto r = a.mutable_unchecked<2>();
             for (size_t j = 0; j < s.torques.size(); ++j) put3(r.mutable_data(py::ssize_t(j), 0), s.torques[j]);
             return a;
           },
           py::arg("character"))
      .def("record", &World::record, py::arg("character"), py::arg("hz"))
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
           py::arg("recording"))
      .def("contacts",
           [](const World& w, int c) {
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

  m.def("step_worlds",
        [](const std::vector<World*>& worlds, long n, int threads) {
          py::gil_scoped_release nogil;
          step_worlds(worlds, n, threads);
        },
        py::arg("worlds"), py::arg("n"), py::arg("threads") = 0,
        "Steps independent worlds n steps each on up to `threads` threads (0 = every core), without the GIL.");
}

}  // namespace locotest
