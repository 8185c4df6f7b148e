#include "locotest/controller/compiled_style.h"

#include <functional>
#include <stdexcept>
#include <utility>

namespace locotest {
namespace {

// the joints the behaviour layer writes upper-body pose offsets into (docs/controller.md#behaviour-plan), in pose_traj order
constexpr const char* kPoseJoints[4] = {"root", "pelvis_lowerback", "lowerback_torso", "torso_head"};

using Fail = std::function<void(const std::string&)>;

// every body but the root is the child of exactly one joint; joints come parent first
void check_topology(CompiledStyle& k, const CharacterModel& model, const Fail& fail) {
  std::vector<int> body_parent_joint(size_t(k.n_bodies), -1);
  k.parent.resize(k.n_joints);
  k.child.resize(k.n_joints);
  k.anchor_parent.resize(k.n_joints);
  k.anchor_child.resize(k.n_joints);
  for (int j = 0; j < k.n_joints; ++j) {
    const Joint& jt = model.joints[j];
    if (jt.parent < 0 || jt.parent >= k.n_bodies || jt.child < 0 || jt.child >= k.n_bodies)
      fail("joint '" + jt.name + "' has a body index out of range");
    if (jt.child == k.root || body_parent_joint[jt.child] >= 0)
      fail("body '" + model.bodies[jt.child].name + "' is the child of more than one joint (or the root)");
    k.parent[j] = jt.parent;
    k.child[j] = jt.child;
    k.anchor_parent[j] = jt.anchor_parent;
    k.anchor_child[j] = jt.anchor_child;
    body_parent_joint[jt.child] = j;
  }
  for (int b = 0; b < k.n_bodies; ++b)
    if (b != k.root && body_parent_joint[b] < 0) fail("body '" + model.bodies[b].name + "' is not attached by any joint");
  // bubbling and gravity compensation walk towards the root through lower joint indices
  k.joint_above.resize(k.n_joints);
  for (int j = 0; j < k.n_joints; ++j) {
    const int up = body_parent_joint[k.parent[j]];
    k.joint_above[j] = k.parent[j] == k.root ? -1 : up;
    if (up >= j)
      fail("joint '" + model.joints[j].name + "' comes before its parent joint; joints must be ordered parent first");
  }
}

// the biped's named joints: hips on the root, knees below them, ankles below the knees, the lower back
void find_named_joints(CompiledStyle& k, const CharacterModel& model, const Fail& fail) {
  auto joint = [&](const std::string& name) {
    const int j = model.joint_index(name);
    if (j < 0) fail("the controller needs a joint named '" + name + "'");
    return j;
  };
  const char* side_prefix[2] = {"l", "r"};
  for (int s = 0; s < 2; ++s) {
    const std::string p = side_prefix[s];
    k.hip[s] = joint(p + "Hip");
    k.knee[s] = joint(p + "Knee");
    k.ankle[s] = joint(p + "Ankle");
    k.thigh[s] = k.child[k.hip[s]];
    k.shin[s] = k.child[k.knee[s]];
    k.foot[s] = k.child[k.ankle[s]];
    if (k.parent[k.hip[s]] != k.root) fail("joint '" + p + "Hip' must attach the leg to the root body");
    if (k.parent[k.knee[s]] != k.thigh[s]) fail("joint '" + p + "Knee' must hang from the child of '" + p + "Hip'");
    if (k.parent[k.ankle[s]] != k.shin[s]) fail("joint '" + p + "Ankle' must hang from the child of '" + p + "Knee'");
  }
  k.pelvis_lowerback = joint("pelvis_lowerback");
  k.lowerback_torso = joint("lowerback_torso");
  k.lower_back = k.child[k.pelvis_lowerback];
  k.torso = k.child[k.lowerback_torso];
  if (k.parent[k.pelvis_lowerback] != k.root) fail("joint 'pelvis_lowerback' must hang from the root body");
  if (k.parent[k.lowerback_torso] != k.lower_back)
    fail("joint 'lowerback_torso' must hang from the child of 'pelvis_lowerback'");
  for (int j = 0; j < k.n_joints; ++j)
    if (k.parent[j] == k.root) k.pelvis_joints.push_back(j);
}

// the feet as core/ defines them (foot_of: a foot body and the toes below it, 3.7); each ankle must carry its foot
void detect_feet(CompiledStyle& k, const CharacterModel& model, const Fail& fail) {
  k.foot_side = foot_sides(model);
  const char* ankle[2] = {"lAnkle", "rAnkle"};
  for (int s = 0; s < 2; ++s)
    if (model.bodies[size_t(k.foot[s])].name != kFootBodies[s])
      fail("joint '" + std::string(ankle[s]) + "' must carry the body '" + kFootBodies[s] + "', not '" +
           model.bodies[size_t(k.foot[s])].name + "'");
}

// gains: exactly the character's joints
void resolve_gains(CompiledStyle& k, const CharacterModel& model, const ControllerSpec& spec, const Fail& fail) {
  k.root_gains = spec.root_gains;
  k.gains.resize(k.n_joints);
  for (int j = 0; j < k.n_joints; ++j) {
    auto it = spec.joint_gains.find(model.joints[j].name);
    if (it == spec.joint_gains.end()) fail("no gains for joint '" + model.joints[j].name + "'");
    k.gains[j] = it->second;
  }
  for (const auto& kv : spec.joint_gains)
    if (model.joint_index(kv.first) < 0) fail("gains name joint '" + kv.first + "', which the character does not have");
}

// every knot in one array, every component in another, in trajectory order, so that evaluating the targets
// reads memory front to back; trajectories resolved for both stances
void flatten_curves(CompiledStyle& k, const CharacterModel& model, const ControllerSpec& spec, const Fail& fail) {
  using Trajectory = CompiledStyle::Trajectory;
  using KnotSpan = CompiledStyle::KnotSpan;
  auto span = [&k](const std::vector<Knot>& knots) {
    const KnotSpan out{int(k.knots.size()), int(knots.size())};
    k.knots.insert(k.knots.end(), knots.begin(), knots.end());
    return out;
  };
  for (const JointTrajectory& t : spec.trajectories) {
    Trajectory tr;
    for (int s = 0; s < 2; ++s) {
      if (t.joint == "root") {
        tr.joint[s] = -1;
      } else {
        const std::string name = resolve_joint_name(t.joint, s);
        tr.joint[s] = model.joint_index(name);
        if (tr.joint[s] < 0)
          fail("trajectory '" + t.joint + "' names joint '" + name + "', which the character does not have");
      }
    }
    tr.frame = t.frame;
    tr.strength = span(t.strength);
    tr.first = int(k.components.size());
    tr.n = int(t.components.size());
    for (const TrajectoryComponent& c : t.components) {
      CompiledStyle::Component comp;
      CompiledStyle::ComponentRotation rot;
      rot.axis = c.axis;
      rot.feedback = c.feedback.value_or(LinearFeedback());
      comp.d_scale = span(c.d_scale);
      comp.v_scale = span(c.v_scale);
      comp.base = span(c.base);
      comp.reverse_on = c.reverse_on;
      comp.has_feedback = c.feedback.has_value();
      comp.is_constant = comp.base.n <= 1 && comp.d_scale.empty() && comp.v_scale.empty() && !comp.has_feedback;
      comp.constant = comp.base.n == 1 ? k.knots[size_t(comp.base.first)].value : 0.0;
      k.components.push_back(comp);
      k.rotations.push_back(rot);
    }
    const int index = int(k.trajectories.size());
    if (t.joint == "root") k.root_traj = index;
    if (t.joint == "STANCE_Knee") k.stance_knee_traj = index;
    for (int i = 0; i < 4; ++i)
      if (t.joint == kPoseJoints[i]) k.pose_traj[i] = index;
    k.trajectories.push_back(std::move(tr));
  }
  k.delta_sagittal = spec.swing_delta_sagittal;
  k.delta_coronal = spec.swing_delta_coronal;
  k.delta_height = spec.swing_delta_height;
  k.stance_hip_damping = spec.stance_hip_damping;
  k.stance_hip_max_velocity = spec.stance_hip_max_velocity;
  k.defaults = spec.defaults;
  k.file_state_duration = spec.state_duration;
}

void body_masses(CompiledStyle& k, const CharacterModel& model) {
  k.mass.resize(k.n_bodies);
  for (int b = 0; b < k.n_bodies; ++b) {
    k.mass[b] = model.bodies[b].mass;
    k.total_mass += k.mass[b];
  }
}

// the stance chain's mass (virtual force) and, per stance, what each joint's child adds to the gravity sums
// and the mass each joint carries, summed from the leaves up as gravity_compensation sums the moments
void mass_tables(CompiledStyle& k) {
  for (int s = 0; s < 2; ++s)
    k.chain_mass[s] = k.mass[k.shin[s]] + k.mass[k.thigh[s]] + k.mass[k.root] + k.mass[k.lower_back] + k.mass[k.torso];
  for (int st = 0; st < 2; ++st) {
    k.below_weight[st].assign(k.n_joints, 0.0);
    k.below_mass[st].assign(k.n_joints, 0.0);
    for (int j = 0; j < k.n_joints; ++j)
      if (j != k.hip[st] && j != k.knee[st] && j != k.ankle[st])
        k.below_weight[st][j] = k.below_mass[st][j] = k.mass[k.child[j]];
    for (int j = k.n_joints - 1; j >= 0; --j)
      if (k.joint_above[j] >= 0) k.below_mass[st][k.joint_above[j]] += k.below_mass[st][j];
  }
}

}  // namespace

std::shared_ptr<const CompiledStyle> CompiledStyle::compile(const CharacterModel& model, const ControllerSpec& spec) {
  const std::string where = "controller '" + spec.name + "' (" + spec.source + ") on character '" + model.name + "'";
  const Fail fail = [&](const std::string& what) { throw std::invalid_argument(where + ": " + what); };

  auto k = std::make_shared<CompiledStyle>();
  k->n_bodies = int(model.bodies.size());
  k->n_joints = int(model.joints.size());
  k->root = model.root;
  k->style_name = spec.name;
  if (k->root < 0 || k->root >= k->n_bodies) fail("root body index " + std::to_string(k->root) + " out of range");

  body_masses(*k, model);
  check_topology(*k, model, fail);
  k->reduced = ReducedModelLayout(model);
  find_named_joints(*k, model, fail);
  detect_feet(*k, model, fail);
  resolve_gains(*k, model, spec, fail);
  flatten_curves(*k, model, spec, fail);
  mass_tables(*k);
  return k;
}

}  // namespace locotest
