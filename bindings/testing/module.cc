// locotest._testing: hooks for the tests, apart from the shipped locotest._core. The golden-instant replay,
// a controller driven with explicit body states, the controller's building blocks, the controller-file
// loader, and a look at the styles a World shares. Built with LOCOTEST_BUILD_TESTING (cmake/LocotestTesting.cmake).
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <memory>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "locotest/controller/control_math.h"
#include "locotest/controller/controller_spec.h"
#include "locotest/controller/trajectory.h"
#include "locotest/controller/walk_controller.h"
#include "locotest/core/character_model.h"
#include "locotest/core/contact.h"
#include "locotest/core/reduced_model.h"
#include "locotest/testing/golden.h"
#include "locotest/world.h"

namespace py = pybind11;

namespace locotest {
namespace {

using V3 = std::array<double, 3>;
using Q4 = std::array<double, 4>;
using BodyRow = std::array<double, 13>;                 // position, quaternion wxyz, velocity, angular velocity
using ContactRow = std::tuple<int, V3, V3>;             // body index, point, force

Vec3 to_vec(const V3& a) { return Vec3(a[0], a[1], a[2]); }
V3 from_vec(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
Quat to_quat(const Q4& a) { return Quat(a[0], a[1], a[2], a[3]); }
Q4 from_quat(const Quat& q) { return {q.w(), q.x(), q.y(), q.z()}; }

std::vector<Knot> to_knots(const std::vector<std::pair<double, double>>& k) {
  std::vector<Knot> out;
  for (const auto& p : k) out.push_back(Knot{p.first, p.second});
  return out;
}

py::dict summary(const ControllerSpec& s) {
  py::dict d;
  d["name"] = s.name;
  d["state_duration"] = s.state_duration;
  d["stance_hip_damping"] = s.stance_hip_damping;
  d["stance_hip_max_velocity"] = s.stance_hip_max_velocity;
  d["defaults"] = py::dict(py::arg("speed") = s.defaults.speed, py::arg("sideways_speed") = s.defaults.sideways_speed,
                           py::arg("cycle_duration") = s.defaults.cycle_duration,
                           py::arg("step_width") = s.defaults.step_width, py::arg("heading") = s.defaults.heading,
                           py::arg("step_height") = s.defaults.step_height);
  std::vector<std::string> joints;
  for (const auto& kv : s.joint_gains) joints.push_back(kv.first);
  d["gain_joints"] = joints;
  std::vector<std::string> trajectories;
  for (const auto& t : s.trajectories) trajectories.push_back(t.joint);
  d["trajectories"] = trajectories;
  return d;
}

// A controller driven from Python with explicit body states: for tests of the FSM and the behaviour layer.
class ControllerProbe {
 public:
  ControllerProbe(const std::string& character_path, const std::string& controller_path)
      : model_(load_character(character_path)), spec_(load_controller(controller_path)), ctrl_(model_, spec_) {}

  void reset(const std::vector<BodyRow>& rows) { ctrl_.reset(bodies(rows).data()); }
  std::vector<V3> compute(const std::vector<BodyRow>& rows, const std::vector<ContactRow>& contacts) {
    std::vector<Vec3> tau(ctrl_.n_joints());
    const auto c = to_contacts(contacts);
    ctrl_.compute(bodies(rows).data(), c.data(), int(c.size()), tau.data());
    std::vector<V3> out;
    for (const Vec3& t : tau) out.push_back(from_vec(t));
    return out;
  }
  void post_step(const std::vector<BodyRow>& rows, const std::vector<ContactRow>& contacts, double dt) {
    const auto c = to_contacts(contacts);
    ctrl_.post_step(bodies(rows).data(), c.data(), int(c.size()), dt);
  }
  WalkController& controller() { return ctrl_; }

 private:
  std::vector<BodyState> bodies(const std::vector<BodyRow>& rows) const {
    if (int(rows.size()) != ctrl_.n_bodies())
      throw std::invalid_argument("bodies: expected " + std::to_string(ctrl_.n_bodies()) + " rows, got " +
                                  std::to_string(rows.size()));
    std::vector<BodyState> out(rows.size());
    for (size_t i = 0; i < rows.size(); ++i) {
      const BodyRow& r = rows[i];
      out[i].position = Vec3(r[0], r[1], r[2]);
      out[i].orientation = Quat(r[3], r[4], r[5], r[6]);
      out[i].velocity = Vec3(r[7], r[8], r[9]);
      out[i].angular_velocity = Vec3(r[10], r[11], r[12]);
    }
    return out;
  }
  static std::vector<Contact> to_contacts(const std::vector<ContactRow>& rows) {
    std::vector<Contact> out;
    for (const auto& r : rows) out.push_back(Contact{std::get<0>(r), to_vec(std::get<1>(r)), to_vec(std::get<2>(r))});
    return out;
  }

  CharacterModel model_;
  ControllerSpec spec_;
  WalkController ctrl_;
};

}  // namespace
}  // namespace locotest

PYBIND11_MODULE(_testing, m) {
  using namespace locotest;
  m.doc() = "Test hooks of locotest (not part of its API): golden replay, controller probe, building blocks.";
  // the World type comes from locotest._core
  py::module_::import("locotest._core");

  m.def(
      "evaluate_controller_instant",
      [](const std::string& character_path, const std::string& controller_path, const std::string& golden_json) {
        const CharacterModel model = load_character(character_path);
        const ControllerSpec spec = load_controller(controller_path);
        return evaluate_controller_instant(model, spec, golden_json);
      },
      py::arg("character_path"), py::arg("controller_path"), py::arg("golden_json"),
      "Replays one recorded instant of the original controller (golden JSON text) and returns every\n"
      "intermediate quantity as JSON text in the golden file's layout (targets, ik, pd, torque_stages, ...).");

  // building blocks (docs/controller.md#tests)
  using KnotList = std::vector<std::pair<double, double>>;
  m.def("_catmull_rom", [](const KnotList& k, double t) { return catmull_rom(to_knots(k), t); }, py::arg("knots"),
        py::arg("t"));
  m.def("_linear_interp", [](const KnotList& k, double t) { return linear_interp(to_knots(k), t); }, py::arg("knots"),
        py::arg("t"));
  m.def("_fuzzy_range", &fuzzy_range, py::arg("x"), py::arg("a"), py::arg("b"), py::arg("c"), py::arg("e"));
  m.def(
      "_heading",
      [](const Q4& q) { return std::make_pair(from_quat(heading_of(to_quat(q))), heading_angle(to_quat(q))); },
      py::arg("q_wxyz"), "(heading quaternion wxyz, heading angle) of an orientation.");
  m.def("_ip_step", [](const V3& v, double h) { return from_vec(ip_step(to_vec(v), h)); }, py::arg("v"), py::arg("h"));
  m.def(
      "_two_link_ik",
      [](const V3& hip, const V3& target, const V3& normal, const V3& thigh, const V3& shin, const V3& knee_axis) {
        Quat qh, qk;
        Vec3 knee;
        two_link_ik(to_vec(hip), to_vec(target), to_vec(normal), to_vec(thigh), to_vec(shin), to_vec(knee_axis), &qh,
                    &qk, &knee);
        return std::make_tuple(from_quat(qh), from_quat(qk), from_vec(knee));
      },
      py::arg("hip"), py::arg("target"), py::arg("normal"), py::arg("thigh"), py::arg("shin"), py::arg("knee_axis"),
      "(q_hip wxyz, q_knee wxyz, knee position).");
  m.def(
      "_pd_torque",
      [](const Q4& q_r, const Q4& q_d, const V3& omega_r, const V3& omega_d, double kp, double kd, double torque_limit,
         const V3& scale, double strength) {
        PdGains g{kp, kd, torque_limit, to_vec(scale)};
        return from_vec(pd_torque(to_quat(q_r), to_quat(q_d), to_vec(omega_r), to_vec(omega_d), g, strength));
      },
      py::arg("q_r"), py::arg("q_d"), py::arg("omega_r"), py::arg("omega_d"), py::arg("kp"), py::arg("kd"),
      py::arg("torque_limit"), py::arg("scale") = V3{1, 1, 1}, py::arg("strength") = 1.0,
      "Joint torque in the parent frame (joint convention).");
  m.def(
      "_pd_batch",
      [](const std::vector<Q4>& parent, const std::vector<Q4>& child, const std::vector<Q4>& q_d,
         const std::vector<V3>& omega_world, const std::vector<V3>& omega_d_child, const std::vector<double>& kp,
         const std::vector<double>& kd, const std::vector<double>& torque_limit, const std::vector<V3>& scale,
         const std::vector<double>& strength) {
        const size_t n = parent.size();
        for (size_t k : {child.size(), q_d.size(), omega_world.size(), omega_d_child.size(), kp.size(), kd.size(),
                         torque_limit.size(), scale.size(), strength.size()})
          if (k != n) throw std::invalid_argument("_pd_batch: every argument needs one entry per joint");
        std::vector<PdGains> gains(n);
        for (size_t j = 0; j < n; ++j) gains[j] = PdGains{kp[j], kd[j], torque_limit[j], to_vec(scale[j])};
        JointBatch batch(gains, std::vector<Vec3>(n, Vec3::Zero()));
        for (size_t j = 0; j < n; ++j)
          batch.set_pd_inputs(int(j), to_quat(parent[j]), to_quat(child[j]), to_quat(q_d[j]), to_vec(omega_world[j]),
                              to_vec(omega_d_child[j]), strength[j]);
        batch.pd();
        std::vector<V3> out(n);
        for (size_t j = 0; j < n; ++j) out[j] = from_vec(batch.pd_torque(int(j)));
        return out;
      },
      py::arg("parent"), py::arg("child"), py::arg("q_d"), py::arg("omega_world"), py::arg("omega_d_child"),
      py::arg("kp"), py::arg("kd"), py::arg("torque_limit"), py::arg("scale"), py::arg("strength"),
      "The controller's batched PD law over joints: world torques from world orientations (wxyz), the desired\n"
      "child-in-parent rotation, the world relative angular velocity and the desired one in the child frame.");

  // controller files
  m.def(
      "_reduced_dynamics",
      [](const std::string& character_path, const std::vector<BodyRow>& rows) {
        const CharacterModel model = load_character(character_path);
        if (rows.size() != model.bodies.size()) throw std::invalid_argument("one state row per body expected");
        std::vector<BodyState> st(rows.size());
        for (size_t b = 0; b < rows.size(); ++b) {
          const BodyRow& r = rows[b];
          st[b].position = Vec3(r[0], r[1], r[2]);
          st[b].orientation = Quat(r[3], r[4], r[5], r[6]).normalized();
          st[b].velocity = Vec3(r[7], r[8], r[9]);
          st[b].angular_velocity = Vec3(r[10], r[11], r[12]);
        }
        const ReducedModelLayout layout(model);
        ReducedDynamics dyn(layout);
        dyn.update(st.data());
        const int n = dyn.n_dofs();
        std::vector<std::vector<double>> M(static_cast<size_t>(n), std::vector<double>(static_cast<size_t>(n)));
        std::vector<double> C(static_cast<size_t>(n));
        for (int i = 0; i < n; ++i) {
          C[size_t(i)] = dyn.bias()[i];
          for (int k = 0; k < n; ++k) M[size_t(i)][size_t(k)] = dyn.mass_matrix()(i, k);
        }
        // per body: the 6 x n Jacobian (angular rows, then linear)
        std::vector<std::vector<std::vector<double>>> J(model.bodies.size(),
                                                        std::vector<std::vector<double>>(6, std::vector<double>(static_cast<size_t>(n))));
        for (size_t b = 0; b < model.bodies.size(); ++b) {
          const auto Ja = dyn.angular_jacobian(int(b));
          const auto Jl = dyn.linear_jacobian(int(b));
          for (int r = 0; r < 3; ++r)
            for (int k = 0; k < n; ++k) J[b][size_t(r)][size_t(k)] = Ja(r, k), J[b][size_t(3 + r)][size_t(k)] = Jl(r, k);
        }
        std::vector<int> dof_joint;
        for (const auto& d : layout.dofs) dof_joint.push_back(d.joint);
        // per body: its acceleration when every qdd is zero (angular, then CM linear), world frame
        std::vector<std::array<double, 6>> bias_acc;
        for (size_t b = 0; b < model.bodies.size(); ++b) {
          const Vec3& a = dyn.bias_angular_acceleration(int(b));
          const Vec3& l = dyn.bias_linear_acceleration(int(b));
          bias_acc.push_back({a.x(), a.y(), a.z(), l.x(), l.y(), l.z()});
        }
        py::dict out;
        out["M"] = M;
        out["C"] = C;
        out["J"] = J;
        out["dof_joint"] = dof_joint;
        out["bias_acceleration"] = bias_acc;
        return out;
      },
      py::arg("character_path"), py::arg("states"),
      "The reduced model's M, C and body Jacobians at these body states (core/reduced_model.h).");
  m.def("_load_controller", [](const std::string& path) { return summary(load_controller(path)); }, py::arg("path"));
  m.def(
      "_parse_controller",
      [](const std::string& text, const std::string& source) { return summary(parse_controller(text, source)); },
      py::arg("json_text"), py::arg("source") = "<text>");
  m.def(
      "_bind_controller",
      [](const std::string& character_path, const std::string& json_text) {
        const CharacterModel model = load_character(character_path);
        WalkController ctrl(model, parse_controller(json_text, "<text>"));
        return ctrl.n_joints();
      },
      py::arg("character_path"), py::arg("json_text"),
      "Builds a WalkController from a character file and controller JSON text (validation only); returns n_joints.");

  py::class_<ControllerProbe>(m, "_ControllerProbe")
      .def(py::init<const std::string&, const std::string&>(), py::arg("character_path"), py::arg("controller_path"))
      .def("reset", &ControllerProbe::reset, py::arg("bodies"))
      .def("compute", &ControllerProbe::compute, py::arg("bodies"), py::arg("contacts"))
      .def("post_step", &ControllerProbe::post_step, py::arg("bodies"), py::arg("contacts"), py::arg("dt"))
      .def_property("speed", [](ControllerProbe& p) { return p.controller().speed(); },
                    [](ControllerProbe& p, double v) { p.controller().set_speed(v); })
      .def_property("heading", [](ControllerProbe& p) { return p.controller().heading(); },
                    [](ControllerProbe& p, double v) { p.controller().set_heading(v); })
      .def_property("step_width", [](ControllerProbe& p) { return p.controller().step_width(); },
                    [](ControllerProbe& p, double v) { p.controller().set_step_width(v); })
      .def_property("cycle_duration", [](ControllerProbe& p) { return p.controller().cycle_duration(); },
                    [](ControllerProbe& p, double v) { p.controller().set_cycle_duration(v); })
      .def_property_readonly("phase", [](ControllerProbe& p) { return p.controller().phase(); })
      .def_property_readonly("stance", [](ControllerProbe& p) { return p.controller().stance(); })
      .def_property_readonly("cycle", [](ControllerProbe& p) { return p.controller().cycle(); })
      .def_property_readonly("state_duration", [](ControllerProbe& p) { return p.controller().state_duration(); })
      .def_property_readonly("heading_now", [](ControllerProbe& p) { return p.controller().heading_now(); })
      .def_property_readonly("desired_heading", [](ControllerProbe& p) { return p.controller().desired_heading(); })
      .def_property_readonly("turning", [](ControllerProbe& p) { return p.controller().turning(); });

  m.def(
      "_traced_steps",
      [](World& w, int c, int n) {
        WalkController* ctrl = w.controller(c);
        if (!ctrl) throw std::invalid_argument("_traced_steps: the character needs a controller");
        if (n < 0 || n > 100000) throw std::invalid_argument("_traced_steps: n must be in [0, 100000]");
        WalkControllerTrace t;
        ctrl->set_trace(&t);
        py::list out;
        try {
          for (int i = 0; i < n; ++i) {
            w.step(1);
            py::dict d;
            d["phase"] = t.phase_used;
            d["unplanned_height"] = t.unplanned_height;
            d["unplanned_probe"] = from_vec(t.unplanned_probe);
            d["panic_height"] = t.panic_height;
            d["height_curve_value"] = t.height_curve_value;
            d["target_now_world"] = from_vec(t.target_now_world);
            d["style_delta"] = from_vec(t.style_delta);
            d["terrain_lean"] = t.terrain_lean;
            d["slope_force"] = t.slope_force;
            out.append(d);
          }
        } catch (...) {
          ctrl->set_trace(nullptr);
          throw;
        }
        ctrl->set_trace(nullptr);
        return out;
      },
      py::arg("world"), py::arg("character"), py::arg("n"),
      "Steps a locotest._core.World n times with a trace on character c's controller; per step, what it traced\n"
      "of the swing-foot target and the terrain terms (unplanned_height, unplanned_probe, ...).");

  m.def(
      "_shares_compiled_style",
      [](World& w, int a, int b) {
        const WalkController* ca = w.controller(a);
        const WalkController* cb = w.controller(b);
        if (!ca || !cb) throw std::invalid_argument("_shares_compiled_style: both characters need a controller");
        return ca->style().get() == cb->style().get();
      },
      py::arg("world"), py::arg("a"), py::arg("b"),
      "Whether the controllers of characters a and b of a locotest._core.World share one compiled style.");
}
