#include "python_engine.h"

#include "options_convert.h"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

namespace py = pybind11;

namespace locotest {
namespace {

py::list vec(const Vec3& v) { return py::cast(std::vector<double>{v.x(), v.y(), v.z()}); }
py::list range(const Range& r) { return py::cast(std::vector<double>{r.lo, r.hi}); }

const char* shape_type(ShapeType t) {
  switch (t) {
    case ShapeType::kCapsule: return "capsule";
    case ShapeType::kBox: return "box";
    case ShapeType::kSphere: return "sphere";
  }
  return "?";
}

// rows of 13: position (3), orientation wxyz (4), linear velocity (3), angular velocity (3), world frame
void put_state(const BodyState& b, double* p) {
  p[0] = b.position.x(), p[1] = b.position.y(), p[2] = b.position.z();
  p[3] = b.orientation.w(), p[4] = b.orientation.x(), p[5] = b.orientation.y(), p[6] = b.orientation.z();
  p[7] = b.velocity.x(), p[8] = b.velocity.y(), p[9] = b.velocity.z();
  p[10] = b.angular_velocity.x(), p[11] = b.angular_velocity.y(), p[12] = b.angular_velocity.z();
}
BodyState get_state(const double* p) {
  BodyState b;
  b.position = Vec3(p[0], p[1], p[2]);
  b.orientation = Quat(p[3], p[4], p[5], p[6]);
  b.velocity = Vec3(p[7], p[8], p[9]);
  b.angular_velocity = Vec3(p[10], p[11], p[12]);
  return b;
}

class PythonEngine final : public Engine {
 public:
  PythonEngine(py::object impl, EngineInfo info, OptionMap options)
      : impl_(std::move(impl)), info_(std::move(info)), options_(std::move(options)) {}
  ~PythonEngine() override {
    py::gil_scoped_acquire gil;
    chars_.clear();
    impl_ = py::object();
  }

  const EngineInfo& info() const override { return info_; }

  OptionMap options() const override {
    py::gil_scoped_acquire gil;
    if (!py::hasattr(impl_, "options")) return options_;
    OptionMap o;
    for (auto kv : py::dict(impl_.attr("options")())) {
      const std::string k = py::str(kv.first);
      o[k] = bindings::option_from_py(kv.second, k);
    }
    return o;
  }

  int add_character(const CharacterModel& model, const std::vector<BodyState>& pose) override {
    py::gil_scoped_acquire gil;
    Char c;
    c.n_bodies = model.bodies.size();
    c.state = py::array_t<double>({py::ssize_t(c.n_bodies), py::ssize_t(13)});
    c.torques = py::array_t<double>({py::ssize_t(model.joints.size()), py::ssize_t(3)});
    for (size_t i = 0; i < pose.size(); ++i) put_state(pose[i], c.state.mutable_data(py::ssize_t(i), 0));
    const int id = py::cast<int>(impl_.attr("add_character")(model_to_dict(model), c.state));
    if (id != int(chars_.size()))
      throw std::runtime_error("Python engine '" + info_.name + "': add_character returned " + std::to_string(id) +
                               "; expected the next id, " + std::to_string(chars_.size()));
    chars_.push_back(std::move(c));
    return id;
  }

  void fix_root(int character, bool fixed) override {
    py::gil_scoped_acquire gil;
    at(character);
    impl_.attr("fix_root")(character, fixed);
  }

  void set_bodies(int character, const BodyState* in) override {
    py::gil_scoped_acquire gil;
    Char& c = at(character);
    for (size_t i = 0; i < c.n_bodies; ++i) put_state(in[i], c.state.mutable_data(py::ssize_t(i), 0));
    impl_.attr("set_bodies")(character, c.state);
  }

  void read_bodies(int character, BodyState* out) const override {
    py::gil_scoped_acquire gil;
    const Char& c = at(character);
    impl_.attr("read_bodies")(character, c.state);  // fills the (n_bodies, 13) array in place
    for (size_t i = 0; i < c.n_bodies; ++i) out[i] = get_state(c.state.data(py::ssize_t(i), 0));
  }

  void add_joint_torques(int character, const Vec3* tau) override {
    py::gil_scoped_acquire gil;
    Char& c = at(character);
    auto t = c.torques.mutable_unchecked<2>();
    for (py::ssize_t j = 0; j < t.shape(0); ++j)
      for (int k = 0; k < 3; ++k) t(j, k) = tau[j][k];
    impl_.attr("add_joint_torques")(character, c.torques);
  }

  std::string joint_drive() const override {
    py::gil_scoped_acquire gil;
    if (!py::hasattr(impl_, "set_joint_drives")) return "";
    return py::hasattr(impl_, "joint_drive") ? std::string(py::str(impl_.attr("joint_drive")()))
                                             : std::string("the Python engine's set_joint_drives");
  }

  void set_joint_drives(int character, const JointDrive* drives) override {
    py::gil_scoped_acquire gil;
    Char& c = at(character);
    if (!py::hasattr(impl_, "set_joint_drives"))
      throw std::invalid_argument("Python engine '" + info_.name +
                                  "' has no implicit joint drive (pd=\"engine\"): its object has no method "
                                  "'set_joint_drives' (see locotest.PythonEngine)");
    // (n_joints, 17): active, target w x y z, target velocity (3), kp (3), kd (3), torque limit (3)
    const py::ssize_t n = c.torques.shape(0);
    py::array_t<double> a({n, py::ssize_t(17)});
    auto r = a.mutable_unchecked<2>();
    for (py::ssize_t j = 0; j < n; ++j) {
      const JointDrive& d = drives[j];
      double row[17] = {d.active ? 1.0 : 0.0, d.target.w(), d.target.x(), d.target.y(), d.target.z()};
      for (int k = 0; k < 3; ++k) {
        row[5 + k] = d.target_velocity[k];
        row[8 + k] = d.kp[k];
        row[11 + k] = d.kd[k];
        row[14 + k] = d.torque_limit[k];
      }
      for (int k = 0; k < 17; ++k) r(j, k) = row[k];
    }
    impl_.attr("set_joint_drives")(character, a);
  }

  void add_body_wrench(int character, int body, const Vec3& force, const Vec3& torque) override {
    py::gil_scoped_acquire gil;
    at(character);
    impl_.attr("add_body_wrench")(character, body, vec(force), vec(torque));
  }

  void step(double dt) override {
    py::gil_scoped_acquire gil;
    impl_.attr("step")(dt);
    for (size_t i = 0; i < chars_.size(); ++i) {
      // (k, 7): body, contact point (3), the ground's force on the body (3), world frame
      auto a = py::array_t<double, py::array::c_style | py::array::forcecast>(impl_.attr("contacts")(int(i)));
      std::vector<Contact>& out = chars_[i].contacts;
      out.clear();
      if (a.size() == 0) continue;
      if (a.ndim() != 2 || a.shape(1) != 7)
        throw std::runtime_error("Python engine '" + info_.name + "': contacts() must return a (k, 7) array");
      auto r = a.unchecked<2>();
      for (py::ssize_t k = 0; k < r.shape(0); ++k) {
        Contact ct;
        ct.body = int(r(k, 0));
        ct.point = Vec3(r(k, 1), r(k, 2), r(k, 3));
        ct.force = Vec3(r(k, 4), r(k, 5), r(k, 6));
        out.push_back(ct);
      }
    }
  }

  const std::vector<Contact>& contacts(int character) const override { return at(character).contacts; }

  void set_terrain(const Terrain& t) override {
    py::gil_scoped_acquire gil;
    if (!py::hasattr(impl_, "set_terrain"))
      throw std::invalid_argument("Python engine '" + info_.name +
                                  "' cannot build terrain: its object has no method 'set_terrain' (see "
                                  "locotest.PythonEngine)");
    impl_.attr("set_terrain")(terrain_to_dict(t));
  }

  bool read_mass_properties(int character, double* mass, Vec3* inertia) const override {
    py::gil_scoped_acquire gil;
    const Char& c = at(character);
    if (!py::hasattr(impl_, "mass_properties")) return false;
    py::tuple t = impl_.attr("mass_properties")(character);
    auto m = py::array_t<double, py::array::c_style | py::array::forcecast>(t[0]);
    auto I = py::array_t<double, py::array::c_style | py::array::forcecast>(t[1]);
    if (size_t(m.size()) != c.n_bodies || size_t(I.size()) != 3 * c.n_bodies)
      throw std::runtime_error("Python engine '" + info_.name + "': mass_properties() must return (n,) and (n, 3)");
    for (size_t i = 0; i < c.n_bodies; ++i) {
      mass[i] = m.data()[i];
      inertia[i] = Vec3(I.data()[3 * i], I.data()[3 * i + 1], I.data()[3 * i + 2]);
    }
    return true;
  }

  int degrees_of_freedom(int character) const override {
    py::gil_scoped_acquire gil;
    at(character);
    if (!py::hasattr(impl_, "degrees_of_freedom")) return -1;
    return py::cast<int>(impl_.attr("degrees_of_freedom")(character));
  }

 private:
  struct Char {
    size_t n_bodies = 0;
    py::array_t<double> state, torques;  // reused every call: the engine reads or fills them in place
    std::vector<Contact> contacts;
  };
  const Char& at(int c) const {
    return character_record(chars_, c);
  }
  Char& at(int c) { return const_cast<Char&>(static_cast<const PythonEngine*>(this)->at(c)); }

  py::object impl_;
  EngineInfo info_;
  OptionMap options_;  // as declared and given, defaults included
  std::vector<Char> chars_;
};

}  // namespace

py::dict terrain_to_dict(const Terrain& t) {
  py::dict d;
  d["ground_height"] = t.ground_height;
  py::list boxes, planes;
  for (const TerrainBox& b : t.boxes) {
    py::dict e;
    e["center"] = vec(b.center);
    e["orientation"] = py::cast(std::vector<double>{b.orientation.w(), b.orientation.x(), b.orientation.y(),
                                                    b.orientation.z()});
    e["size"] = vec(b.size);
    boxes.append(e);
  }
  for (const TerrainPlane& p : t.planes) {
    py::dict e;
    e["normal"] = vec(p.normal);
    e["point"] = vec(p.point);
    planes.append(e);
  }
  d["boxes"] = boxes;
  d["planes"] = planes;
  return d;
}

py::dict model_to_dict(const CharacterModel& m) {
  py::dict d;
  d["name"] = m.name;
  d["root"] = m.root;
  d["height"] = m.height;
  py::list bodies;
  const std::vector<int> feet = foot_sides(m);
  for (size_t i = 0; i < m.bodies.size(); ++i) {
    const Body& b = m.bodies[i];
    py::dict e;
    e["name"] = b.name;
    e["mass"] = b.mass;
    e["inertia"] = vec(b.inertia);
    e["position"] = vec(b.position);
    e["friction"] = b.friction;
    e["restitution"] = b.restitution;
    e["soft_cfm"] = b.soft_cfm;
    e["soft_erp"] = b.soft_erp;
    e["parent_joint"] = b.parent_joint;
    e["is_foot"] = feet[i] >= 0;  // a foot or a body below one (foot_of)
    py::list shapes;
    for (const Shape& s : b.shapes) {
      py::dict sh;
      sh["type"] = shape_type(s.type);
      sh["p1"] = vec(s.p1);
      sh["p2"] = vec(s.p2);
      sh["center"] = vec(s.center);
      sh["size"] = vec(s.size);
      sh["radius"] = s.radius;
      shapes.append(sh);
    }
    e["shapes"] = shapes;
    bodies.append(e);
  }
  d["bodies"] = bodies;
  py::list joints;
  for (const Joint& j : m.joints) {
    py::dict e;
    e["name"] = j.name;
    e["type"] = j.type == JointType::kBall ? "ball" : j.type == JointType::kHinge ? "hinge" : "universal";
    e["parent"] = j.parent;
    e["child"] = j.child;
    e["anchor_parent"] = vec(j.anchor_parent);
    e["anchor_child"] = vec(j.anchor_child);
    e["axis"] = vec(j.axis);
    e["limit"] = range(j.limit);
    e["axis_a"] = vec(j.axis_a);
    e["axis_b"] = vec(j.axis_b);
    e["limit_a"] = range(j.limit_a);
    e["limit_b"] = range(j.limit_b);
    e["swing1"] = vec(j.swing1);
    e["twist"] = vec(j.twist);
    e["swing2"] = vec(j.swing2);
    e["limit_swing1"] = range(j.limit_swing1);
    e["limit_swing2"] = range(j.limit_swing2);
    e["limit_twist"] = range(j.limit_twist);
    e["limit_cfm"] = j.limit_cfm;
    e["limit_erp"] = j.limit_erp;
    if (j.type == JointType::kBall) {
      // the stops an engine enforces (the original's Euler-motor convention, its quirks applied)
      const BallStops s = ball_stops(j, m.quirks);
      py::list stops;
      for (const Range& r : s.axis) stops.append(range(r));
      e["ball_stops"] = stops;
    }
    joints.append(e);
  }
  d["joints"] = joints;
  py::dict ground;
  ground["friction"] = m.ground.friction;
  ground["restitution"] = m.ground.restitution;
  ground["soft_cfm"] = m.ground.soft_cfm;
  ground["soft_erp"] = m.ground.soft_erp;
  d["ground"] = ground;
  py::dict quirks;
  quirks["ball_swing2_high_from_swing1"] = m.quirks.ball_swing2_high_from_swing1;
  quirks["universal_axes_reversed"] = m.quirks.universal_axes_reversed;
  d["quirks"] = quirks;
  return d;
}

EngineDescription describe_python_engine(const std::string& name, py::object factory, std::vector<OptionSpec> options,
                                         const std::string& library, const std::string& solver) {
  EngineDescription d;
  d.name = name;
  d.library = library.empty() ? "Python" : library;
  d.solver = solver;
  d.options = options;
  d.concurrent = false;
  d.origin = "python";
  // the factory is a Python object held by a std::function the registry may copy or drop without the GIL
  auto held = std::shared_ptr<py::object>(new py::object(std::move(factory)), [](py::object* p) {
    py::gil_scoped_acquire gil;
    delete p;
  });
  EngineInfo info{name, d.library, solver, "double"};
  d.create = [held, options, info](const OptionMap& given) -> std::unique_ptr<Engine> {
    check_option_names(info.name, given, options);
    OptionMap full;
    for (const auto& s : options) {
      auto it = given.find(s.name);
      full[s.name] = it == given.end() ? s.default_value : checked_option_value(info.name, s, it->second);
    }
    py::gil_scoped_acquire gil;
    py::object impl = (*held)(bindings::options_to_py(full));
    for (const char* method : {"add_character", "fix_root", "set_bodies", "read_bodies", "add_joint_torques",
                               "add_body_wrench", "step", "contacts"})
      if (!py::hasattr(impl, method))
        throw std::invalid_argument("Python engine '" + info.name + "': the factory's object has no method '" +
                                    method + "' (see locotest.PythonEngine)");
    return std::make_unique<PythonEngine>(std::move(impl), info, full);
  };
  return d;
}

}  // namespace locotest
