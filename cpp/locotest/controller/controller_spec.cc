#include "locotest/controller/controller_spec.h"

#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "locotest/core/spec_json.h"

namespace locotest {
namespace {

using L = ControllerLimits;

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

// a knot list [[t, value], ...]; phase curves keep t inside [0, 1]
std::vector<Knot> read_knots(const SpecNode& n, bool phase_curve) {
  std::vector<Knot> out;
  const size_t count = n.array_size(L::kMaxKnots, "knots");
  out.reserve(count);
  for (size_t i = 0; i < count; ++i) {
    const SpecNode k = n[i];
    if (!k.json().is_array() || k.json().size() != 2)
      k.fail("expected a knot [t, value], got " + utf8_prefix(k.json().dump(), 60));
    Knot knot{k[0].number_in(-L::kMaxKnotValue, L::kMaxKnotValue, "a knot t"),
              k[1].number_in(-L::kMaxKnotValue, L::kMaxKnotValue, "a knot value")};
    if (phase_curve && (knot.t < 0.0 || knot.t > 1.0))
      k[0].fail("expected a phase in [0, 1], got " + fmt(knot.t));
    if (!out.empty() && knot.t < out.back().t)
      k[0].fail("expected knots sorted by non-decreasing t, got " + fmt(knot.t) + " after " + fmt(out.back().t));
    out.push_back(knot);
  }
  return out;
}

std::vector<Knot> read_optional_knots(const SpecNode& parent, const std::string& key, bool phase_curve) {
  if (!parent.has(key) || parent.json()[key].is_null()) return {};
  return read_knots(parent[key], phase_curve);
}

PdGains read_gains(const SpecNode& n) {
  n.only_keys({"kp", "kd", "torque_limit", "scale"});
  PdGains g;
  g.kp = n["kp"].positive();
  n["kp"].check_in(g.kp, 0, L::kMaxGain, "a gain");
  g.kd = n["kd"].positive();
  n["kd"].check_in(g.kd, 0, L::kMaxGain, "a gain");
  g.torque_limit = n["torque_limit"].positive();
  n["torque_limit"].check_in(g.torque_limit, 0, L::kMaxTorque, "a torque limit (N m)");
  g.scale = n["scale"].vec3();
  for (int i = 0; i < 3; ++i) {
    if (g.scale[i] < 0) n["scale"][size_t(i)].fail("expected a scale >= 0, got " + fmt(g.scale[i]));
    n["scale"][size_t(i)].check_in(g.scale[i], 0, L::kMaxScale, "a scale");
  }
  return g;
}

LinearFeedback read_feedback(const SpecNode& n) {
  n.only_keys({"projection_axis", "cd", "cv", "d_limits", "v_limits"});
  LinearFeedback f;
  f.projection_axis = n["projection_axis"].vec3_within(L::kMaxKnotValue, "an axis coordinate");
  f.cd = n["cd"].number_in(-L::kMaxKnotValue, L::kMaxKnotValue, "a feedback gain");
  f.cv = n["cv"].number_in(-L::kMaxKnotValue, L::kMaxKnotValue, "a feedback gain");
  auto limits = [&](const char* key, double* lo, double* hi) {
    if (!n.has(key)) return;
    std::tie(*lo, *hi) = n[key].range();
    n[key][0].check_in(*lo, -L::kMaxKnotValue, L::kMaxKnotValue, "a feedback limit");
    n[key][1].check_in(*hi, -L::kMaxKnotValue, L::kMaxKnotValue, "a feedback limit");
  };
  limits("d_limits", &f.d_min, &f.d_max);
  limits("v_limits", &f.v_min, &f.v_max);
  return f;
}

TrajectoryComponent read_component(const SpecNode& n) {
  n.only_keys({"axis", "reverse_on_stance", "base", "d_scale", "v_scale", "feedback"});
  TrajectoryComponent c;
  const SpecNode axis = n["axis"];
  c.axis = axis.vec3();
  if (std::abs(c.axis.norm() - 1.0) > 1e-9) axis.fail("expected a unit axis, got length " + fmt(c.axis.norm()));
  if (n.has("reverse_on_stance") && !n.json()["reverse_on_stance"].is_null()) {
    const SpecNode r = n["reverse_on_stance"];
    const std::string s = r.str();
    if (s == "left") c.reverse_on = ReverseOn::kLeft;
    else if (s == "right") c.reverse_on = ReverseOn::kRight;
    else r.fail("expected \"left\", \"right\" or null, got \"" + s + "\"");
  }
  c.base = read_knots(n["base"], true);
  c.d_scale = read_optional_knots(n, "d_scale", false);
  c.v_scale = read_optional_knots(n, "v_scale", false);
  if (n.has("feedback") && !n.json()["feedback"].is_null()) c.feedback = read_feedback(n["feedback"]);
  return c;
}

JointTrajectory read_trajectory(const SpecNode& n) {
  n.only_keys({"joint", "frame", "strength", "components"});
  JointTrajectory t;
  t.joint = n["joint"].str();
  if (n.has("frame")) {
    const SpecNode f = n["frame"];
    const std::string s = f.str();
    if (s == "parent") t.frame = TargetFrame::kParent;
    else if (s == "character") t.frame = TargetFrame::kCharacter;
    else f.fail("expected \"parent\" or \"character\", got \"" + s + "\"");
  }
  t.strength = read_optional_knots(n, "strength", true);
  for (size_t i = 0; i < t.strength.size(); ++i)
    if (t.strength[i].value < 0)
      n["strength"][i][1].fail("expected a strength >= 0, got " + fmt(t.strength[i].value));
  const SpecNode comps = n["components"];
  const size_t nc = comps.array_size(L::kMaxComponents, "components");
  for (size_t i = 0; i < nc; ++i) t.components.push_back(read_component(comps[i]));
  return t;
}

}  // namespace

std::string resolve_joint_name(const std::string& name, int stance) {
  const char* stance_side = stance == 0 ? "l" : "r";
  const char* swing_side = stance == 0 ? "r" : "l";
  if (name.rfind("STANCE_", 0) == 0) return stance_side + name.substr(7);
  if (name.rfind("SWING_", 0) == 0) return swing_side + name.substr(6);
  return name;
}

ControllerSpec parse_controller(const std::string& json_text, const std::string& source) {
  const nlohmann::json j = parse_json_text(json_text, source);
  const SpecNode top(j, source, "");
  top.only_keys({"format", "name", "description", "origin", "defaults", "state_duration", "stance_hip", "gains",
                 "trajectories", "swing_foot_delta"});
  ControllerSpec spec;
  spec.source = source;
  spec.fingerprint = text_fingerprint(json_text);

  const SpecNode format = top["format"];
  if (format.str() != kControllerFormat)
    format.fail(std::string("expected \"") + kControllerFormat + "\", got \"" + format.str() + "\"");
  spec.name = top["name"].str();
  if (spec.name.empty()) top["name"].fail("expected a non-empty name, got \"\"");
  if (top.has("description")) spec.description = top["description"].str();
  if (top.has("origin")) spec.origin = top["origin"].str();

  const SpecNode d = top["defaults"];
  d.only_keys({"speed", "sideways_speed", "cycle_duration", "step_width", "heading", "step_height"});
  spec.defaults.speed = d["speed"].number_in(-L::kMaxSpeed, L::kMaxSpeed, "a speed (m/s)");
  spec.defaults.sideways_speed = d["sideways_speed"].number_in(-L::kMaxSpeed, L::kMaxSpeed, "a speed (m/s)");
  spec.defaults.cycle_duration = d["cycle_duration"].positive();
  d["cycle_duration"].check_in(spec.defaults.cycle_duration, L::kMinDuration, L::kMaxDuration, "a duration (s)");
  spec.defaults.step_width = d["step_width"].non_negative();
  d["step_width"].check_in(spec.defaults.step_width, 0, L::kMaxStepWidth, "a step width (m)");
  spec.defaults.heading = d["heading"].number_in(-L::kMaxHeading, L::kMaxHeading, "a heading (rad)");
  spec.defaults.step_height = d["step_height"].number_in(-L::kMaxStepHeight, L::kMaxStepHeight, "a step height (m)");

  spec.state_duration = top["state_duration"].positive();
  top["state_duration"].check_in(spec.state_duration, L::kMinDuration, L::kMaxDuration, "a duration (s)");
  const SpecNode sh = top["stance_hip"];
  sh.only_keys({"damping", "max_velocity"});
  spec.stance_hip_damping = sh["damping"].non_negative();
  sh["damping"].check_in(spec.stance_hip_damping, 0, L::kMaxDamping, "a damping");
  spec.stance_hip_max_velocity = sh["max_velocity"].positive();
  sh["max_velocity"].check_in(spec.stance_hip_max_velocity, 0, L::kMaxAngularSpeed, "an angular velocity (rad/s)");

  const SpecNode gains = top["gains"];
  if (!gains.json().is_object())
    gains.fail(std::string("expected an object keyed by joint name, got ") + gains.json().type_name());
  if (gains.json().size() > L::kMaxGains)
    gains.fail("expected at most " + std::to_string(L::kMaxGains) + " entries, got " + std::to_string(gains.json().size()));
  spec.root_gains = read_gains(gains["root"]);
  for (auto it = gains.json().begin(); it != gains.json().end(); ++it) {
    if (it.key() == "root") continue;
    if (it.key().rfind("STANCE_", 0) == 0 || it.key().rfind("SWING_", 0) == 0)
      gains[it.key()].fail("expected a literal joint name (gains are per joint, not per stance role)");
    spec.joint_gains[it.key()] = read_gains(gains[it.key()]);
  }

  const SpecNode trajs = top["trajectories"];
  std::set<std::string> seen[2];
  const size_t nt = trajs.array_size(L::kMaxTrajectories, "trajectories");
  for (size_t i = 0; i < nt; ++i) {
    JointTrajectory t = read_trajectory(trajs[i]);
    for (int stance = 0; stance < 2; ++stance) {
      const std::string joint = resolve_joint_name(t.joint, stance);
      if (joint != "root" && !spec.joint_gains.count(joint))
        trajs[i]["joint"].fail("expected \"root\" or a joint listed under gains, got \"" + t.joint + "\"" +
                               (joint != t.joint ? " (resolves to \"" + joint + "\")" : ""));
      if (!seen[stance].insert(joint).second)
        trajs[i]["joint"].fail("expected one trajectory per joint, got a second one for \"" + joint + "\" in " +
                               (stance == 0 ? "left" : "right") + " stance");
    }
    spec.trajectories.push_back(std::move(t));
  }

  if (top.has("swing_foot_delta")) {
    const SpecNode sd = top["swing_foot_delta"];
    sd.only_keys({"sagittal", "coronal", "height"});
    spec.swing_delta_sagittal = read_optional_knots(sd, "sagittal", true);
    spec.swing_delta_coronal = read_optional_knots(sd, "coronal", true);
    spec.swing_delta_height = read_optional_knots(sd, "height", true);
  }
  return spec;
}

ControllerSpec load_controller(const std::string& path) { return parse_controller(read_text_file(path), path); }

}  // namespace locotest
