// WalkController: the two halves of the walking controller composed over one state, the BehaviourController's
// plan and the PoseController's torques, in the original's order; the requests' setters and the state.
#include "locotest/controller/walk_controller.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace locotest {
namespace {

void check_finite(double v, const char* what) {
  if (!std::isfinite(v))
    throw std::invalid_argument(std::string(what) + ": expected a finite number, got " + std::to_string(v));
}

const CompiledStyle* checked(const std::shared_ptr<const CompiledStyle>& style) {
  if (!style) throw std::invalid_argument("WalkController: expected a compiled style, got null");
  return style.get();
}

}  // namespace

WalkController::WalkController(const CharacterModel& model, const ControllerSpec& spec)
    : WalkController(CompiledStyle::compile(model, spec)) {}

WalkController::WalkController(std::shared_ptr<const CompiledStyle> style)
    : style_(std::move(style)), pose_(checked(style_)), behaviour_(style_.get()) {
  s_ = initial_state();
}

WalkControllerState WalkController::initial_state() const {
  WalkControllerState s;
  s.strength.assign(style_->n_joints, 1.0);
  s.applied.assign(style_->n_joints, Vec3::Zero());
  s.state_duration = style_->file_state_duration;
  s.requests.speed = style_->defaults.speed;
  s.requests.sideways_speed = style_->defaults.sideways_speed;
  s.requests.cycle_duration = style_->defaults.cycle_duration;
  s.requests.step_width = style_->defaults.step_width;
  s.requests.heading = style_->defaults.heading;
  s.requests.step_height = style_->defaults.step_height;
  return s;
}

// ---------------------------------------------------------------------------------------------
// start-up and setters

void WalkController::reset(const BodyState* bodies) {
  s_ = initial_state();
  pose_.clear_offsets();

  pose_.refresh(s_, bodies);
  refreshed_ = true;
  behaviour_.request_heading(s_, s_.requests.heading);
  behaviour_.transition_plan(s_, bodies);
}

void WalkController::set_speed(double v) {
  check_finite(v, "speed");
  s_.requests.speed = v;
}
void WalkController::set_sideways_speed(double v) {
  check_finite(v, "sideways_speed");
  s_.requests.sideways_speed = v;
}
void WalkController::set_heading(double psi) {
  check_finite(psi, "heading");
  s_.requests.heading = psi;
  behaviour_.request_heading(s_, psi);
}
void WalkController::set_step_width(double w) {
  check_finite(w, "step_width");
  if (w < 0) throw std::invalid_argument("step_width: expected a width >= 0 m, got " + std::to_string(w));
  s_.requests.step_width = w;
}
void WalkController::set_cycle_duration(double t) {
  check_finite(t, "cycle_duration");
  if (!(t > 0)) throw std::invalid_argument("cycle_duration: expected a duration > 0 s, got " + std::to_string(t));
  s_.requests.cycle_duration = t;
}
void WalkController::set_step_height(double h) {
  check_finite(h, "step_height");
  s_.requests.step_height = h;
}
void WalkController::set_upper_body_pose(double lean_sagittal, double lean_coronal, double twist) {
  check_finite(lean_sagittal, "lean_sagittal");
  check_finite(lean_coronal, "lean_coronal");
  check_finite(twist, "twist");
  s_.requests.lean_sagittal = lean_sagittal;
  s_.requests.lean_coronal = lean_coronal;
  s_.requests.twist = twist;
}
void WalkController::set_knee_bend(double angle) {
  check_finite(angle, "knee_bend");
  s_.requests.knee_bend = angle;
}
void WalkController::set_duck_foot(double angle) {
  check_finite(angle, "duck_foot");
  s_.requests.duck_foot = angle;
}

double WalkController::heading_now() const { return heading_angle(s_.heading_frame); }

void WalkController::set_state(const WalkControllerState& s) {
  if (int(s.strength.size()) != style_->n_joints || int(s.applied.size()) != style_->n_joints)
    throw std::invalid_argument("WalkController::set_state: expected " + std::to_string(style_->n_joints) +
                                " joints in strength and applied, got " + std::to_string(s.strength.size()) + " and " +
                                std::to_string(s.applied.size()));
  if (s.stance != 0 && s.stance != 1)
    throw std::invalid_argument("WalkController::set_state: stance must be 0 or 1, got " + std::to_string(s.stance));
  if (!(s.state_duration > 0))
    throw std::invalid_argument("WalkController::set_state: state_duration must be > 0");
  s_ = s;
  refreshed_ = false;  // its H, COM, d and v are not those of any bodies seen here
}

void WalkController::set_trace(WalkControllerTrace* trace) {
  if (trace) trace->resize(style_->n_joints);
  pose_.set_trace(trace);
  behaviour_.set_trace(trace);
}

// ---------------------------------------------------------------------------------------------
// one step: the plan, then the torques; after the physics step, the phase and the next plan

void WalkController::compute(const BodyState* bodies, const Contact* contacts, int n_contacts, Vec3* torques_out,
                             bool same_bodies) {
  behaviour_.step(s_, pose_, bodies);
  if (!(same_bodies && refreshed_)) pose_.refresh(s_, bodies);  // the same bodies give the same H, COM, d and v
  pose_.compute(s_, bodies, contacts, n_contacts, torques_out);
}

void WalkController::post_step(const BodyState* bodies, const Contact* contacts, int n_contacts, double dt) {
  if (!(dt > 0) || !std::isfinite(dt))
    throw std::invalid_argument("WalkController::post_step: expected dt > 0 s, got " + std::to_string(dt));
  const bool transition = pose_.advance(s_, contacts, n_contacts, dt);
  pose_.refresh(s_, bodies);
  refreshed_ = true;
  if (transition) behaviour_.transition_plan(s_, bodies);
}

}  // namespace locotest
