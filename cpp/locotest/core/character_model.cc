#include "locotest/core/character_model.h"

#include <fstream>
#include <map>
#include <sstream>

#include "locotest/core/spec_json.h"

namespace locotest {

std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(utf8_safe(path) + ": cannot open file");
  // a huge file is refused before it is read
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size > std::streamoff(kMaxFileBytes))
    throw std::invalid_argument(utf8_safe(path) + ": " + std::to_string(size) + " bytes, longer than the " +
                                std::to_string(kMaxFileBytes) + " a data file may hold");
  in.clear();
  in.seekg(0, std::ios::beg);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int CharacterModel::body_index(const std::string& n) const {
  for (size_t i = 0; i < bodies.size(); ++i)
    if (bodies[i].name == n) return int(i);
  return -1;
}

int foot_of(const CharacterModel& m, int body) {
  if (body < 0 || size_t(body) >= m.bodies.size())
    throw std::out_of_range("foot_of: body index " + std::to_string(body) + " out of range (character '" + m.name +
                            "' has " + std::to_string(m.bodies.size()) + " bodies)");
  // walk up the tree to a foot; at most one body per level
  int b = body;
  for (size_t level = 0; b >= 0 && level <= m.bodies.size(); ++level) {
    for (int side = 0; side < 2; ++side)
      if (m.bodies[size_t(b)].name == kFootBodies[side]) return side;
    const int pj = m.bodies[size_t(b)].parent_joint;
    b = pj < 0 ? -1 : m.joints[size_t(pj)].parent;
  }
  return -1;
}

std::vector<int> foot_sides(const CharacterModel& m) {
  std::vector<int> out(m.bodies.size());
  for (size_t b = 0; b < m.bodies.size(); ++b) out[b] = foot_of(m, int(b));
  return out;
}

int CharacterModel::joint_index(const std::string& n) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == n) return int(i);
  return -1;
}

double CharacterModel::total_mass() const {
  double m = 0;
  for (const auto& b : bodies) m += b.mass;
  return m;
}

std::vector<int> CharacterModel::breadth_first_joints() const {
  std::vector<int> order, frontier{root};
  while (!frontier.empty()) {
    std::vector<int> next;
    for (int body : frontier)
      for (size_t j = 0; j < joints.size(); ++j)
        if (joints[j].parent == body) {
          order.push_back(int(j));
          next.push_back(joints[j].child);
        }
    frontier.swap(next);
  }
  return order;
}

std::vector<BodyState> CharacterModel::identity_pose(const Vec3& root_position, double heading) const {
  const Quat h = axis_angle(heading, Vec3::UnitY());
  std::vector<BodyState> out(bodies.size());
  const Vec3 r0 = bodies[root].position;
  for (size_t i = 0; i < bodies.size(); ++i) {
    out[i].position = root_position + rotate(h, bodies[i].position - r0);
    out[i].orientation = h;
  }
  return out;
}

std::vector<BodyState> CharacterModel::pose_from_state(const ReducedState& s) const {
  std::vector<BodyState> out(bodies.size());
  BodyState& r = out[root];
  r.position = s.root_position;
  // re-head the root: Q(psi0, y) * heading(q)^-1, applied to the orientation and both velocities
  const Quat fix = axis_angle(s.heading, Vec3::UnitY()) * heading_of(s.root_orientation).conjugate();
  r.orientation = (fix * s.root_orientation).normalized();
  r.velocity = rotate(fix, s.root_velocity);
  r.angular_velocity = rotate(fix, s.root_angular_velocity);
  for (int j : breadth_first_joints()) {
    const Joint& jt = joints[j];
    const BodyState& p = out[jt.parent];
    BodyState& c = out[jt.child];
    c.orientation = (p.orientation * s.joint_rotation[j]).normalized();
    c.angular_velocity = p.angular_velocity + rotate(p.orientation, s.joint_angular_velocity[j]);
    const Vec3 joint_w = p.position + rotate(p.orientation, jt.anchor_parent);
    c.position = joint_w - rotate(c.orientation, jt.anchor_child);
    c.velocity = p.velocity + p.angular_velocity.cross(c.position - p.position) +
                 (c.angular_velocity - p.angular_velocity).cross(c.position - joint_w);
  }
  return out;
}

BallStops ball_stops(const Joint& j, const CharacterQuirks& quirks) {
  BallStops s;
  s.axis[0] = j.limit_swing1;
  s.axis[1] = {j.limit_swing2.lo, quirks.ball_swing2_high_from_swing1 ? j.limit_swing1.hi : j.limit_swing2.hi};
  s.axis[2] = j.limit_twist;
  return s;
}

double lowest_shape_point(const Body& body, const BodyState& st) {
  double low = st.position.y();
  bool any = false;
  auto take = [&](double y) {
    low = any ? std::min(low, y) : y;
    any = true;
  };
  for (const Shape& s : body.shapes) {
    switch (s.type) {
      case ShapeType::kCapsule:
        take(std::min(rotate(st.orientation, s.p1).y(), rotate(st.orientation, s.p2).y()) + st.position.y() - s.radius);
        break;
      case ShapeType::kSphere:
        take(rotate(st.orientation, s.center).y() + st.position.y() - s.radius);
        break;
      case ShapeType::kBox:
        for (int k = 0; k < 8; ++k) {
          const Vec3 corner = s.center + 0.5 * Vec3((k & 1 ? 1 : -1) * s.size.x(), (k & 2 ? 1 : -1) * s.size.y(),
                                                    (k & 4 ? 1 : -1) * s.size.z());
          take(rotate(st.orientation, corner).y() + st.position.y());
        }
        break;
    }
  }
  return low;
}

namespace {

using L = CharacterLimits;

Range read_range(const SpecNode& n) {
  auto r = n.range();
  n[0].check_in(r.first, -L::kMaxLimit, L::kMaxLimit, "a joint limit (rad)");
  n[1].check_in(r.second, -L::kMaxLimit, L::kMaxLimit, "a joint limit (rad)");
  return {r.first, r.second};
}

Vec3 point(const SpecNode& n) { return n.vec3_within(L::kMaxCoordinate, "a coordinate (m)"); }

double size(const SpecNode& n, double v) {
  n.check_in(v, L::kMinSize, L::kMaxSize, "a size (m)");
  return v;
}

// a body or joint name: engines name their own objects after it (MuJoCo as "c<i>/<name>", C strings), so no
// control character, no '/', and a bounded length
std::string read_name(const SpecNode& n) {
  const std::string name = n.str();
  if (name.empty()) n.fail("expected a non-empty name");
  if (name.size() > L::kMaxNameBytes)
    n.fail("expected a name of at most " + std::to_string(L::kMaxNameBytes) + " bytes, got " + std::to_string(name.size()));
  for (unsigned char ch : name)
    if (ch < 0x20 || ch == 0x7f || ch == '/')
      n.fail("expected a name without control characters or '/', got \"" + utf8_prefix(name, 60) + "\"");
  return name;
}

// friction, restitution and contact softness, as every engine can take them
void read_surface(const SpecNode& n, double* friction, double* restitution, double* cfm, double* erp) {
  *friction = n["friction"].non_negative();
  n["friction"].check_in(*friction, 0, L::kMaxFriction, "a friction coefficient");
  *restitution = n["restitution"].non_negative();
  n["restitution"].check_in(*restitution, 0, 1, "a restitution");
  *cfm = n["contact_cfm"].positive();
  n["contact_cfm"].check_in(*cfm, 0, 1, "a constraint force mixing");
  *erp = n["contact_erp"].positive();
  n["contact_erp"].check_in(*erp, 0, 1, "an error reduction parameter");
}

Shape read_shape(const SpecNode& n) {
  Shape s;
  const std::string type = n["type"].str();
  if (type == "capsule") {
    n.only_keys({"type", "p1", "p2", "radius"});
    s.type = ShapeType::kCapsule;
    s.p1 = point(n["p1"]);
    s.p2 = point(n["p2"]);
    s.radius = size(n["radius"], n["radius"].positive());
    s.center = 0.5 * (s.p1 + s.p2);
    if ((s.p2 - s.p1).norm() < 1e-9) n["p2"].fail("expected a capsule segment of non-zero length");
  } else if (type == "box") {
    n.only_keys({"type", "center", "size"});
    s.type = ShapeType::kBox;
    s.center = point(n["center"]);
    s.size = n["size"].vec3();
    if (!(s.size.minCoeff() > 0)) n["size"].fail("expected three positive box lengths");
    for (int k = 0; k < 3; ++k) size(n["size"][size_t(k)], s.size[k]);
  } else if (type == "sphere") {
    n.only_keys({"type", "center", "radius"});
    s.type = ShapeType::kSphere;
    s.center = point(n["center"]);
    s.radius = size(n["radius"], n["radius"].positive());
  } else {
    n["type"].fail("unknown shape type '" + type + "'; expected capsule, box or sphere");
  }
  return s;
}

}  // namespace

CharacterModel parse_character(const std::string& text, const std::string& source) {
  const nlohmann::json doc = parse_json_text(text, source);
  SpecNode top(doc, source, "");
  top.only_keys({"format", "version", "name", "description", "root", "root_position", "height", "quirks",
                 "ground", "bodies", "joints", "start_state", "generator"});
  // how a generated file was made (locotest.make_character): read by the Python layer, only its shape here
  if (top.has("generator")) top["generator"].only_keys({"parameters", "reference_mass", "version"});
  if (top["format"].str() != "locotest-character") top["format"].fail("expected \"locotest-character\"");
  if (top["version"].number() != 1) top["version"].fail("expected 1 (the only version this build reads)");

  CharacterModel m;
  m.fingerprint = text_fingerprint(text);
  m.source = source;
  m.name = top["name"].str();
  m.height = top["height"].positive();
  top["height"].check_in(m.height, L::kMinHeight, L::kMaxHeight, "a height (m)");

  if (top.has("quirks")) {
    SpecNode q = top["quirks"];
    q.only_keys({"ball_swing2_high_from_swing1", "universal_axes_reversed"});
    if (q.has("ball_swing2_high_from_swing1"))
      m.quirks.ball_swing2_high_from_swing1 = q["ball_swing2_high_from_swing1"].boolean();
    if (q.has("universal_axes_reversed")) m.quirks.universal_axes_reversed = q["universal_axes_reversed"].boolean();
  }
  {
    SpecNode g = top["ground"];
    g.only_keys({"friction", "restitution", "contact_cfm", "contact_erp"});
    read_surface(g, &m.ground.friction, &m.ground.restitution, &m.ground.soft_cfm, &m.ground.soft_erp);
  }

  SpecNode bodies = top["bodies"];
  const size_t nb = bodies.array_size(L::kMaxBodies, "bodies");
  if (nb == 0) bodies.fail("expected at least one body");
  std::map<std::string, int> body_of;
  for (size_t i = 0; i < nb; ++i) {
    SpecNode b = bodies[i];
    b.only_keys({"name", "mass", "inertia", "position", "friction", "restitution", "contact_cfm", "contact_erp",
                 "shapes"});
    Body body;
    body.name = read_name(b["name"]);
    if (body_of.count(body.name)) b["name"].fail("duplicate body name '" + body.name + "'");
    body.mass = b["mass"].positive();
    b["mass"].check_in(body.mass, L::kMinMass, L::kMaxMass, "a mass (kg)");
    body.inertia = b["inertia"].vec3();
    const Vec3& I = body.inertia;
    if (!(I.minCoeff() > 0)) b["inertia"].fail("expected three positive principal moments");
    for (int k = 0; k < 3; ++k)
      b["inertia"][size_t(k)].check_in(I[k], L::kMinInertia, L::kMaxInertia, "a principal moment (kg m^2)");
    // principal moments of a real body obey the triangle inequality
    if (I.x() + I.y() < I.z() * (1 - 1e-9) || I.y() + I.z() < I.x() * (1 - 1e-9) ||
        I.z() + I.x() < I.y() * (1 - 1e-9))
      b["inertia"].fail("principal moments violate the triangle inequality (no rigid body has them)");
    body.position = point(b["position"]);
    read_surface(b, &body.friction, &body.restitution, &body.soft_cfm, &body.soft_erp);
    SpecNode shapes = b["shapes"];
    const size_t ns = shapes.array_size(L::kMaxShapesPerBody, "shapes");
    for (size_t k = 0; k < ns; ++k) body.shapes.push_back(read_shape(shapes[k]));
    body_of[body.name] = int(i);
    m.bodies.push_back(std::move(body));
  }
  {
    const std::string root = top["root"].str();
    auto it = body_of.find(root);
    if (it == body_of.end()) top["root"].fail("names no body: '" + root + "'");
    m.root = it->second;
  }

  SpecNode joints = top["joints"];
  std::map<std::string, int> joint_of;
  // a tree of nb bodies has nb - 1 joints
  const size_t nj = joints.array_size(nb - 1, "joints (one fewer than the bodies)");
  for (size_t i = 0; i < nj; ++i) {
    SpecNode jn = joints[i];
    Joint j;
    j.name = read_name(jn["name"]);
    if (joint_of.count(j.name)) jn["name"].fail("duplicate joint name '" + j.name + "'");
    auto body_ref = [&](const char* key) {
      const std::string n = jn[key].str();
      auto it = body_of.find(n);
      if (it == body_of.end()) jn[key].fail("names no body: '" + n + "'");
      return it->second;
    };
    j.parent = body_ref("parent");
    j.child = body_ref("child");
    if (j.parent == j.child) jn["child"].fail("a joint cannot join a body to itself");
    if (j.child == m.root) jn["child"].fail("the root body cannot be a joint's child");
    if (m.bodies[j.child].parent_joint >= 0)
      jn["child"].fail("body '" + m.bodies[j.child].name + "' is already the child of joint '" +
                       m.joints[m.bodies[j.child].parent_joint].name + "'");
    j.anchor_parent = point(jn["anchor_parent"]);
    j.anchor_child = point(jn["anchor_child"]);
    const std::string type = jn["type"].str();
    const std::set<std::string> common{"name", "type", "parent", "child", "anchor_parent", "anchor_child"};
    auto keys = [&](std::set<std::string> extra) {
      extra.insert(common.begin(), common.end());
      jn.only_keys(extra);
    };
    if (type == "hinge") {
      keys({"axis", "limits"});
      j.type = JointType::kHinge;
      j.axis = jn["axis"].unit_vec3();
      j.limit = read_range(jn["limits"]);
    } else if (type == "universal") {
      keys({"axis_a", "axis_b", "limits_a", "limits_b"});
      j.type = JointType::kUniversal;
      j.axis_a = jn["axis_a"].unit_vec3();
      j.axis_b = jn["axis_b"].unit_vec3();
      if (std::abs(j.axis_a.dot(j.axis_b)) > 1e-6) jn["axis_b"].fail("expected an axis perpendicular to axis_a");
      j.limit_a = read_range(jn["limits_a"]);
      j.limit_b = read_range(jn["limits_b"]);
    } else if (type == "ball") {
      keys({"swing1_axis", "twist_axis", "swing1_limits", "swing2_limits", "twist_limits", "limit_cfm", "limit_erp"});
      j.type = JointType::kBall;
      j.swing1 = jn["swing1_axis"].unit_vec3();
      j.twist = jn["twist_axis"].unit_vec3();
      if (std::abs(j.swing1.dot(j.twist)) > 1e-6)
        jn["twist_axis"].fail("expected an axis perpendicular to swing1_axis");
      j.swing2 = j.swing1.cross(j.twist).normalized();
      j.limit_swing1 = read_range(jn["swing1_limits"]);
      j.limit_swing2 = read_range(jn["swing2_limits"]);
      j.limit_twist = read_range(jn["twist_limits"]);
      j.limit_cfm = jn["limit_cfm"].positive();
      jn["limit_cfm"].check_in(j.limit_cfm, 0, 1, "a constraint force mixing");
      j.limit_erp = jn["limit_erp"].positive();
      jn["limit_erp"].check_in(j.limit_erp, 0, 1, "an error reduction parameter");
    } else {
      jn["type"].fail("unknown joint type '" + type + "'; expected ball, hinge or universal");
    }
    joint_of[j.name] = int(i);
    m.bodies[j.child].parent_joint = int(i);
    m.joints.push_back(std::move(j));
  }
  // every body but the root hangs from exactly one joint, and the tree reaches every body from the root
  for (size_t i = 0; i < m.bodies.size(); ++i)
    if (int(i) != m.root && m.bodies[i].parent_joint < 0)
      joints.fail("body '" + m.bodies[i].name + "' is not the child of any joint (the character must be one tree)");
  if (m.breadth_first_joints().size() != m.joints.size())
    joints.fail("the joints do not form one tree rooted at '" + m.bodies[m.root].name + "' (a cycle?)");

  // the identity-pose positions must put every joint's two anchors in the same place
  for (size_t i = 0; i < m.joints.size(); ++i) {
    const Joint& j = m.joints[i];
    const Vec3 a = m.bodies[j.parent].position + j.anchor_parent, b = m.bodies[j.child].position + j.anchor_child;
    if ((a - b).norm() > 1e-6)
      joints[i].fail("anchors disagree with the bodies' identity-pose positions by " + std::to_string((a - b).norm()) +
                     " m");
  }
  const Vec3 root_position = top.has("root_position") ? point(top["root_position"]) : m.bodies[m.root].position;
  const Vec3 shift = root_position - m.bodies[m.root].position;
  for (auto& b : m.bodies) b.position += shift;

  if (top.has("start_state")) {
    SpecNode s = top["start_state"];
    s.only_keys({"description", "heading", "root", "joints"});
    ReducedState st;
    st.heading = s.has("heading") ? s["heading"].number_in(-L::kMaxHeading, L::kMaxHeading, "a heading (rad)") : 0.0;
    SpecNode r = s["root"];
    r.only_keys({"position", "orientation", "velocity", "angular_velocity"});
    st.root_position = point(r["position"]);
    st.root_orientation = r["orientation"].quat_wxyz();
    st.root_velocity = r["velocity"].vec3_within(L::kMaxSpeed, "a velocity (m/s)");
    st.root_angular_velocity = r["angular_velocity"].vec3_within(L::kMaxAngularSpeed, "an angular velocity (rad/s)");
    st.joint_rotation.assign(m.joints.size(), Quat::Identity());
    st.joint_angular_velocity.assign(m.joints.size(), Vec3::Zero());
    SpecNode js = s["joints"];
    if (!js.json().is_object()) js.fail("expected an object keyed by joint name");
    for (auto it = js.json().begin(); it != js.json().end(); ++it) {
      SpecNode jn = js[it.key()];
      auto f = joint_of.find(it.key());
      if (f == joint_of.end()) jn.fail("names no joint of this character");
      jn.only_keys({"rotation", "angular_velocity"});
      st.joint_rotation[f->second] = jn["rotation"].quat_wxyz();
      st.joint_angular_velocity[f->second] = jn["angular_velocity"].vec3_within(L::kMaxAngularSpeed, "an angular velocity (rad/s)");
    }
    m.start_state = st;
  }
  return m;
}

CharacterModel load_character(const std::string& path) { return parse_character(read_text_file(path), path); }

}  // namespace locotest
