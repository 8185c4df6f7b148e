#include "locotest/world.h"

#include <cmath>
#include <algorithm>
#include <thread>
#include <utility>
#include <cstring>

#include "locotest/controller/walk_controller.h"

namespace locotest {

World::World(const std::string& engine, double dt, const OptionMap& options, const WorldLayout& layout)
    : engine_name_(engine), dt_(dt), engine_options_(options), layout_(layout) {
  if (!std::isfinite(dt) || !(dt > 0))
    throw std::invalid_argument("dt must be a positive finite number of seconds, got " + std::to_string(dt));
  if (dt > 0.1) throw std::invalid_argument("dt must be at most 0.1 s, got " + std::to_string(dt));
  if (layout.threads < 0) throw std::invalid_argument("threads must be >= 0 (0 = every core)");
  // the first engine validates the options now, and serves the first character
  description_ = EngineRegistry::global().find(engine);
  engines_.push_back(description_->create(options));
  int threads = layout.threads > 0 ? layout.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  // an engine that may not step on several threads at once (one written in Python) steps on the caller's
  if (!description_->concurrent) threads = 1;
  if (threads > 1 && !layout.shared) pool_ = std::make_unique<StepPool>(threads);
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
    throw std::invalid_argument("terrain must be set before the first character is added (this world holds " +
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
  if (!std::isfinite(heading)) throw std::invalid_argument("heading must be finite");
  if (position && !position->allFinite()) throw std::invalid_argument("position must be finite");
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
  if (!offset.allFinite()) throw std::invalid_argument("offset must be finite");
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
  return int(chars_.size()) - 1;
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
  controller = std::make_unique<WalkController>(std::move(style));
  controller->reset(d.state.data());
}

WalkController* World::controller(int c) {
  character(c);
  return chars_[c].actuation.controller.get();
}

void World::fix_root(int c, bool fixed) {
  character(c);
  chars_[c].data.engine->fix_root(chars_[c].data.engine_id, fixed);
}

void World::hold_pose(int c, double frequency, double damping_ratio, const std::vector<Quat>& targets) {
  character(c);
  CharacterSlot& s = chars_[c];
  if (!(frequency > 0) || !std::isfinite(frequency)) throw std::invalid_argument("hold_pose: frequency must be > 0 rad/s");
  if (!(damping_ratio >= 0) || !std::isfinite(damping_ratio))
    throw std::invalid_argument("hold_pose: damping_ratio must be >= 0");
  const CharacterModel& m = s.data.model;
  if (!targets.empty() && targets.size() != m.joints.size())
    throw std::invalid_argument("hold_pose expects one target rotation per joint (" + std::to_string(m.joints.size()) +
                                "), got " + std::to_string(targets.size()));
  s.actuation.hold.set(m, frequency, damping_ratio, targets, dt_);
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
  for (const auto& t : tau)
    if (!t.allFinite()) throw std::invalid_argument("joint torques must be finite");
  extra.tau = tau;
  extra.active = true;
}

void World::set_state(int c, const std::vector<BodyState>& bodies) {
  check_usable();
  CharacterData& s = slot(c).data;
  if (bodies.size() != s.model.bodies.size()) throw std::invalid_argument("expected one state per body");
  // every engine gets the same check; some would take a NaN and fail only at the next step
  for (size_t i = 0; i < bodies.size(); ++i) {
    const BodyState& b = bodies[i];
    if (!b.position.allFinite() || !b.orientation.coeffs().allFinite() || !b.velocity.allFinite() ||
        !b.angular_velocity.allFinite())
      throw std::invalid_argument("set_state: the state of body " + std::to_string(i) + " ('" + s.model.bodies[i].name +
                                  "') is not finite (or its quaternion is zero)");
  }
  s.engine->set_bodies(s.engine_id, bodies.data());
  s.engine->read_bodies(s.engine_id, s.state.data());
  s.state_seen = false;
}

void World::push(int c, int body, const Vec3& force, const Vec3& torque, double duration) {
  CharacterSlot& s = slot(c);
  if (body < 0 || size_t(body) >= s.data.model.bodies.size()) throw std::out_of_range("push: body index out of range");
  if (!force.allFinite() || !torque.allFinite()) throw std::invalid_argument("push: force must be finite");
  if (!std::isfinite(duration) || duration <= 0) throw std::invalid_argument("push: duration must be > 0 seconds");
  Push p;
  p.body = body;
  p.force = force;
  p.torque = torque;
  p.steps_left = std::max(1L, std::lround(duration / dt_));
  s.actuation.pushes.active.push_back(p);
}

void World::capture_torques(int c, long steps) {
  character(c);
  if (steps < 0) throw std::invalid_argument("capture_torques: steps must be >= 0");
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
  if (a.hold.active) a.hold.add_torques(s.model, s.state, s.torques);
  if (a.extra.active) a.extra.add_to(s.torques);
  a.capture.record(s.torques);
  e.add_joint_torques(s.engine_id, s.torques.data());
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
  for (int r : s.recordings)
    if (recording_active_[size_t(r)] && t >= recordings_[size_t(r)].next_time - 1e-9 * dt_)
      sample(recordings_[size_t(r)], s, controller, t);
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
  reserve_recordings(n);
  const long block = every > 0 ? every : std::max(1L, n);
  for (long done = 0; done < n;) {
    const long m = std::min(block, n - done);
    const long taken = advance(m, pooled, stop_on_fall);
    done += taken;
    if (taken < m) return done;
    if (interrupt && every > 0) interrupt();
  }
  return n;
}

void World::step(long n, const std::function<void()>& interrupt, long every) {
  check_usable();
  if (n < 0) throw std::invalid_argument("step count must be >= 0, got " + std::to_string(n));
  advance_in_blocks(n, /*pooled=*/true, /*stop_on_fall=*/false, interrupt, every);
}

void World::step_on_this_thread(long n) {
  check_usable();
  if (n < 0) throw std::invalid_argument("step count must be >= 0, got " + std::to_string(n));
  advance_in_blocks(n, /*pooled=*/false, /*stop_on_fall=*/false, {}, 0);
}

void step_worlds(const std::vector<World*>& worlds, long n, int threads) {
  if (n < 0) throw std::invalid_argument("step count must be >= 0, got " + std::to_string(n));
  for (World* w : worlds)
    if (!w) throw std::invalid_argument("step_worlds: null world");
  // worlds of an engine that may not step concurrently (one written in Python) all step on this thread
  std::vector<size_t> parallel, serial;
  for (size_t i = 0; i < worlds.size(); ++i)
    (worlds[i]->engine_description().concurrent ? parallel : serial).push_back(i);
  const int hw = int(std::max(1u, std::thread::hardware_concurrency()));
  const int t = std::max(1, std::min(int(parallel.size()), threads > 0 ? threads : hw));
  std::vector<std::exception_ptr> errors(worlds.size());
  auto step_one = [&](size_t i) {
    try {
      worlds[i]->step_on_this_thread(n);
    } catch (...) {
      errors[i] = std::current_exception();
    }
  };
  auto work = [&](int k) {
    for (size_t j = size_t(k); j < parallel.size(); j += size_t(t)) step_one(parallel[j]);
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < t; ++k) pool.emplace_back(work, k);
  work(0);
  for (size_t i : serial) step_one(i);
  for (auto& th : pool) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

long World::run(double seconds, bool stop_on_fall, const std::function<void()>& interrupt, long every) {
  check_usable();
  if (!std::isfinite(seconds) || seconds < 0) throw std::invalid_argument("run: seconds must be >= 0");
  return advance_in_blocks(std::lround(seconds / dt_), /*pooled=*/true, stop_on_fall, interrupt, every);
}

void World::reserve_recordings(long steps) {
  for (size_t r = 0; r < recordings_.size(); ++r)
    if (recording_active_[r]) recordings_[r].reserve(size_t(double(steps) * dt_ * recordings_[r].hz) + 2);
}

int World::record(int c, double hz) {
  const CharacterData& s = character(c);
  if (!std::isfinite(hz) || hz <= 0) throw std::invalid_argument("record: hz must be > 0");
  Recording r;
  r.character = c;
  r.hz = hz;
  r.n_bodies = s.model.bodies.size();
  r.n_joints = s.model.joints.size();
  r.next_time = time_;
  recordings_.push_back(std::move(r));
  recording_active_.push_back(true);
  chars_[c].data.recordings.push_back(int(recordings_.size()) - 1);
  recordings_.back().reserve(64);
  sample(recordings_.back(), s, chars_[c].actuation.controller.get(), time_);
  return int(recordings_.size()) - 1;
}

Recording& World::recording(int r) {
  if (r < 0 || size_t(r) >= recordings_.size()) throw std::out_of_range("recording handle out of range");
  return recordings_[r];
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
