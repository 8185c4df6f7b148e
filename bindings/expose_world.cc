// World: its construction, settings, stepping and what drives its characters.
// Character queries are in expose_character.cc, recordings in expose_recording.cc.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "arrays.h"
#include "controller_handle.h"
#include "expose.h"
#include "options_convert.h"
#include "python_engine.h"
#include "locotest/controller/controller_spec.h"
#include "locotest/controller/walk_controller.h"
#include "locotest/world.h"

#include <cmath>

namespace py = pybind11;

namespace locotest {
namespace {

using bindings::Array;
using bindings::ControllerHandle;
using bindings::put3;

Vec3 vec3_arg(const std::vector<double>& v, const char* what) {
  if (v.size() != 3) throw std::invalid_argument(std::string(what) + " must have 3 components, got " + std::to_string(v.size()));
  return Vec3(v[0], v[1], v[2]);
}

// (ground_height, [[centre, quaternion wxyz, size], ...], [[normal, point], ...]) from Python lists
Terrain terrain_arg(double ground_height, const std::vector<std::vector<std::vector<double>>>& boxes,
                    const std::vector<std::vector<std::vector<double>>>& planes) {
  Terrain t;
  t.ground_height = ground_height;
  for (size_t i = 0; i < boxes.size(); ++i) {
    const auto& b = boxes[i];
    if (b.size() != 3 || b[1].size() != 4)
      throw std::invalid_argument("terrain box " + std::to_string(i) + ": expected [centre (3), quaternion (4), size (3)]");
    TerrainBox tb;
    tb.center = vec3_arg(b[0], "terrain box centre");
    tb.orientation = Quat(b[1][0], b[1][1], b[1][2], b[1][3]);
    tb.size = vec3_arg(b[2], "terrain box size");
    t.boxes.push_back(tb);
  }
  for (size_t i = 0; i < planes.size(); ++i) {
    const auto& p = planes[i];
    if (p.size() != 2) throw std::invalid_argument("terrain plane " + std::to_string(i) + ": expected [normal, point]");
    t.planes.push_back({vec3_arg(p[0], "terrain plane normal"), vec3_arg(p[1], "terrain plane point")});
  }
  return t;
}

// One call's use of a World (World::Use): a second thread's call meanwhile gets WorldBusy (a RuntimeError).
// The wrapper takes it for the member functions bound directly.
template <class R, class... A>
auto used(const char* activity, R (World::*f)(A...)) {
  return [f, activity](World& w, A... a) -> R {
    World::Use use(w, activity);
    return (w.*f)(a...);
  };
}
template <class R, class... A>
auto used(const char* activity, R (World::*f)(A...) const) {
  return [f, activity](const World& w, A... a) -> R {
    World::Use use(w, activity);
    return (w.*f)(a...);
  };
}

void check_signals() {
  py::gil_scoped_acquire gil;
  if (PyErr_CheckSignals() != 0) throw py::error_already_set();
}

}  // namespace

void expose_world(py::module_& m) {
  m.def("terrain_height",
        [](double ground_height, const std::vector<std::vector<std::vector<double>>>& boxes,
           const std::vector<std::vector<std::vector<double>>>& planes, double x, double z) {
          const Terrain t = terrain_arg(ground_height, boxes, planes);
          t.validate();
          return t.height_at(x, z);
        },
        py::arg("ground_height"), py::arg("boxes"), py::arg("planes"), py::arg("x"), py::arg("z"),
        "The top of this terrain (World.set_terrain's arguments) at (x, z), m.");
  py::class_<World>(m, "World", "One physics engine with its characters (the C++ core; see locotest.World).")
      .def(py::init([](const std::string& engine, double dt, const py::dict& options, int threads, bool shared) {
             WorldLayout layout;
             layout.threads = threads;
             layout.shared = shared;
             return std::make_unique<World>(engine, dt, bindings::options_from_py(options), layout);
           }),
           py::arg("engine"), py::arg("dt"), py::arg("options") = py::dict(), py::arg("threads") = 0,
           py::arg("shared") = false)
      .def_property_readonly("threads", &World::threads, "Threads that step independent characters.")
      .def_property_readonly("shared", &World::shared, "Whether all characters share one engine world.")
      .def_property_readonly("engine", &World::engine_name)
      .def_property_readonly("dt", &World::dt)
      .def_property_readonly("time", used("reading its state", &World::time))
      .def_property_readonly("steps_taken", used("reading its state", &World::steps_taken))
      .def_property_readonly("options", [](const World& w) { return bindings::options_to_py(w.options()); })
      .def_property_readonly("joint_drive", &World::joint_drive,
                             "What the engine's own implicit joint drive is (hold_pose(pd=\"engine\")), \"\" "
                             "when it has none (docs/engines.md).")
      .def_property_readonly("engine_info", [](const World& w) {
        const EngineInfo& i = w.engine_info();
        py::dict d;
        d["name"] = i.name;
        d["library"] = i.library;
        d["solver"] = i.solver;
        d["precision"] = i.precision;
        return d;
      })
      .def_property("max_speed", used("reading its state", &World::get_max_speed),
                    used("changing a setting", &World::set_max_speed),
                    "A body faster than this (m/s) counts as a blow-up: a finite speed in (0, 1e12].")
      .def_property("fall_height", used("reading its state", &World::get_fall_height),
                    used("changing a setting", &World::set_fall_height),
                    "A root CM below this height (m) above the terrain under it counts as a fall.")
      .def_property_readonly("n_characters", used("reading its state", &World::n_characters))
      .def("set_terrain",
           [](World& w, double ground_height, const std::vector<std::vector<std::vector<double>>>& boxes,
              const std::vector<std::vector<std::vector<double>>>& planes) {
             World::Use use(w, "changing its terrain");
             w.set_terrain(terrain_arg(ground_height, boxes, planes));
           },
           py::arg("ground_height"), py::arg("boxes"), py::arg("planes"),
           "Static terrain for every engine world of this World, before the first character: boxes as [centre "
           "(3), quaternion w, x, y, z, size (3) full lengths], half-spaces as [normal (3), point (3)], m.")
      .def("terrain_height",
           [](const World& w, double x, double z) {
             World::Use use(w, "reading its state");
             return w.terrain().height_at(x, z);
           },
           py::arg("x"), py::arg("z"), "The top of the terrain (the ground included) at (x, z), m.")
      .def("add_character",
           [](World& w, const std::string& path, std::optional<std::vector<double>> position, double heading,
              bool use_start_state, std::optional<std::vector<double>> offset) {
             World::Use use(w, "adding a character");
             std::optional<Vec3> p;
             if (position) p = vec3_arg(*position, "position");
             return w.add_character(load_character(path), p, heading, use_start_state,
                                    offset ? vec3_arg(*offset, "offset") : Vec3::Zero());
           },
           py::arg("path"), py::arg("position") = py::none(), py::arg("heading") = 0.0,
           py::arg("use_start_state") = true, py::arg("offset") = py::none())
      .def("set_controller",
           [](World& w, int c, const std::string& path) {
             World::Use use(w, "setting a controller");
             w.set_controller(c, load_controller(path));
           },
           py::arg("character"), py::arg("path"))
      .def("set_pd_mode",
           [](World& w, int c, const std::string& mode) {
             World::Use use(w, "setting a PD mode");
             w.set_pd_mode(c, parse_pd_mode(mode));
           },
           py::arg("character"), py::arg("mode"),
           "The PD mode of the character's controller: 'explicit', 'stable' or 'engine' (docs/controller.md#pd-modes).")
      .def("pd_mode", [](const World& w, int c) { return std::string(pd_mode_name(w.pd_mode(c))); },
           py::arg("character"))
      .def("set_controller_text",
           [](World& w, int c, const std::string& text, const std::string& source) {
             World::Use use(w, "setting a controller");
             w.set_controller(c, parse_controller(text, source));
           },
           py::arg("character"), py::arg("text"), py::arg("source"),
           "Gives the character a controller parsed from JSON text; `source` names it in error messages.")
      .def("reset",
           [](World& w) {
             World::Use use(w, "resetting");
             w.reset();
           },
           "Back to time 0 with the same characters, start poses and controllers (World::reset).")
      .def("pushes",
           [](const World& w) {
             World::Use use(w, "reading its state");
             py::list out;
             for (const PushRecord& p : w.pushes()) out.append(bindings::push_dict(p));
             return out;
           },
           "The pushes since the start or the last reset: dicts of character, body (name), force, torque, start, "
           "duration.")
      .def("character_model",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
             return model_to_dict(w.character(c).model);
           },
           py::arg("character"), "The character's model as loaded, as the dict locotest._core.character_model gives.")
      .def("controller",
           [](World& w, int c) -> std::optional<ControllerHandle> {
             World::Use use(w, "reading its state");
             if (!w.controller(c)) return std::nullopt;
             return ControllerHandle(w, c);
           },
           py::arg("character"), py::keep_alive<0, 1>(),
           "The character's WalkController, or None. The handle follows this controller only: after "
           "set_controller it raises (take a new one).")
      .def("step",
           [](World& w, long n) {
             // the GIL goes first and comes back last: a reader of a recording on another thread never sees the
             // world held while this thread waits for the GIL
             py::gil_scoped_release nogil;
             World::Use use(w, "stepping");
             w.step(n, check_signals, 2000);
           },
           py::arg("n") = 1, "Advance n fixed steps of dt seconds (in C++, without the GIL).")
      .def("run",
           [](World& w, double seconds, bool stop_on_fall) {
             // the GIL goes first and comes back last: a reader of a recording on another thread never sees the
             // world held while this thread waits for the GIL
             py::gil_scoped_release nogil;
             World::Use use(w, "stepping");
             return w.run(seconds, stop_on_fall, check_signals, 2000);
           },
           py::arg("seconds"), py::arg("stop_on_fall") = false)
      .def("fix_root", used("changing a character", &World::fix_root), py::arg("character"), py::arg("fixed") = true)
      .def("hold_pose",
           [](World& w, int c, double frequency, double damping_ratio, const std::string& pd,
              std::optional<py::array_t<double, py::array::c_style | py::array::forcecast>> targets) {
             std::vector<Quat> q;
             if (targets) {
               if (targets->ndim() != 2 || targets->shape(1) != 4)
                 throw std::invalid_argument("hold_pose: targets must have shape (n_joints, 4), quaternions w, x, y, z");
               auto r = targets->unchecked<2>();
               for (py::ssize_t i = 0; i < r.shape(0); ++i) {
                 const Quat t(r(i, 0), r(i, 1), r(i, 2), r(i, 3));
                 if (!t.coeffs().allFinite() || !(t.norm() > 1e-6))
                   throw std::invalid_argument("hold_pose: target " + std::to_string(i) +
                                               " is not a finite non-zero quaternion");
                 q.push_back(t.normalized());
               }
             }
             World::Use use(w, "changing a character");
             w.hold_pose(c, frequency, damping_ratio, q, pd);
           },
           py::arg("character"), py::arg("frequency") = 30.0, py::arg("damping_ratio") = 1.0,
           py::arg("pd") = "explicit", py::arg("targets") = py::none(),
           "Holds every joint at the identity pose (or at targets, (n_joints, 4) child-in-parent rotations "
           "w, x, y, z) with a PD sized to the inertia it carries (kp = I w^2, "
           "kd = 2 zeta I w). pd=\"explicit\" adds that torque each step (kd capped at 0.25 I_body / dt, the "
           "explicit PD's stability bound); pd=\"engine\" hands the same targets and gains to the engine's own "
           "implicit joint drive each step (docs/engines.md), kd uncapped; ValueError for another pd or an engine "
           "without a drive.")
      .def("release_pose", used("changing a character", &World::release_pose), py::arg("character"))
      .def("set_joint_torques",
           [](World& w, int c, std::optional<py::array_t<double, py::array::c_style | py::array::forcecast>> tau) {
             World::Use use(w, "changing a character");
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
             World::Use use(w, "changing a character");
             if (st.ndim() != 2 || st.shape(1) != 13)
               throw std::invalid_argument("states must have shape (n_bodies, 13)");
             auto r = st.unchecked<2>();
             std::vector<BodyState> b(size_t(r.shape(0)));
             for (size_t i = 0; i < b.size(); ++i) {
               const auto k = py::ssize_t(i);
               b[i].position = Vec3(r(k, 0), r(k, 1), r(k, 2));
               const Quat q(r(k, 3), r(k, 4), r(k, 5), r(k, 6));
               // normalised here; one of (almost) zero length or not finite goes as it is, for World::set_state to
               // refuse with the body named
               const double qn = q.norm();
               b[i].orientation = std::isfinite(qn) && qn > 1e-6 ? Quat(q.coeffs() / qn) : q;
               b[i].velocity = Vec3(r(k, 7), r(k, 8), r(k, 9));
               b[i].angular_velocity = Vec3(r(k, 10), r(k, 11), r(k, 12));
             }
             w.set_state(c, b);
           },
           py::arg("character"), py::arg("states"))
      .def("push",
           [](World& w, int c, int body, const std::vector<double>& f, const std::vector<double>& t, double dur) {
             World::Use use(w, "changing a character");
             w.push(c, body, vec3_arg(f, "force"), vec3_arg(t, "torque"), dur);
           },
           py::arg("character"), py::arg("body"), py::arg("force"), py::arg("torque"), py::arg("duration"))
      .def("capture_torques", used("changing a character", &World::capture_torques), py::arg("character"), py::arg("steps"),
           "Records the joint torques applied in each of the next `steps` steps.")
      .def("captured_torques",
           [](const World& w, int c) {
             World::Use use(w, "reading its state");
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
             World::Use use(w, "changing a character");
             if (a.ndim() != 3 || a.shape(2) != 3) throw std::invalid_argument("torques must have shape (steps, joints, 3)");
             std::vector<Vec3> t(size_t(a.shape(0) * a.shape(1)));
             const double* p = a.data();
             for (size_t i = 0; i < t.size(); ++i) t[i] = Vec3(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
             w.replay_torques(c, std::move(t));
           },
           py::arg("character"), py::arg("torques"),
           "Applies these (steps, joints, 3) torques, one row per step, instead of the character's own.")
      .def("fallen", used("reading its state", &World::fallen), py::arg("character"))
      .def("fall_time", used("reading its state", &World::fall_time), py::arg("character"))
      .def("state_hash", used("reading its state", &World::state_hash));

  m.def("step_worlds",
        [](const std::vector<World*>& worlds, long n, int threads) {
          py::gil_scoped_release nogil;
          step_worlds(worlds, n, threads, check_signals, 2000);
        },
        py::arg("worlds"), py::arg("n"), py::arg("threads") = 0,
        "Steps independent worlds n steps each on up to `threads` threads (0 = every core), without the GIL; "
        "each World at most once, Ctrl-C honoured every 2000 steps.");
}

}  // namespace locotest
