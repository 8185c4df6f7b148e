#include "locotest/testing/golden.h"

#include <stdexcept>
#include <vector>

#include "locotest/controller/walk_controller.h"
#include "locotest/core/contact.h"
#include "locotest/core/spec_json.h"

namespace locotest {
namespace {

using nlohmann::json;

json vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }
json quat(const Quat& q) { return json::array({q.w(), q.x(), q.y(), q.z()}); }
json knots(const Knot* k, int n) {
  json out = json::array();
  for (int i = 0; i < n; ++i) out.push_back(json::array({k[i].t, k[i].value}));
  return out;
}

json estimate(const SwingEstimateTrace& e) {
  return json{{"com_used", vec(e.com_used)},
              {"phase_used", e.phase_used},
              {"ip_height_h", e.ip_height},
              {"ip_step_raw", vec(e.ip_step_raw)},
              {"after_speed_adjust", vec(e.after_speed_adjust)},
              {"after_coronal_width_adjust", vec(e.after_coronal_width_adjust)},
              {"after_clamp", vec(e.after_clamp)},
              {"initial_offset_i", vec(e.initial_offset)},
              {"blend_t", e.blend_t},
              {"panic_level_12_4", e.panic_level},
              {"leg_crossing_test_done", e.crossing_test_done},
              {"leg_crossing_predicted", e.crossing_predicted},
              {"via_point", e.crossing_predicted ? vec(e.via_point) : json(nullptr)},
              {"result_r", vec(e.result)}};
}

json per_joint(const CharacterModel& model, const std::vector<Vec3>& values) {
  json out = json::object();
  for (size_t j = 0; j < model.joints.size(); ++j) out[model.joints[j].name] = vec(values[j]);
  return out;
}

}  // namespace

std::string evaluate_controller_instant(const CharacterModel& model, const ControllerSpec& spec,
                                        const std::string& golden_json) {
  const json g = parse_json_text(golden_json, "golden instant");
  const SpecNode top(g, "golden instant", "");
  const SpecNode before = top["state_before"];
  const SpecNode plan = top["behaviour_plan"];
  const SpecNode previous = top["controller_state_from_previous_post_step"];

  // bodies and contacts, matched to the character by name
  const int nb = int(model.bodies.size()), nj = int(model.joints.size());
  std::vector<BodyState> bodies(nb);
  std::vector<char> seen(nb, 0);
  const SpecNode gb = before["bodies"];
  for (size_t i = 0; i < gb.array_size(); ++i) {
    const std::string name = gb[i]["name"].str();
    const int b = model.body_index(name);
    if (b < 0) gb[i]["name"].fail("expected a body of character '" + model.name + "', got \"" + name + "\"");
    bodies[b].position = gb[i]["position"].vec3();
    const SpecNode o = gb[i]["orientation_wxyz"];
    if (o.array_size() != 4) o.fail("expected [w, x, y, z]");
    bodies[b].orientation = Quat(o[0].number(), o[1].number(), o[2].number(), o[3].number());
    bodies[b].velocity = gb[i]["linear_velocity"].vec3();
    bodies[b].angular_velocity = gb[i]["angular_velocity"].vec3();
    seen[b] = 1;
  }
  for (int b = 0; b < nb; ++b)
    if (!seen[b]) gb.fail("expected a state for body '" + model.bodies[b].name + "', got none");
  std::vector<Contact> contacts;
  const SpecNode gc = before["contacts"];
  for (size_t i = 0; i < gc.array_size(); ++i) {
    Contact c;
    const std::string name = gc[i]["body1"].str();
    c.body = model.body_index(name);
    if (c.body < 0) gc[i]["body1"].fail("expected a body of character '" + model.name + "', got \"" + name + "\"");
    c.point = gc[i]["point"].vec3();
    c.force = gc[i]["force_on_body1"].vec3();
    contacts.push_back(c);
  }

  WalkController ctrl(model, spec);
  ctrl.reset(bodies.data());
  WalkControllerState s = ctrl.state();
  s.stance = int(before["stance"].number());
  s.phase = before["phase"].number();
  s.cycle = int(top["meta"]["step_index"].number());
  s.state_duration = before["state_duration"].number();
  s.heading_frame = previous["heading_frame_wxyz"].quat_wxyz();
  s.com = previous["com_position"].vec3();
  s.com_velocity = previous["com_velocity"].vec3();
  s.d = previous["d"].vec3();
  s.v = previous["v"].vec3();
  s.swing_start = plan["swing_start_position_P0_before"].vec3();
  const SpecNode height = plan["swing_height_knots"];
  if (height.array_size() != 3) height.fail("expected 3 knots");
  for (size_t i = 0; i < 3; ++i) s.swing_height[i] = Knot{height[i][0].number(), height[i][1].number()};
  s.coronal_com_offset = plan["coronal_com_offset_c_off"].number();
  s.desired_heading = s.settled_heading = plan["controller_desired_heading"].number();
  s.desired_sagittal_speed = plan["desired_velocity_sagittal"].number();
  s.desired_coronal_speed = plan["desired_velocity_coronal"].number();
  s.requests.speed = s.desired_sagittal_speed;
  s.requests.sideways_speed = s.desired_coronal_speed;
  s.requests.cycle_duration = plan["requested_step_time"].number();
  s.requests.step_width = plan["requested_step_width"].number();
  s.requests.heading = s.desired_heading;
  s.turning = s.heading_pending = false;
  s.turn_nominal_duration = s.requests.cycle_duration;
  // joints without a trajectory (the stance hip) keep the strength the recording shows (docs/controller.md, Q16)
  const SpecNode pd = top["pd"];
  for (int j = 0; j < nj; ++j) s.strength[j] = pd[model.joints[j].name]["strength"].number();
  const SpecNode prev = top["torque_stages"]["previous_applied_torques"];
  s.has_applied = true;
  for (int j = 0; j < nj; ++j) s.applied[j] = prev[model.joints[j].name].vec3();
  ctrl.set_state(s);

  WalkControllerTrace t;
  ctrl.set_trace(&t);
  std::vector<Vec3> torques(nj);
  ctrl.compute(bodies.data(), contacts.data(), int(contacts.size()), torques.data());

  auto body_name = [&](int b) { return model.bodies[b].name; };
  auto joint_name = [&](int j) { return j >= 0 ? model.joints[j].name : std::string(); };
  const int st = s.stance;
  // the feet are the ankles' children (the constructor checked that the ankles exist)
  const int stance_foot = model.joints[model.joint_index(st == 0 ? "lAnkle" : "rAnkle")].child;
  const int swing_foot = model.joints[model.joint_index(st == 0 ? "rAnkle" : "lAnkle")].child;

  json out;
  out["contact_summary"] = {{"count", t.n_contacts},
                            {"stance_foot", body_name(stance_foot)},
                            {"swing_foot", body_name(swing_foot)},
                            {"net_force_on_stance_foot_incl_toes", vec(t.stance_foot_force)},
                            {"net_force_on_swing_foot_incl_toes", vec(t.swing_foot_force)},
                            {"stance_foot_heel_contact", t.stance_heel},
                            {"stance_foot_toe_contact", t.stance_toe},
                            {"swing_foot_heel_contact", t.swing_heel},
                            {"swing_foot_toe_contact", t.swing_toe},
                            {"stance_foot_weight_ratio", t.weight_ratio}};

  out["behaviour_plan"] = {{"swing_start_position_P0_before", vec(t.swing_start_before)},
                           {"swing_start_position_P0", vec(t.swing_start)},
                           {"phase_le_0.01", t.swing_start_refreshed},
                           {"estimate_r0", estimate(t.estimate[0])},
                           {"estimate_r1", estimate(t.estimate[1])},
                           {"swing_traj_sagittal_knots", knots(t.swing_sagittal, 2)},
                           {"swing_traj_coronal_knots", knots(t.swing_coronal, 2)},
                           {"swing_height_knots", knots(t.swing_height, 3)},
                           {"coronal_com_offset_c_off", t.coronal_com_offset},
                           {"panic_height", t.panic_height},
                           {"unplanned_for_height", t.unplanned_height},
                           {"swing_leg_plane_normal", vec(t.leg_plane_normal)},
                           {"controller_desired_heading", t.desired_heading},
                           {"desired_velocity_sagittal", t.desired_sagittal_speed},
                           {"desired_velocity_coronal", t.desired_coronal_speed},
                           {"requested_step_width", t.requested_step_width},
                           {"requested_step_time", t.requested_step_duration},
                           {"stance_hip_damping", t.stance_hip_damping},
                           {"stance_hip_max_velocity", t.stance_hip_max_velocity},
                           {"root_predictive_torque_scale", 0.0},
                           {"total_mass", t.total_mass}};

  json before_ik = json::object();
  for (int j = 0; j < nj; ++j)
    before_ik[joint_name(j)] = {{"q_target_wxyz", quat(t.target_before_ik[j])},
                                {"omega_d", vec(Vec3::Zero())},
                                {"frame", t.character_frame_before_ik[j] ? "character" : "parent"},
                                {"strength", t.strength[j]}};
  out["targets"] = {{"heading_frame_H_wxyz", quat(t.heading_frame)},
                    {"heading_angle", t.heading_angle},
                    {"com_position", vec(t.com)},
                    {"com_velocity", vec(t.com_velocity)},
                    {"d", vec(t.d)},
                    {"v", vec(t.v)},
                    {"phase_used", t.phase_used},
                    {"root_target_qRootD_wxyz", quat(t.root_target)},
                    {"root_strength_from_trajectory", t.root_strength},
                    {"joints_before_ik", before_ik}};

  out["ik"] = {{"swing_hip", joint_name(t.swing_hip)},
               {"swing_knee", joint_name(t.swing_knee)},
               {"swing_ankle_target_P_now_world", vec(t.target_now_world)},
               {"swing_ankle_target_P_future_world", vec(t.target_future_world)},
               {"style_delta_world", vec(t.style_delta)},
               {"height_curve_value", t.height_curve_value},
               {"target_in_pelvis_frame", vec(t.target_in_pelvis)},
               {"future_target_in_pelvis_frame", vec(t.future_target_in_pelvis)},
               {"hip_point_velocity_u_hip", vec(t.hip_point_velocity)},
               {"hip_anchor_in_pelvis", vec(t.hip_anchor)},
               {"thigh_vector_a", vec(t.thigh_vector)},
               {"shin_vector_b", vec(t.shin_vector)},
               {"plane_normal_n", vec(t.plane_normal)},
               {"q_hip_d_wxyz", quat(t.q_hip)},
               {"q_knee_d_wxyz", quat(t.q_knee)},
               {"omega_hip_d", vec(t.omega_hip)},
               {"omega_knee_d", vec(t.omega_knee)}};

  json pd_out = json::object();
  for (int j = 0; j < nj; ++j) {
    const PdTrace& p = t.pd[j];
    pd_out[joint_name(j)] = {{"frame", p.character_frame ? "character" : "parent"},
                             {"q_r_wxyz", quat(p.q_r)},
                             {"q_d_in_parent_wxyz", quat(p.q_d)},
                             {"omega_r_in_parent", vec(p.omega_r)},
                             {"omega_d_in_parent", vec(p.omega_d)},
                             {"q_err_wxyz", quat(p.q_err)},
                             {"kp", p.kp},
                             {"kd", p.kd},
                             {"torque_limit", p.torque_limit},
                             {"scale", vec(p.scale)},
                             {"strength", p.strength}};
  }
  out["pd"] = pd_out;

  json stages;
  stages["01_pd"] = per_joint(model, t.pd_torque);
  stages["02_after_bubbling"] = per_joint(model, t.after_bubbling);
  stages["03_gravity_compensation_terms"] = per_joint(model, t.gravity_terms);
  stages["04_after_gravity_compensation"] = per_joint(model, t.after_gravity);
  stages["05_virtual_force"] = {{"applied", t.virtual_force_applied},
                                {"F_v_world", vec(t.virtual_force_world)},
                                {"F_v_character_frame", vec(t.virtual_force_character)},
                                {"chain_mass_M_B", t.chain_mass},
                                {"stance_ankle_position", vec(t.stance_ankle_position)},
                                {"f1", vec(t.f1)},
                                {"stance_ankle_torque_unfiltered", vec(t.ankle_torque_unfiltered)},
                                {"stance_ankle_torque_filtered", vec(t.ankle_torque_filtered)},
                                {"root_feedforward_tau_ff", vec(t.root_feedforward)},
                                {"added_per_joint", per_joint(model, t.virtual_force_added)}};
  stages["06_after_virtual_force"] = per_joint(model, t.after_virtual_force);
  stages["07_root_and_hips"] = {{"stance_hip", joint_name(t.stance_hip)},
                                {"swing_hip", joint_name(t.swing_hip_joint)},
                                {"stance_foot_weight_ratio_r", t.weight_ratio},
                                {"root_strength_from_trajectory", t.root_strength},
                                {"root_strength_used", t.root_strength_used},
                                {"desired_heading", t.desired_heading},
                                {"root_target_world_wxyz", quat(t.root_target_world)},
                                {"root_pd_torque", vec(t.root_pd_torque)},
                                {"root_torque_incl_ff", vec(t.root_torque)},
                                {"makeup_torque_M", vec(t.makeup_torque)},
                                {"stance_hip_before_damping", vec(t.stance_hip_before_damping)},
                                {"swing_hip_before_clamp", vec(t.swing_hip_before_clamp)},
                                {"stance_hip_damping_term", vec(t.stance_hip_damping_term)},
                                {"stance_hip_before_clamp", vec(t.stance_hip_before_clamp)},
                                {"stance_hip_before_clamp_thigh_frame", vec(t.stance_hip_before_clamp_thigh)},
                                {"swing_hip_before_clamp_thigh_frame", vec(t.swing_hip_before_clamp_thigh)},
                                {"stance_hip_after_clamp", vec(t.stance_hip_after_clamp)},
                                {"swing_hip_after_clamp", vec(t.swing_hip_after_clamp)}};
  stages["08_final_controller_torques"] = per_joint(model, t.final_torque);
  stages["previous_applied_torques"] = per_joint(model, t.previous_applied);
  stages["09_applied_after_rate_limit"] = per_joint(model, t.applied);
  out["torque_stages"] = stages;

  // per body: +tau of the joints it is the parent of, -tau of the joint it is the child of
  std::vector<Vec3> per_body(nb, Vec3::Zero());
  for (int j = 0; j < nj; ++j) {
    per_body[model.joints[j].parent] += t.applied[j];
    per_body[model.joints[j].child] -= t.applied[j];
  }
  json applied = json::object(), masses = json::object();
  for (int b = 0; b < nb; ++b) {
    applied[body_name(b)] = {{"joint_torque_sum_plus_external_torque", vec(per_body[b])},
                             {"external_force", vec(Vec3::Zero())}};
    masses[body_name(b)] = model.bodies[b].mass;
  }
  out["applied_per_body"] = applied;
  out["body_masses"] = masses;
  return out.dump();
}

}  // namespace locotest
