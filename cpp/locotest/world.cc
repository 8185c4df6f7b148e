#include "locotest/world.h"

#include <cmath>
#include <algorithm>
#include <thread>
#include <cstring>

#include "locotest/controller/walk_controller.h"

namespace locotest {

CharacterSlot::CharacterSlot() = default;
CharacterSlot::~CharacterSlot() = default;
CharacterSlot::CharacterSlot(CharacterSlot&&) noexcept = default;
CharacterSlot& CharacterSlot::operator=(CharacterSlot&&) noexcept = default;

void Recording::reserve(size_t extra) {
  // grow geometrically, so many short runs do not reallocate every time
  size_t f = frames() + extra;
  if (f <= time.capacity()) return;
  f = std::max(f, 2 * time.capacity());
  time.reserve(f);
  com_world.reserve(f * n_bodies * 3);
  com_root.reserve(f * n_bodies * 3);
  orientation.reserve(f * n_bodies * 4);
  root_position.reserve(f * 3);
  root_orientation.reserve(f * 4);
  heading.reserve(f);
  stance.reserve(f);
  phase.reserve(f);
  cycle.reserve(f);
  grf.reserve(f * 6);
  joint_angles.reserve(f * n_joints * 3);
}

World::World(const std::string& engine, double dt, const OptionMap& options, const WorldLayout& layout)
    : engine_name_(engine), dt_(dt), engine_options_(options), layout_(layout) {
  if (!std::isfinite(dt) || !(dt > 0))
    throw std::invalid_argument("dt must be a positive finite number of seconds, got " + std::to_string(dt));
  if (dt > 0.1) throw std::invalid_argument("dt must be at most 0.1 s, got " + std::to_string(dt));
  if (layout.threads < 0) throw std::invalid_argument("threads must be >= 0 (0 = every core)");
  // the first engine validates the options now, and serves the first character
  engines_.push_back(EngineRegistry::builtin().create(engine, options));
  int threads = layout.threads > 0 ? layout.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  if (threads > 1 && !layout.shared) pool_ = std::make_unique<StepPool>(threads);
  step_task_ = [this](int i) { advance_character(i, block_first_, block_length_); };
}

World::~World() = default;

const CharacterSlot& World::character(int c) const {
  if (c < 0 || size_t(c) >= chars_.size())
    throw std::out_of_range("character handle " + std::to_string(c) + " out of range (world has " +
                            std::to_string(chars_.size()) + ")");
  return chars_[c];
}

void World::check_usable() const {
  if (!poisoned_.empty()) throw std::runtime_error("this World is unusable after an earlier failure: " + poisoned_);
}

int World::add_character(const CharacterModel& model, const std::optional<Vec3>& position, double heading,
                         bool use_start_state, const Vec3& offset) {
  check_usable();
  if (!std::isfinite(heading)) throw std::invalid_argument("heading must be finite");
  if (position && !position->allFinite()) throw std::invalid_argument("position must be finite");
  CharacterSlot slot;
  slot.model = model;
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
  if (layout_.shared || !first_engine_used_) {
    slot.engine = engines_.front().get();
  } else {
    engines_.push_back(EngineRegistry::builtin().create(engine_name_, engine_options_));
    slot.engine = engines_.back().get();
  }
  first_engine_used_ = true;
  slot.engine_id = slot.engine->add_character(slot.model, pose);
  slot.state.resize(model.bodies.size());
  slot.engine->read_bodies(slot.engine_id, slot.state.data());
  slot.torques.assign(model.joints.size(), Vec3::Zero());
  slot.extra_torques.assign(model.joints.size(), Vec3::Zero());
  slot.foot_side = foot_sides(model);
  slot.pushes.reserve(8);
  chars_.push_back(std::move(slot));
  return int(chars_.size()) - 1;
}

void World::set_controller(int c, const ControllerSpec& spec) {
  check_usable();
  character(c);
  CharacterSlot& s = chars_[c];
  std::shared_ptr<const CompiledStyle> style;
  if (s.model.fingerprint != 0 && spec.fingerprint != 0) {
    std::shared_ptr<const CompiledStyle>& cached = styles_[{s.model.fingerprint, spec.fingerprint}];
    if (!cached) cached = CompiledStyle::compile(s.model, spec);
    style = cached;
  } else {
    style = CompiledStyle::compile(s.model, spec);
  }
  s.controller = std::make_unique<WalkController>(std::move(style));
  s.controller->reset(s.state.data());
}

WalkController* World::controller(int c) {
  character(c);
  return chars_[c].controller.get();
}

void World::fix_root(int c, bool fixed) {
  character(c);
  chars_[c].engine->fix_root(chars_[c].engine_id, fixed);
}

void World::hold_pose(int c, double frequency, double damping_ratio, const std::vector<Quat>& targets) {
  character(c);
  CharacterSlot& s = chars_[c];
  if (!(frequency > 0) || !std::isfinite(frequency)) throw std::invalid_argument("hold_pose: frequency must be > 0 rad/s");
  if (!(damping_ratio >= 0) || !std::isfinite(damping_ratio))
    throw std::invalid_argument("hold_pose: damping_ratio must be >= 0");
  const CharacterModel& m = s.model;
  if (!targets.empty() && targets.size() != m.joints.size())
    throw std::invalid_argument("hold_pose expects one target rotation per joint (" + std::to_string(m.joints.size()) +
                                "), got " + std::to_string(targets.size()));
  s.hold_kp.assign(m.joints.size(), Vec3::Zero());
  s.hold_kd.assign(m.joints.size(), Vec3::Zero());
  for (size_t j = 0; j < m.joints.size(); ++j) {
    const Vec3 at = m.bodies[m.joints[j].parent].position + m.joints[j].anchor_parent;
    Mat3 inertia = Mat3::Zero();
    for (size_t b = 0; b < m.bodies.size(); ++b) {
      // is body b in the subtree hanging from joint j?
      int k = int(b);
      while (k >= 0 && k != m.joints[j].child) k = m.bodies[k].parent_joint < 0 ? -1 : m.joints[m.bodies[k].parent_joint].parent;
      if (k < 0) continue;
      const Vec3 r = m.bodies[b].position - at;
      inertia += Mat3(m.bodies[b].inertia.asDiagonal()) +
                 m.bodies[b].mass * (r.squaredNorm() * Mat3::Identity() - r * r.transpose());
    }
    s.hold_kp[j] = inertia.diagonal() * frequency * frequency;
    s.hold_kd[j] = 2.0 * damping_ratio * frequency * inertia.diagonal();
    // explicit damping is stable only while kd dt / I < 2 for the lightest body it acts on
    const Vec3 own = m.bodies[m.joints[j].child].inertia.cwiseMin(m.bodies[m.joints[j].parent].inertia);
    s.hold_kd[j] = s.hold_kd[j].cwiseMin(0.25 * own / dt_);
  }
  s.hold_target = targets.empty() ? std::vector<Quat>(m.joints.size(), Quat::Identity()) : targets;
  s.hold = true;
}

void World::release_pose(int c) { chars_.at(size_t(c)).hold = false; }

void World::set_joint_torques(int c, const std::vector<Vec3>& tau) {
  CharacterSlot& s = chars_.at(size_t(c));
  if (tau.empty()) {
    s.has_extra_torques = false;
    std::fill(s.extra_torques.begin(), s.extra_torques.end(), Vec3::Zero());
    return;
  }
  if (tau.size() != s.model.joints.size())
    throw std::invalid_argument("expected one torque per joint (" + std::to_string(s.model.joints.size()) + "), got " +
                                std::to_string(tau.size()));
  for (const auto& t : tau)
    if (!t.allFinite()) throw std::invalid_argument("joint torques must be finite");
  s.extra_torques = tau;
  s.has_extra_torques = true;
}

void World::set_state(int c, const std::vector<BodyState>& bodies) {
  check_usable();
  CharacterSlot& s = chars_.at(size_t(c));
  if (bodies.size() != s.model.bodies.size()) throw std::invalid_argument("expected one state per body");
  s.engine->set_bodies(s.engine_id, bodies.data());
  s.engine->read_bodies(s.engine_id, s.state.data());
  s.state_seen = false;
}

void World::push(int c, int body, const Vec3& force, const Vec3& torque, double duration) {
  CharacterSlot& s = chars_.at(size_t(c));
  if (body < 0 || size_t(body) >= s.model.bodies.size()) throw std::out_of_range("push: body index out of range");
  if (!force.allFinite() || !torque.allFinite()) throw std::invalid_argument("push: force must be finite");
  if (!std::isfinite(duration) || duration <= 0) throw std::invalid_argument("push: duration must be > 0 seconds");
  Push p;
  p.body = body;
  p.force = force;
  p.torque = torque;
  p.steps_left = std::max(1L, std::lround(duration / dt_));
  s.pushes.push_back(p);
}

namespace {

// the PD of a joint towards a target rotation, per child-frame axis, in the joint convention (+tau on the parent)
Vec3 hold_torque(const BodyState& p, const BodyState& c, const Quat& target, const Vec3& kp, const Vec3& kd) {
  const Quat qr = p.orientation.conjugate() * c.orientation;
  Quat qe = qr.conjugate() * target;
  if (qe.w() < 0) qe.coeffs() *= -1;
  const Vec3 v(qe.x(), qe.y(), qe.z());
  const double s = v.norm();
  const Vec3 e = s < 1e-12 ? Vec3::Zero() : Vec3(2.0 * std::asin(std::min(s, 1.0)) * v / s);
  const Vec3 w_rel = rotate_inv(c.orientation, c.angular_velocity - p.angular_velocity);
  const Vec3 on_child = kp.cwiseProduct(e) - kd.cwiseProduct(w_rel);
  return -rotate(c.orientation, on_child);
}

}  // namespace

void World::capture_torques(int c, long steps) {
  character(c);
  if (steps < 0) throw std::invalid_argument("capture_torques: steps must be >= 0");
  CharacterSlot& s = chars_[c];
  s.captured.clear();
  s.captured.reserve(size_t(steps) * s.model.joints.size());
  s.capturing = true;
}

void World::replay_torques(int c, std::vector<Vec3> torques) {
  character(c);
  CharacterSlot& s = chars_[c];
  if (torques.size() % s.model.joints.size() != 0)
    throw std::invalid_argument("replay_torques: expected a whole number of steps of " +
                                std::to_string(s.model.joints.size()) + " joint torques");
  s.replay = std::move(torques);
  s.replay_pos = 0;
}

void World::control(CharacterSlot& s) {
  Engine& e = *s.engine;
  const std::vector<Contact>& prev = e.contacts(s.engine_id);
  if (!s.replay.empty()) {
    const size_t nj = s.torques.size();
    if (s.replay_pos + nj <= s.replay.size()) {
      std::copy(s.replay.begin() + long(s.replay_pos), s.replay.begin() + long(s.replay_pos + nj), s.torques.begin());
      s.replay_pos += nj;
    } else {
      std::fill(s.torques.begin(), s.torques.end(), Vec3::Zero());
    }
  } else if (s.controller) {
    s.controller->compute(s.state.data(), prev.data(), int(prev.size()), s.torques.data(), s.state_seen);
  } else {
    std::fill(s.torques.begin(), s.torques.end(), Vec3::Zero());
  }
  if (s.hold)
    for (size_t j = 0; j < s.model.joints.size(); ++j) {
      const Joint& jt = s.model.joints[j];
      s.torques[j] += hold_torque(s.state[jt.parent], s.state[jt.child], s.hold_target[j], s.hold_kp[j], s.hold_kd[j]);
    }
  if (s.has_extra_torques)
    for (size_t j = 0; j < s.torques.size(); ++j) s.torques[j] += s.extra_torques[j];
  if (s.capturing) {
    if (s.captured.size() + s.torques.size() <= s.captured.capacity())
      s.captured.insert(s.captured.end(), s.torques.begin(), s.torques.end());
    else
      s.capturing = false;  // the reserved steps are done
  }
  e.add_joint_torques(s.engine_id, s.torques.data());
  for (size_t k = 0; k < s.pushes.size();) {
    Push& p = s.pushes[k];
    e.add_body_wrench(s.engine_id, p.body, p.force, p.torque);
    if (--p.steps_left <= 0) {
      s.pushes[k] = s.pushes.back();
      s.pushes.pop_back();
    } else {
      ++k;
    }
  }
}

void World::after_step(CharacterSlot& s, int index, long step) {
  const double t = double(step) * dt_;  // the time at the end of this step
  s.engine->read_bodies(s.engine_id, s.state.data());
  s.state_seen = false;
  for (size_t b = 0; b < s.state.size(); ++b) {
    const BodyState& st = s.state[b];
    const bool finite = st.position.allFinite() && st.orientation.coeffs().allFinite() && st.velocity.allFinite() &&
                        st.angular_velocity.allFinite();
    if (!finite || st.velocity.norm() > max_speed) {
      s.error = "simulation diverged at t = " + std::to_string(t) + " s (step " + std::to_string(step) +
                "): body '" + s.model.bodies[b].name + "' of character " + std::to_string(index) +
                (finite ? " moves at " + std::to_string(st.velocity.norm()) + " m/s (limit " +
                              std::to_string(max_speed) + ")"
                        : " has a non-finite state");
      return;
    }
  }
  const std::vector<Contact>& now = s.engine->contacts(s.engine_id);
  if (s.controller) {
    s.controller->post_step(s.state.data(), now.data(), int(now.size()), dt_);
    s.state_seen = true;
  }
  if (s.fall_time < 0) {
    bool fell = s.state[s.model.root].position.y() < fall_height;
    for (const Contact& ct : now)
      if (s.foot_side[size_t(ct.body)] < 0) fell = true;
    if (fell) s.fall_time = t;
  }
  for (int r : s.recordings)
    if (recording_active_[size_t(r)] && t >= recordings_[size_t(r)].next_time - 1e-9 * dt_)
      sample(recordings_[size_t(r)], t);
}

void World::advance_character(int i, long first, long m) {
  CharacterSlot& s = chars_[size_t(i)];
  long step = first;
  try {
    for (long k = 0; k < m; ++k) {
      ++step;
      control(s);
      s.engine->step(dt_);
      after_step(s, i, step);
      if (!s.error.empty() || (block_stop_on_fall_ && s.fall_time >= 0)) break;
    }
  } catch (const SimulationDiverged& e) {
    s.error = "character " + std::to_string(i) + ", step " + std::to_string(step) + ": " + e.what();
  } catch (...) {
    s.failure = std::current_exception();
  }
  if (!s.error.empty() || s.failure) s.failed_at = step;
  s.block_steps = step - first;
}

void World::raise_failures() {
  const CharacterSlot* first = nullptr;
  for (const CharacterSlot& s : chars_)
    if ((!s.error.empty() || s.failure) && (!first || s.failed_at < first->failed_at)) first = &s;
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
    if (!s.error.empty()) s.failed_at = steps_;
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
  const long taken = stop_on_fall && !chars_.empty() ? chars_.front().block_steps : m;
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
        if (s.fall_time >= 0) return k + 1;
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
  const int hw = int(std::max(1u, std::thread::hardware_concurrency()));
  const int t = std::max(1, std::min(int(worlds.size()), threads > 0 ? threads : hw));
  std::vector<std::exception_ptr> errors(worlds.size());
  auto work = [&](int k) {
    for (size_t i = size_t(k); i < worlds.size(); i += size_t(t)) {
      try {
        worlds[i]->step_on_this_thread(n);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < t; ++k) pool.emplace_back(work, k);
  work(0);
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
  const CharacterSlot& s = character(c);
  if (!std::isfinite(hz) || hz <= 0) throw std::invalid_argument("record: hz must be > 0");
  Recording r;
  r.character = c;
  r.hz = hz;
  r.n_bodies = s.model.bodies.size();
  r.n_joints = s.model.joints.size();
  r.next_time = time_;
  recordings_.push_back(std::move(r));
  recording_active_.push_back(true);
  chars_[c].recordings.push_back(int(recordings_.size()) - 1);
  recordings_.back().reserve(64);
  sample(recordings_.back(), time_);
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

void World::sample(Recording& r, double time) {
  const CharacterSlot& s = chars_[r.character];
  const BodyState& root = s.state[s.model.root];
  const Quat H = heading_of(root.orientation);
  r.time.push_back(time);
  for (const BodyState& b : s.state) {
    const Vec3 rel = rotate_inv(H, b.position - root.position);
    for (int k = 0; k < 3; ++k) {
      r.com_world.push_back(b.position[k]);
      r.com_root.push_back(rel[k]);
    }
    r.orientation.push_back(b.orientation.w());
    r.orientation.push_back(b.orientation.x());
    r.orientation.push_back(b.orientation.y());
    r.orientation.push_back(b.orientation.z());
  }
  for (int k = 0; k < 3; ++k) r.root_position.push_back(root.position[k]);
  r.root_orientation.push_back(root.orientation.w());
  r.root_orientation.push_back(root.orientation.x());
  r.root_orientation.push_back(root.orientation.y());
  r.root_orientation.push_back(root.orientation.z());
  r.heading.push_back(heading_angle(root.orientation));
  if (s.controller) {
    r.stance.push_back(s.controller->stance());
    r.phase.push_back(s.controller->phase());
    r.cycle.push_back(s.controller->cycle());
  } else {
    r.stance.push_back(-1);
    r.phase.push_back(0.0);
    r.cycle.push_back(0);
  }
  Vec3 f[2] = {Vec3::Zero(), Vec3::Zero()};
  for (const Contact& ct : s.engine->contacts(s.engine_id)) {
    // toes count with their foot
    const int side = ct.body >= 0 ? s.foot_side[size_t(ct.body)] : -1;
    if (side >= 0) f[side] += ct.force;
  }
  for (int side = 0; side < 2; ++side)
    for (int k = 0; k < 3; ++k) r.grf.push_back(f[side][k]);
  for (size_t j = 0; j < s.model.joints.size(); ++j) {
    const Joint& jt = s.model.joints[j];
    const Vec3 a = joint_coordinates(s.model, int(j), s.state[jt.parent].orientation, s.state[jt.child].orientation);
    for (int k = 0; k < 3; ++k) r.joint_angles.push_back(a[k]);
  }
  r.next_time += 1.0 / r.hz;
}

bool World::engine_mass_properties(int c, std::vector<double>* mass, std::vector<Vec3>* inertia) const {
  const CharacterSlot& s = character(c);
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
    for (const auto& b : s.state) {
      const double v[13] = {b.position.x(),    b.position.y(),    b.position.z(),    b.orientation.w(), b.orientation.x(),
                            b.orientation.y(), b.orientation.z(), b.velocity.x(),    b.velocity.y(),    b.velocity.z(),
                            b.angular_velocity.x(), b.angular_velocity.y(), b.angular_velocity.z()};
      mix(v, 13);
    }
  return h;
}

}  // namespace locotest
