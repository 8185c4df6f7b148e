#include "locotest/world.h"

#include <cmath>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>
#include <utility>

#include "locotest/controller/walk_controller.h"
#include "locotest/engine/options.h"

namespace locotest {
namespace {


/// x / dt as a step count, checked: the caller's name for x in the error. @throws std::invalid_argument
long steps_of(double seconds, double dt, const char* what, bool at_least_one) {
  const double limit = kMaxSteps * dt;
  if (!std::isfinite(seconds) || seconds < 0 || (at_least_one && seconds == 0) || seconds > limit)
    throw std::invalid_argument(std::string(what) + " must be a finite number of seconds in " +
                                (at_least_one ? "(0, " : "[0, ") + number_text(limit) + "] (at most " + number_text(kMaxSteps) +
                                " steps of dt = " + number_text(dt) + " s), got " + number_text(seconds));
  return std::lround(seconds / dt);
}

void check_load(const Vec3& v, const std::string& what) {
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(v[k]) || std::fabs(v[k]) > kMaxLoad)
      throw std::invalid_argument(what + " must have finite components in [-" + number_text(kMaxLoad) + ", " + number_text(kMaxLoad) +
                                  "], got (" + number_text(v[0]) + ", " + number_text(v[1]) + ", " + number_text(v[2]) + ")");
}

}  // namespace

static WorldBusy busy_error(const char* holder, const char* activity) {
  return WorldBusy(std::string("World is busy ") + (holder ? holder : "") +
                   ": a World is used by one thread at a time, one call at a time (this call, " + activity +
                   ", came while another was still running); wait for that call to return, or give each thread a "
                   "World of its own");
}

World::Use::Use(const World& w, const char* activity) : w_(w) {
  const char* expected = nullptr;
  if (!w.activity_.compare_exchange_strong(expected, activity, std::memory_order_acq_rel))
    throw busy_error(expected, activity);
}

World::Use::~Use() { w_.activity_.store(nullptr, std::memory_order_release); }

World::World(const std::string& engine, double dt, const OptionMap& options, const WorldLayout& layout)
    : engine_name_(engine), dt_(dt), engine_options_(options), layout_(layout) {
  if (!std::isfinite(dt) || !(dt > 0))
    throw std::invalid_argument("dt must be a positive finite number of seconds, got " + number_text(dt));
  if (dt > 0.1) throw std::invalid_argument("dt must be at most 0.1 s, got " + number_text(dt));
  if (layout.threads < 0 || layout.threads > kMaxThreads)
    throw std::invalid_argument("threads must be in [0, " + std::to_string(kMaxThreads) + "] (0 = every core), got " +
                                std::to_string(layout.threads));
  // the first engine validates the options now, and serves the first character
  description_ = EngineRegistry::global().find(engine);
  engines_.push_back(description_->create(options));
  int threads = layout.threads > 0 ? layout.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  // an engine that may not step on several threads at once (one written in Python) steps on the caller's
  if (!description_->concurrent) threads = 1;
  // the pool is made at the first step, no larger than the characters need (World::advance_block)
  wanted_threads_ = layout.shared ? 1 : threads;
  step_task_ = [this](int i) { advance_character(i, block_first_, block_length_); };
}

World::~World() = default;

const CharacterData& World::character(int c) const {
  if (c < 0 || size_t(c) >= chars_.size())
    throw std::out_of_range("character handle " + std::to_string(c) + " is out of range: " +
                            (chars_.empty() ? std::string("the world has no characters")
                                            : "valid handles are 0.." + std::to_string(chars_.size() - 1)));
  return chars_[c].data;
}

const std::vector<Vec3>& World::captured_torques(int c) const {
  character(c);
  return chars_[size_t(c)].actuation.capture.captured;
}

CharacterSlot& World::slot(int c) {
  character(c);  // checks the handle
  return chars_[size_t(c)];
}

void World::check_usable() const {
  if (!poisoned_.empty()) throw std::runtime_error("this World is unusable after an earlier failure: " + poisoned_);
}

void World::set_terrain(const Terrain& terrain) {
  check_usable();
  if (!chars_.empty())
    throw std::invalid_argument("add_terrain: terrain must be added before the first character (this world holds " +
                                std::to_string(chars_.size()) + ")");
  terrain.validate();
  Terrain t = terrain;
  for (TerrainBox& b : t.boxes) b.orientation.normalize();
  for (TerrainPlane& p : t.planes) p.normal.normalize();
  // the first engine world (no character yet) takes it now, so an engine that cannot build terrain refuses it
  // here; every engine world made later takes it when it is made
  if (!t.empty() || !terrain_.empty()) engines_.front()->set_terrain(t);
  terrain_ = std::move(t);
}

int World::add_character(const CharacterModel& model, const std::optional<Vec3>& position, double heading,
                         bool use_start_state, const Vec3& offset) {
  check_usable();
  // a world of a few km: far beyond that, single-precision engines lose the character's own size, and an
  // engine's broad phase can fail on coordinates near the largest double
  constexpr double kMaxPlace = 1e6, kMaxHeading = 1e3;
  if (!std::isfinite(heading) || std::fabs(heading) > kMaxHeading)
    throw std::invalid_argument("heading (rad) must be finite, in [-" + number_text(kMaxHeading) + ", " +
                                number_text(kMaxHeading) + "], got " + number_text(heading));
  const auto check_place = [&](const Vec3& v, const char* what) {
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(v[k]) || std::fabs(v[k]) > kMaxPlace)
        throw std::invalid_argument(std::string(what) + " (m) must have finite components in [-" +
                                    number_text(kMaxPlace) + ", " + number_text(kMaxPlace) + "], got " +
                                    number_text(v[k]) + " at component " + std::to_string(k));
  };
  if (position) check_place(*position, "position");
  check_place(offset, "offset");
  CharacterSlot slot;
  CharacterData& d = slot.data;
  d.model = model;
  std::vector<BodyState> pose;
  if (use_start_state && model.start_state) {
    ReducedState s = *model.start_state;
    s.heading += heading;
    pose = model.pose_from_state(s);
    if (position) {
      const Vec3 shift = *position - pose[model.root].position;
      for (auto& b : pose) b.position += shift;
    }
  } else {
    pose = model.identity_pose(position ? *position : model.bodies[model.root].position, heading);
  }
  for (auto& b : pose) b.position += offset;
  if (!terrain_.empty()) {
    const std::string overlap = terrain_.overlap(model, pose, terrain_tolerance);
    if (!overlap.empty())
      throw std::invalid_argument("the start pose of character '" + model.name + "' overlaps the terrain: " + overlap +
                                  " (at most " + std::to_string(terrain_tolerance) +
                                  " m allowed); move the character or the terrain");
  }
  if (layout_.shared || !first_engine_used_) {
    d.engine = engines_.front().get();
  } else {
    engines_.push_back(description_->create(engine_options_));
    d.engine = engines_.back().get();
    if (!terrain_.empty()) d.engine->set_terrain(terrain_);
  }
  first_engine_used_ = true;
  d.engine_id = d.engine->add_character(d.model, pose);
  d.state.resize(model.bodies.size());
  d.engine->read_bodies(d.engine_id, d.state.data());
  d.torques.assign(model.joints.size(), Vec3::Zero());
  d.foot_side = foot_sides(model);
  slot.actuation.extra.tau.assign(model.joints.size(), Vec3::Zero());
  chars_.push_back(std::move(slot));
  if (spawns_.size() < chars_.size()) spawns_.push_back(Spawn{model, position, heading, use_start_state, offset, {}});
  return int(chars_.size()) - 1;
}

void World::reset() {
  // the recordings keep their frames and their handles; they belong to the world before the reset
  std::vector<uint64_t> serials;
  for (const CharacterSlot& s : chars_) serials.push_back(s.controller_serial);
  for (size_t r = 0; r < recording_active_.size(); ++r) recording_active_[r] = false;
  chars_.clear();
  pool_.reset();
  engines_.clear();
  engines_.push_back(description_->create(engine_options_));
  if (!terrain_.empty()) engines_.front()->set_terrain(terrain_);
  first_engine_used_ = false;
  pushes_.clear();
  time_ = 0;
  steps_ = 0;
  interrupt_block_ = 16;
  poisoned_.clear();
  for (size_t i = 0; i < spawns_.size(); ++i) {
    const Spawn& sp = spawns_[i];
    add_character(sp.model, sp.position, sp.heading, sp.use_start_state, sp.offset);
    if (sp.controller) set_controller(int(i), *sp.controller);
    // a controller handle taken before the reset is stale now
    chars_[i].controller_serial = serials[i] + 1;
  }
}

std::vector<PushRecord> World::recording_pushes(int r) const {
  std::lock_guard<std::mutex> lock(recordings_mutex_);
  if (r < 0 || size_t(r) >= recordings_.size()) throw std::out_of_range(recording_range(r));
  return recordings_[size_t(r)]->pushes;
}

void World::set_controller(int c, const ControllerSpec& spec) {
  check_usable();
  character(c);
  CharacterData& d = chars_[c].data;
  std::unique_ptr<WalkController>& controller = chars_[c].actuation.controller;
  std::shared_ptr<const CompiledStyle> style;
  if (d.model.fingerprint != 0 && spec.fingerprint != 0) {
    std::shared_ptr<const CompiledStyle>& cached = styles_[{d.model.fingerprint, spec.fingerprint}];
    if (!cached) cached = CompiledStyle::compile(d.model, spec);
    style = cached;
  } else {
    style = CompiledStyle::compile(d.model, spec);
  }
  auto next = std::make_unique<WalkController>(std::move(style));
  next->set_pd_mode(spawns_[size_t(c)].pd, dt_);
  next->set_terrain(&terrain_);  // the world oracle (docs/controller.md#terrain); none on flat ground
  next->reset(d.state.data());
  controller = std::move(next);
  ++chars_[c].controller_serial;
  spawns_[size_t(c)].controller = std::make_shared<const ControllerSpec>(spec);
}

void World::set_pd_mode(int c, PdMode mode) {
  check_usable();
  character(c);
  Engine& e = *chars_[c].data.engine;
  if (mode == PdMode::kEngine && e.joint_drive().empty())
    throw std::invalid_argument("pd=\"engine\": engine '" + e.info().name +
                                "' has no implicit joint drive (docs/engines.md); use pd=\"stable\" or \"explicit\"");
  spawns_[size_t(c)].pd = mode;
  if (WalkController* w = chars_[c].actuation.controller.get()) w->set_pd_mode(mode, dt_);
}

PdMode World::pd_mode(int c) const {
  character(c);
  return spawns_[size_t(c)].pd;
}

WalkController* World::controller(int c) {
  character(c);
  return chars_[c].actuation.controller.get();
}

uint64_t World::controller_serial(int c) const {
  character(c);
  return chars_[size_t(c)].controller_serial;
}

void World::fix_root(int c, bool fixed) {
  character(c);
  chars_[c].data.engine->fix_root(chars_[c].data.engine_id, fixed);
}

void World::hold_pose(int c, double frequency, double damping_ratio, const std::vector<Quat>& targets,
                      const std::string& pd) {
  character(c);
  CharacterSlot& s = chars_[c];
  // w^2 I must stay far from overflow, and a PD stiffer than 1/dt is explicit-unstable anyway
  if (!(frequency > 0) || !(frequency <= 1e5))
    throw std::invalid_argument("hold_pose: frequency must be a finite number in (0, 100000] rad/s, got " + number_text(frequency));
  if (!(damping_ratio >= 0) || !(damping_ratio <= 1e3))
    throw std::invalid_argument("hold_pose: damping_ratio must be a finite number in [0, 1000], got " + number_text(damping_ratio));
  const CharacterModel& m = s.data.model;
  if (!targets.empty() && targets.size() != m.joints.size())
    throw std::invalid_argument("hold_pose expects one target rotation per joint (" + std::to_string(m.joints.size()) +
                                "), got " + std::to_string(targets.size()));
  if (pd != "explicit" && pd != "engine")
    throw std::invalid_argument("hold_pose: pd must be \"explicit\" or \"engine\", got \"" + pd + "\"");
  if (pd == "engine" && s.data.engine->joint_drive().empty()) {
    // the engine's own refusal says what it lacks
    const std::vector<JointDrive> none(m.joints.size());
    try {
      s.data.engine->set_joint_drives(s.data.engine_id, none.data());
    } catch (const std::exception& e) {
      throw std::invalid_argument(std::string("hold_pose(pd=\"engine\"): ") + e.what());
    }
    throw std::invalid_argument("hold_pose(pd=\"engine\"): engine '" + engine_name_ + "' has no implicit joint drive");
  }
  s.actuation.hold.set(m, frequency, damping_ratio, targets, dt_, pd == "engine");
}

void World::release_pose(int c) { slot(c).actuation.hold.active = false; }

void World::set_joint_torques(int c, const std::vector<Vec3>& tau) {
  CharacterSlot& s = slot(c);
  ExtraTorques& extra = s.actuation.extra;
  if (tau.empty()) {
    extra.active = false;
    std::fill(extra.tau.begin(), extra.tau.end(), Vec3::Zero());
    return;
  }
  if (tau.size() != s.data.model.joints.size())
    throw std::invalid_argument("expected one torque per joint (" + std::to_string(s.data.model.joints.size()) +
                                "), got " + std::to_string(tau.size()));
  for (size_t j = 0; j < tau.size(); ++j)
    check_load(tau[j], "set_joint_torques: the torque of joint " + std::to_string(j) + " ('" +
                           s.data.model.joints[j].name + "'), N m,");
  extra.tau = tau;
  extra.active = true;
}

void World::set_state(int c, const std::vector<BodyState>& bodies) {
  check_usable();
  CharacterData& s = slot(c).data;
  if (bodies.size() != s.model.bodies.size())
    throw std::invalid_argument("set_state: expected one state per body (" + std::to_string(s.model.bodies.size()) +
                                "), got " + std::to_string(bodies.size()));
  // every engine gets the same check; some would take a NaN and fail only at the next step
  for (size_t i = 0; i < bodies.size(); ++i) {
    const BodyState& b = bodies[i];
    if (!b.position.allFinite() || !b.orientation.coeffs().allFinite() || !b.velocity.allFinite() ||
        !b.angular_velocity.allFinite())
      throw std::invalid_argument("set_state: the state of body " + std::to_string(i) + " ('" + s.model.bodies[i].name +
                                  "') is not finite");
    const double qn = b.orientation.norm();
    if (!(std::fabs(qn - 1.0) < 1e-6))
      throw std::invalid_argument("set_state: the quaternion (w, x, y, z) of body " + std::to_string(i) + " ('" +
                                  s.model.bodies[i].name + "') has length " + number_text(qn) +
                                  "; expected a unit quaternion (Python's World.set_state normalises any other "
                                  "non-zero one)");
    if (b.position.cwiseAbs().maxCoeff() > 1e6 || b.velocity.cwiseAbs().maxCoeff() > 1e6 ||
        b.angular_velocity.cwiseAbs().maxCoeff() > 1e6)
      throw std::invalid_argument("set_state: the state of body " + std::to_string(i) + " ('" + s.model.bodies[i].name +
                                  "') is out of range: every position, velocity and angular velocity component must "
                                  "be within [-1e6, 1e6] (m, m/s, rad/s)");
  }
  s.engine->set_bodies(s.engine_id, bodies.data());
  s.engine->read_bodies(s.engine_id, s.state.data());
  s.state_seen = false;
}

void World::push(int c, int body, const Vec3& force, const Vec3& torque, double duration) {
  CharacterSlot& s = slot(c);
  const size_t nb = s.data.model.bodies.size();
  if (body < 0 || size_t(body) >= nb)
    throw std::out_of_range("push: body index " + std::to_string(body) + " is out of range: character " +
                            std::to_string(c) + " has bodies 0.." + std::to_string(nb - 1));
  check_load(force, "push: force (N)");
  check_load(torque, "push: torque (N m)");
  if (s.actuation.pushes.active.size() >= 64)
    throw std::invalid_argument("push: character " + std::to_string(c) + " already has 64 pushes under way");
  Push p;
  p.body = body;
  p.force = force;
  p.torque = torque;
  p.steps_left = std::max(1L, steps_of(duration, dt_, "push: duration", true));
  s.actuation.pushes.active.push_back(p);
  const PushRecord logged{c, body, s.data.model.bodies[size_t(body)].name, force, torque, time_, duration};
  pushes_.push_back(logged);
  std::lock_guard<std::mutex> lock(recordings_mutex_);
  for (int r : s.data.recordings)
    if (recording_active_[size_t(r)]) recordings_[size_t(r)]->pushes.push_back(logged);
}

void World::capture_torques(int c, long steps) {
  character(c);
  if (steps < 0 || double(steps) > 1e9)
    throw std::invalid_argument("capture_torques: steps must be in [0, 1e9], got " + std::to_string(steps));
  CharacterSlot& s = chars_[c];
  s.actuation.capture.start(steps, s.data.model.joints.size());
}

void World::replay_torques(int c, std::vector<Vec3> torques) {
  character(c);
  CharacterSlot& s = chars_[c];
  if (torques.size() % s.data.model.joints.size() != 0)
    throw std::invalid_argument("replay_torques: expected a whole number of steps of " +
                                std::to_string(s.data.model.joints.size()) + " joint torques");
  s.actuation.replay.torques = std::move(torques);
  s.actuation.replay.pos = 0;
}

void World::control(CharacterSlot& slot) {
  CharacterData& s = slot.data;
  Actuation& a = slot.actuation;
  Engine& e = *s.engine;
  const std::vector<Contact>& prev = e.contacts(s.engine_id);
  if (a.replay.active())
    a.replay.next(s.torques);
  else if (a.controller)
    a.controller->compute(s.state.data(), prev.data(), int(prev.size()), s.torques.data(), s.state_seen);
  else
    std::fill(s.torques.begin(), s.torques.end(), Vec3::Zero());
  if (a.hold.active) {
    if (a.hold.engine_drive)
      e.set_joint_drives(s.engine_id, a.hold.drives.data());
    else
      a.hold.add_torques(s.model, s.state, s.torques);
  }
  if (a.extra.active) a.extra.add_to(s.torques);
  a.capture.record(s.torques);
  // nothing non-finite reaches an engine: a controller (a file's gains) or a hold may still overflow
  for (size_t j = 0; j < s.torques.size(); ++j)
    if (!s.torques[j].allFinite() || s.torques[j].cwiseAbs().maxCoeff() > kMaxTorqueApplied)
      throw SimulationDiverged("the joint torque of '" + s.model.joints[j].name + "' is " +
                               (s.torques[j].allFinite() ? "beyond " + number_text(kMaxTorqueApplied) + " N m" : "not finite") +
                               " (its controller, hold or user torque overflowed)");
  e.add_joint_torques(s.engine_id, s.torques.data());
  if (a.controller && !a.replay.active() && a.controller->pd_mode() == PdMode::kEngine)
    e.set_joint_drives(s.engine_id, a.controller->drives().data());
  a.pushes.apply(e, s.engine_id);
}

void World::after_step(CharacterSlot& slot, int index, long step) {
  CharacterData& s = slot.data;
  WalkController* controller = slot.actuation.controller.get();
  const double t = double(step) * dt_;  // the time at the end of this step
  s.engine->read_bodies(s.engine_id, s.state.data());
  s.state_seen = false;
  for (size_t b = 0; b < s.state.size(); ++b) {
    const BodyState& st = s.state[b];
    const bool finite = st.position.allFinite() && st.orientation.coeffs().allFinite() && st.velocity.allFinite() &&
                        st.angular_velocity.allFinite();
    if (!finite || st.velocity.norm() > max_speed) {
      s.failure.error = "simulation diverged at t = " + std::to_string(t) + " s (step " + std::to_string(step) +
                "): body '" + s.model.bodies[b].name + "' of character " + std::to_string(index) +
                (finite ? " moves at " + std::to_string(st.velocity.norm()) + " m/s (limit " +
                              std::to_string(max_speed) + ")"
                        : " has a non-finite state");
      return;
    }
  }
  const std::vector<Contact>& now = s.engine->contacts(s.engine_id);
  if (controller) {
    controller->post_step(s.state.data(), now.data(), int(now.size()), dt_);
    s.state_seen = true;
  }
  if (s.fall_time < 0) {
    const Vec3& root = s.state[s.model.root].position;
    bool fell = terrain_.empty() ? root.y() < fall_height
                                 : root.y() - terrain_.height_at(root.x(), root.z()) < fall_height;
    for (const Contact& ct : now)
      if (s.foot_side[size_t(ct.body)] < 0) fell = true;
    if (fell) s.fall_time = t;
  }
  Vec3 feet[2];
  bool recorded = false;
  for (int r : s.recordings) {
    if (!recording_active_[size_t(r)]) continue;
    Recording& rec = *recordings_[size_t(r)];
    // every step counts towards the next frame's mean ground force, sampled or not
    if (!recorded) foot_forces(s, feet);
    recorded = true;
    add_step(rec, feet);
    if (t < rec.next_time - 1e-9 * dt_) continue;
    // more frames than reserved (cannot happen for hz <= 1/dt): reserve moves the buffers with no reader inside
    if (rec.frames() >= rec.capacity_frames) rec.reserve(64);
    sample(rec, s, controller, t);
  }
}

void World::advance_character(int i, long first, long m) {
  CharacterSlot& slot = chars_[size_t(i)];
  CharacterData& s = slot.data;
  StepFailure& f = s.failure;
  long step = first;
  try {
    for (long k = 0; k < m; ++k) {
      ++step;
      control(slot);
      s.engine->step(dt_);
      after_step(slot, i, step);
      if (!f.error.empty() || (block_stop_on_fall_ && s.fall_time >= 0)) break;
    }
  } catch (const SimulationDiverged& e) {
    f.error = "character " + std::to_string(i) + ", step " + std::to_string(step) + ": " + e.what();
  } catch (...) {
    f.failure = std::current_exception();
  }
  if (f.any()) f.failed_at = step;
  s.block_steps = step - first;
}

void World::raise_failures() {
  const StepFailure* first = nullptr;
  for (const CharacterSlot& slot : chars_) {
    const StepFailure& s = slot.data.failure;
    if (s.any() && (!first || s.failed_at < first->failed_at)) first = &s;
  }
  if (!first) return;
  // the world stays at the last step every character completed: it is unusable from here on
  if (first->failure) {
    try {
      std::rethrow_exception(first->failure);
    } catch (const std::exception& e) {
      poisoned_ = e.what();
    } catch (...) {
      poisoned_ = "unknown failure while stepping";
    }
    std::rethrow_exception(first->failure);
  }
  poisoned_ = first->error;
  throw SimulationDiverged(poisoned_);
}

void World::shared_step() {
  ++steps_;
  time_ = double(steps_) * dt_;
  try {
    for (CharacterSlot& s : chars_) control(s);
    engines_.front()->step(dt_);
    for (size_t i = 0; i < chars_.size(); ++i) after_step(chars_[i], int(i), steps_);
  } catch (const std::exception& e) {
    poisoned_ = e.what();
    throw;
  }
  for (CharacterSlot& s : chars_)
    if (!s.data.failure.error.empty()) s.data.failure.failed_at = steps_;
  raise_failures();
}

long World::advance_block(long m, bool pooled, bool stop_on_fall) {
  if (pooled && !pool_ && wanted_threads_ > 1 && chars_.size() > 1)
    pool_ = std::make_unique<StepPool>(std::min(wanted_threads_, int(chars_.size())));
  else if (pool_ && pool_->threads() < std::min(wanted_threads_, int(chars_.size())))
    pool_ = std::make_unique<StepPool>(std::min(wanted_threads_, int(chars_.size())));
  block_first_ = steps_;
  block_length_ = m;
  block_stop_on_fall_ = stop_on_fall;
  if (pool_ && pooled)
    pool_->run(int(chars_.size()), step_task_);
  else
    for (size_t i = 0; i < chars_.size(); ++i) step_task_(int(i));
  // with stop_on_fall there is at most one character, which may have stopped early
  const long taken = stop_on_fall && !chars_.empty() ? chars_.front().data.block_steps : m;
  steps_ += taken;
  time_ = double(steps_) * dt_;
  raise_failures();
  return taken;
}

long World::advance(long m, bool pooled, bool stop_on_fall) {
  if (m <= 0) return 0;
  if (!layout_.shared && !(stop_on_fall && chars_.size() > 1)) return advance_block(m, pooled, stop_on_fall);
  // lockstep: a shared world has one engine step for all, and with several characters the world must stop
  // at the very step the first of them falls
  for (long k = 0; k < m; ++k) {
    if (layout_.shared)
      shared_step();
    else
      advance_block(1, pooled, false);
    if (stop_on_fall)
      for (const CharacterSlot& s : chars_)
        if (s.data.fall_time >= 0) return k + 1;
  }
  return m;
}

long World::advance_in_blocks(long n, bool pooled, bool stop_on_fall, const std::function<void()>& interrupt,
                              long every) {
  // snapshot readers (read_recording) copy published frames meanwhile; only a reserve that moves a buffer
  // waits for them, here, before the first step
  reserve_recordings(n);
  // the interrupt is checked every `every` steps, or sooner where steps are slow (many bodies): a block is cut
  // to what takes about 0.1 s, so that Ctrl-C answers; the results do not depend on the blocking. The block
  // starts small in a new world and keeps the length it grew to from one call to the next.
  long block = every > 0 ? (interrupt ? std::min(every, interrupt_block_) : every) : std::max(1L, n);
  // characters in their own engines step one after another, each `block` steps in a row: cut to a step or two,
  // each engine starts every block with cold caches (1,000 PhysX characters cost 1.5 x as much at one step a
  // block as at 16). The floor makes Ctrl-C answer after at most kCrowdBlock steps of the whole world.
  const long crowd_floor = (!layout_.shared && chars_.size() > 1 && every > 0) ? std::min(every, kCrowdBlock) : 1L;
  block = std::max(block, crowd_floor);
  for (long done = 0; done < n;) {
    const long m = std::min(block, n - done);
    const auto t0 = std::chrono::steady_clock::now();
    const long taken = advance(m, pooled, stop_on_fall);
    done += taken;
    if (taken < m) return done;
    // a fall on the last step of a block stops the run too
    if (stop_on_fall)
      for (const CharacterSlot& s : chars_)
        if (s.data.fall_time >= 0) return done;
    if (interrupt && every > 0) {
      interrupt();
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (secs > 0.2) block = std::max(crowd_floor, long(double(m) * 0.1 / secs));
      else if (secs < 0.05 && block < every && m == block) block = std::min(every, 2 * block);
      interrupt_block_ = block;
    }
  }
  return n;
}

void World::step(long n, const std::function<void()>& interrupt, long every) {
  check_usable();
  if (n < 0 || double(n) > kMaxSteps)
    throw std::invalid_argument("step count must be >= 0 and <= " + number_text(kMaxSteps) + ", got " + std::to_string(n));
  advance_in_blocks(n, /*pooled=*/true, /*stop_on_fall=*/false, interrupt, every);
}

void World::step_on_this_thread(long n) {
  check_usable();
  if (n < 0 || double(n) > kMaxSteps)
    throw std::invalid_argument("step count must be >= 0 and <= " + number_text(kMaxSteps) + ", got " + std::to_string(n));
  advance_in_blocks(n, /*pooled=*/false, /*stop_on_fall=*/false, {}, 0);
}

void step_worlds(const std::vector<World*>& worlds, long n, int threads, const std::function<void()>& interrupt,
                 long every) {
  if (n < 0 || double(n) > kMaxSteps)
    throw std::invalid_argument("step_worlds: step count must be >= 0 and <= " + number_text(kMaxSteps) + ", got " +
                                std::to_string(n));
  if (threads < 0 || threads > kMaxThreads)
    throw std::invalid_argument("step_worlds: threads must be in [0, " + std::to_string(kMaxThreads) +
                                "] (0 = every core), got " + std::to_string(threads));
  std::map<const World*, size_t> seen;
  for (size_t i = 0; i < worlds.size(); ++i) {
    if (!worlds[i]) throw std::invalid_argument("step_worlds: world " + std::to_string(i) + " is null");
    auto it = seen.emplace(worlds[i], i);
    if (!it.second)
      throw std::invalid_argument("step_worlds: worlds " + std::to_string(it.first->second) + " and " +
                                  std::to_string(i) + " are the same World; give each World once");
  }
  // every world is held for the whole call; one busy elsewhere fails the call before any steps
  std::vector<std::unique_ptr<World::Use>> uses;
  for (World* w : worlds) uses.push_back(std::make_unique<World::Use>(*w, "stepping"));
  // worlds of an engine that may not step concurrently (one written in Python) all step on this thread
  std::vector<size_t> parallel, serial;
  for (size_t i = 0; i < worlds.size(); ++i)
    (worlds[i]->engine_description().concurrent ? parallel : serial).push_back(i);
  const int hw = int(std::max(1u, std::thread::hardware_concurrency()));
  const int t = std::max(1, std::min(int(parallel.size()), threads > 0 ? threads : hw));
  std::vector<std::exception_ptr> errors(worlds.size());
  long round = 0;
  auto step_one = [&](size_t i) {
    if (errors[i]) return;  // a world that failed stays where it failed
    try {
      worlds[i]->step_on_this_thread(round);
    } catch (...) {
      errors[i] = std::current_exception();
    }
  };
  std::function<void(int)> work = [&](int k) {
    for (size_t j = size_t(k); j < parallel.size(); j += size_t(t)) step_one(parallel[j]);
  };
  // rounds of `every` steps, the interrupt between them (each world's steps do not depend on the rounds)
  std::unique_ptr<StepPool> pool = t > 1 ? std::make_unique<StepPool>(t) : nullptr;
  const long block = interrupt && every > 0 ? every : std::max(1L, n);
  for (long done = 0; done < n; done += round) {
    round = std::min(block, n - done);
    if (pool)
      pool->run(t, work);
    else
      work(0);
    for (size_t i : serial) step_one(i);
    if (interrupt && every > 0 && done + round < n) interrupt();
  }
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

long World::run(double seconds, bool stop_on_fall, const std::function<void()>& interrupt, long every) {
  check_usable();
  return advance_in_blocks(steps_of(seconds, dt_, "run: seconds", false), /*pooled=*/true, stop_on_fall, interrupt,
                           every);
}

void World::reserve_recordings(long steps) {
  // at most one frame a step (record checks hz <= 1/dt), and the first of a run
  for (size_t r = 0; r < recordings_.size(); ++r)
    if (recording_active_[r]) {
      const double frames = std::min(double(steps), double(steps) * dt_ * recordings_[r]->hz) + 2;
      recordings_[r]->reserve(size_t(frames));
    }
}

void World::read_recording(int r, const std::function<void(const Recording&, size_t frames)>& read) const {
  // never the World's own Use: a reader must not make the owner's next call fail. The recording list changes
  // only in record() (under the lock); a recording's buffers move only in Recording::reserve, which waits for
  // the readers inside and keeps new ones out meanwhile (microseconds, at the start of a run).
  const Recording* rec = nullptr;
  {
    std::lock_guard<std::mutex> lock(recordings_mutex_);
    if (r < 0 || size_t(r) >= recordings_.size()) throw std::out_of_range(recording_range(r));
    rec = recordings_[size_t(r)].get();
  }
  for (;;) {
    rec->readers.fetch_add(1);
    struct Leave {
      const Recording& r;
      ~Leave() { r.readers.fetch_sub(1); }
    } leave{*rec};
    if (rec->open.load()) {
      read(*rec, rec->published.load(std::memory_order_acquire));
      return;
    }
    std::this_thread::yield();
  }
}

std::string World::recording_range(int r) const {
  return "recording handle " + std::to_string(r) + " is out of range: " +
         (recordings_.empty() ? std::string("the world has no recordings")
                              : "valid handles are 0.." + std::to_string(recordings_.size() - 1));
}

void World::set_max_speed(double v) {
  if (!(v > 0) || !(v <= 1e12))
    throw std::invalid_argument("max_speed must be a finite speed in (0, 1e12] m/s, got " + number_text(v));
  max_speed = v;
}

void World::set_fall_height(double h) {
  if (!std::isfinite(h) || std::fabs(h) > 1e6)
    throw std::invalid_argument("fall_height must be a finite height in [-1e6, 1e6] m, got " + number_text(h));
  fall_height = h;
}

int World::record(int c, double hz) {
  const CharacterData& s = character(c);
  if (!(hz > 0) || !(hz <= 1.0 / dt_))
    throw std::invalid_argument("record: hz must be a finite rate in (0, 1/dt = " + number_text(1.0 / dt_) +
                                "] frames per second (one frame a step at most), got " + number_text(hz));
  auto r = std::make_unique<Recording>();
  r->character = c;
  r->hz = hz;
  r->n_bodies = s.model.bodies.size();
  r->n_joints = s.model.joints.size();
  r->next_time = time_;
  r->reserve(64);
  // the pushes still under way belong to the recording too
  for (const PushRecord& p : pushes_)
    if (p.character == c && p.start + p.duration >= time_) r->pushes.push_back(p);
  {
    std::lock_guard<std::mutex> lock(recordings_mutex_);
    recordings_.push_back(std::move(r));
  }
  recording_active_.push_back(true);
  chars_[c].data.recordings.push_back(int(recordings_.size()) - 1);
  sample(*recordings_.back(), s, chars_[c].actuation.controller.get(), time_);
  return int(recordings_.size()) - 1;
}

Recording& World::recording(int r) {
  if (r < 0 || size_t(r) >= recordings_.size()) throw std::out_of_range(recording_range(r));
  return *recordings_[size_t(r)];
}

void World::stop_recording(int r) {
  recording(r);
  recording_active_[r] = false;
}

bool World::engine_mass_properties(int c, std::vector<double>* mass, std::vector<Vec3>* inertia) const {
  const CharacterData& s = character(c);
  mass->assign(s.model.bodies.size(), 0.0);
  inertia->assign(s.model.bodies.size(), Vec3::Zero());
  return s.engine->read_mass_properties(s.engine_id, mass->data(), inertia->data());
}

uint64_t World::state_hash() const {
  uint64_t h = 1469598103934665603ULL;
  auto mix = [&h](const double* d, size_t n) {
    const unsigned char* p = reinterpret_cast<const unsigned char*>(d);
    for (size_t i = 0; i < n * sizeof(double); ++i) {
      h ^= p[i];
      h *= 1099511628211ULL;
    }
  };
  for (const auto& s : chars_)
    for (const auto& b : s.data.state) {
      const double v[13] = {b.position.x(),    b.position.y(),    b.position.z(),    b.orientation.w(), b.orientation.x(),
                            b.orientation.y(), b.orientation.z(), b.velocity.x(),    b.velocity.y(),    b.velocity.z(),
                            b.angular_velocity.x(), b.angular_velocity.y(), b.angular_velocity.z()};
      mix(v, 13);
    }
  return h;
}

}  // namespace locotest
