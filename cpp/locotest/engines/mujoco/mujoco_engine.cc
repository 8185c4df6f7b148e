// The mujoco adapter's Engine: one mjModel for every character, rebuilt when one is added or its root fixed.
// What it calls lives beside it: mj_options (the option table), mj_errors (MuJoCo errors caught), mj_build (the
// mjSpec and the model checks), mj_softness (ODE softness as solref/solimp), mj_stops (the ball joints' soft
// stops) and mj_state (body states to and from qpos/qvel, contacts).
#include "locotest/engines/mujoco/mujoco_engine.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "locotest/engine/joint_drive.h"
#include "locotest/engines/mujoco/mj_build.h"
#include "locotest/engines/mujoco/mj_character.h"
#include "locotest/engines/mujoco/mj_errors.h"
#include "locotest/engines/mujoco/mj_options.h"
#include "locotest/engines/mujoco/mj_softness.h"
#include "locotest/engines/mujoco/mj_state.h"
#include "locotest/engines/mujoco/mj_stops.h"

namespace locotest {
namespace {

using namespace mj;

static_assert(sizeof(mjtNum) == sizeof(double), "locotest needs MuJoCo built with double-precision mjtNum");

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

class MujocoEngine final : public Engine {
 public:
  explicit MujocoEngine(const OptionMap& o) {
    s_ = mujoco_options().parse("mujoco", o);
    require((s_.contact_timeconst > 0) == (s_.contact_dampratio > 0),
            "options 'contact_timeconst' and 'contact_dampratio' go together: set both (> 0) or neither");
    install_handlers();
    info_.name = "mujoco";
    info_.library = mujoco_library();
    const char* solver = s_.solver == "newton" ? "Newton" : s_.solver == "cg" ? "CG" : "PGS";
    info_.solver = std::string(solver) + ", " + s_.cone + " cone, " + s_.integrator +
                   (s_.ball_joint == "ball" ? "" : ", ball joints as hinge chains");
    info_.precision = "double";
  }

  ~MujocoEngine() override { release(); }

  const EngineInfo& info() const override { return info_; }

  OptionMap options() const override { return mujoco_options().values(s_); }


  int add_character(const CharacterModel& model, const std::vector<BodyState>& pose) override {
    check_usable();
    if (pose.size() != model.bodies.size()) throw std::invalid_argument("add_character: one pose state per body");
    // the states of the characters already here survive the rebuild
    std::vector<std::vector<BodyState>> states = all_states();
    MjCharacter ch;
    ch.model = model;
    chars_.push_back(std::move(ch));
    states.push_back(pose);
    try {
      rebuild(states);
    } catch (...) {
      chars_.pop_back();
      throw;
    }
    return int(chars_.size()) - 1;
  }

  void fix_root(int c, bool fixed) override {
    check_usable();
    MjCharacter& ch = at(c);
    if (ch.fixed == fixed) return;
    std::vector<std::vector<BodyState>> states = all_states();
    ch.fixed = fixed;
    // a held root stands still, like ODE's fixed joint after its first step
    BodyState& r = states[c][ch.model.root];
    r.velocity.setZero();
    r.angular_velocity.setZero();
    rebuild(states);
  }

  void set_bodies(int c, const BodyState* in) override {
    check_usable();
    write_state(m_, d_, at(c), in);
    if (!guarded_forward(m_, d_)) fail("mj_forward");
    check_state();
  }

  void read_bodies(int c, BodyState* out) const override {
    check_usable();
    mj::read_bodies(m_, d_, at(c), out);
  }

  void add_joint_torques(int c, const Vec3* tau) override {
    check_usable();
    const MjCharacter& ch = at(c);
    for (size_t j = 0; j < ch.model.joints.size(); ++j) {
      const Joint& jt = ch.model.joints[j];
      mjtNum* p = d_->xfrc_applied + 6 * ch.body[jt.parent] + 3;
      mjtNum* k = d_->xfrc_applied + 6 * ch.body[jt.child] + 3;
      for (int a = 0; a < 3; ++a) {
        p[a] += tau[j][a];
        k[a] -= tau[j][a];
      }
    }
  }

  std::string joint_drive() const override {
    return "each joint dof's own damping (dof_damping = kd along the dof, implicit in the euler, implicit and "
           "implicitfast integrators, explicit in rk4) with the spring kp e and kd v* as a generalized force at "
           "the step's start (explicit, as a position actuator's spring is in every MuJoCo integrator)";
  }

  void set_joint_drives(int c, const JointDrive* drives) override {
    check_usable();
    MjCharacter& ch = at(c);
    ch.drives.assign(drives, drives + ch.model.joints.size());
    ch.driven = true;
  }

  void add_body_wrench(int c, int body, const Vec3& f, const Vec3& t) override {
    check_usable();
    const MjCharacter& ch = at(c);
    if (body < 0 || size_t(body) >= ch.body.size()) throw std::out_of_range("body index out of range");
    // xfrc_applied acts at the body's CM (xipos), which is the body frame origin here
    mjtNum* w = d_->xfrc_applied + 6 * ch.body[body];
    for (int a = 0; a < 3; ++a) {
      w[a] += f[a];
      w[3 + a] += t[a];
    }
  }

  void step(double dt) override {
    check_usable();
    if (!(dt > 0) || !std::isfinite(dt)) throw std::invalid_argument("step: dt must be > 0");
    if (dt != m_->opt.timestep) {
      m_->opt.timestep = dt;
      dt_ = dt;
      apply_softness(m_, chars_, geom_char_, geom_body_, s_);
    }
    apply_soft_stops(chars_, s_, d_, dt);
    for (MjCharacter& ch : chars_)
      if (ch.driven) apply_drives(ch);
    const int bad_before = bad_warnings();
    const int full_before = d_->warning[mjWARN_CONTACTFULL].number + d_->warning[mjWARN_CNSTRFULL].number;
    if (!guarded_step(m_, d_)) fail("mj_step");
    read_contacts(m_, d_, geom_char_, geom_body_, chars_);
    std::memset(d_->xfrc_applied, 0, sizeof(mjtNum) * 6 * size_t(m_->nbody));
    for (MjCharacter& ch : chars_)
      if (ch.driven) drives_off(ch);
    if (!guarded_refresh(m_, d_)) fail("mj_kinematics");
    if (d_->warning[mjWARN_CONTACTFULL].number + d_->warning[mjWARN_CNSTRFULL].number > full_before) {
      unusable_ = std::string("MuJoCo ran out of contact/constraint memory: ") + last_warning();
      throw std::runtime_error(unusable_);
    }
    if (bad_warnings() > bad_before) {
      unusable_ = std::string("MuJoCo reports a numerical blow-up: ") + last_warning();
      throw SimulationDiverged(unusable_);
    }
    check_state();
  }

  const std::vector<Contact>& contacts(int c) const override { return at(c).contacts; }

  void set_terrain(const Terrain& t) override {
    if (!chars_.empty()) throw std::logic_error("mujoco: set_terrain after the first character");
    terrain_ = t;
  }

  bool read_mass_properties(int c, double* mass, Vec3* inertia) const override {
    const MjCharacter& ch = at(c);
    for (size_t i = 0; i < ch.body.size(); ++i) {
      const int b = ch.body[i];
      mass[i] = m_->body_mass[b];
      inertia[i] = Vec3(m_->body_inertia[3 * b], m_->body_inertia[3 * b + 1], m_->body_inertia[3 * b + 2]);
    }
    return true;
  }

  int degrees_of_freedom(int c) const override {
    const MjCharacter& ch = at(c);
    int dof = 0;
    for (int q = 0; q < m_->njnt; ++q) {
      if (std::find(ch.body.begin(), ch.body.end(), m_->jnt_bodyid[q]) == ch.body.end()) continue;
      switch (m_->jnt_type[q]) {
        case mjJNT_FREE: dof += 6; break;
        case mjJNT_BALL: dof += 3; break;
        default: dof += 1; break;
      }
    }
    return dof;
  }

 private:
  // ---- the implicit drive (set_joint_drives) ------------------------------------------------------------
  // The drive's law along each dof k of a joint (u_k its axis in the child frame: a ball joint's dofs are the
  // child's axes, a hinge chain's the hinges' current axes): tau_k = u_k.(kp e) + u_k.(kd v*) - sum_l
  // u_k.(kd u_l) qdot_l. Its diagonal damping u_k.(kd u_k) qdot_k is the dof's damping, which MuJoCo's
  // integrators (but rk4) take implicitly; the rest is qfrc_applied. A dof whose whole torque at the step's
  // start exceeds its limit gets that torque clamped, explicitly, and no damping.
  void apply_drives(MjCharacter& ch) {
    for (size_t j = 0; j < ch.model.joints.size(); ++j) {
      const JointDrive& d = ch.drives[j];
      int dofs[3];
      Vec3 u[3];
      const int n = drive_dofs(ch, j, dofs, u);
      if (!d.active) {
        for (int k = 0; k < n; ++k) m_->dof_damping[dofs[k]] = 0;
        continue;
      }
      const Joint& jt = ch.model.joints[j];
      const Quat qp = body_quat(ch.body[jt.parent]), qc = body_quat(ch.body[jt.child]);
      const Vec3 e = joint_drive_error(qp, qc, d.target);
      const Vec3 spring = d.kp.cwiseProduct(e) + d.kd.cwiseProduct(d.target_velocity);
      for (int k = 0; k < n; ++k) {
        double f = u[k].dot(spring), damping = joint_drive_gain(d.kd, u[k]);
        for (int l = 0; l < n; ++l)
          if (l != k) f -= u[k].dot(d.kd.cwiseProduct(u[l])) * d_->qvel[dofs[l]];
        const double whole = f - damping * d_->qvel[dofs[k]];
        const double limit = joint_drive_limit(d.torque_limit, u[k]);
        if (std::abs(whole) > limit) {
          f = std::clamp(whole, -limit, limit);
          damping = 0;
        }
        m_->dof_damping[dofs[k]] = damping;
        d_->qfrc_applied[dofs[k]] += f;
      }
    }
  }

  /// The dofs of joint j and their axes in the child frame. @returns how many
  int drive_dofs(const MjCharacter& ch, size_t j, int* dofs, Vec3* u) const {
    const HingeChain& hc = ch.joints[j];
    if (hc.ball_dof >= 0) {
      // a ball joint's qvel is the child's angular velocity relative to the parent, in the child's frame
      for (int k = 0; k < 3; ++k) {
        dofs[k] = hc.ball_dof + k;
        u[k] = Vec3::Unit(k);
      }
      return 3;
    }
    const Quat qc = body_quat(ch.body[ch.model.joints[j].child]);
    for (int k = 0; k < hc.n; ++k) {
      dofs[k] = hc.dof[k];
      const mjtNum* a = d_->xaxis + 3 * m_->dof_jntid[hc.dof[k]];
      u[k] = rotate_inv(qc, Vec3(a[0], a[1], a[2])).normalized();
    }
    return hc.n;
  }

  Quat body_quat(int b) const {
    const mjtNum* q = d_->xquat + 4 * b;
    return Quat(q[0], q[1], q[2], q[3]);
  }

  void drives_off(MjCharacter& ch) {
    for (size_t j = 0; j < ch.model.joints.size(); ++j) {
      int dofs[3];
      Vec3 u[3];
      const int n = drive_dofs(ch, j, dofs, u);
      for (int k = 0; k < n; ++k) {
        m_->dof_damping[dofs[k]] = 0;
        d_->qfrc_applied[dofs[k]] = 0;
      }
    }
    ch.driven = false;
  }

  // ---- model building ---------------------------------------------------------------------------------
  void release() {
    if (d_) mj_deleteData(d_);
    if (m_) mj_deleteModel(m_);
    d_ = nullptr;
    m_ = nullptr;
  }

  std::vector<std::vector<BodyState>> all_states() const {
    std::vector<std::vector<BodyState>> out(chars_.size());
    for (size_t c = 0; c < chars_.size(); ++c) {
      if (chars_[c].body.empty()) continue;
      out[c].resize(chars_[c].model.bodies.size());
      read_bodies(int(c), out[c].data());
    }
    return out;
  }

  /// Builds one mjModel holding every character; each character is moved to states[c].
  void rebuild(const std::vector<std::vector<BodyState>>& states) {
    mjSpec* spec = mj_makeSpec();
    if (!spec) throw std::runtime_error("mujoco: mj_makeSpec failed");
    struct SpecOwner {
      mjSpec* s;
      ~SpecOwner() { mj_deleteSpec(s); }
    } owner{spec};

    std::vector<Built> built;
    build_spec(spec, chars_, terrain_, s_, dt_, states, &built);
    mjModel* model = nullptr;
    if (!guarded_compile(spec, &model)) fail("mj_compile");
    if (!model) throw std::runtime_error(std::string("mujoco: model compilation failed: ") + mjs_getError(spec));
    mjData* data = nullptr;
    if (!guarded_make_data(model, &data) || !data) {
      mj_deleteModel(model);
      fail("mj_makeData");
    }
    release();
    m_ = model;
    d_ = data;
    try {
      finish_rebuild(built, states);
    } catch (const SimulationDiverged&) {
      throw;
    } catch (const std::exception& e) {
      // the old model is gone and the new one is not right: nothing is safe to step any more
      if (unusable_.empty()) unusable_ = e.what();
      throw;
    }
  }

  void finish_rebuild(const std::vector<Built>& built, const std::vector<std::vector<BodyState>>& states) {
    assign_ids(m_, built, s_, chars_, &geom_char_, &geom_body_);
    verify_model(m_, chars_);
    apply_softness(m_, chars_, geom_char_, geom_body_, s_);
    for (size_t c = 0; c < chars_.size(); ++c) write_state(m_, d_, chars_[c], states[c].data());
    if (!guarded_forward(m_, d_)) fail("mj_forward");
    check_state();
  }

  int bad_warnings() const {
    return d_->warning[mjWARN_BADQACC].number + d_->warning[mjWARN_BADQVEL].number +
           d_->warning[mjWARN_BADQPOS].number;
  }

  void check_state() {
    for (int i = 0; i < m_->nq; ++i)
      if (!std::isfinite(d_->qpos[i])) {
        unusable_ = "MuJoCo state is not finite (qpos)";
        throw SimulationDiverged(unusable_);
      }
    for (int i = 0; i < m_->nv; ++i)
      if (!std::isfinite(d_->qvel[i])) {
        unusable_ = "MuJoCo state is not finite (qvel)";
        throw SimulationDiverged(unusable_);
      }
  }

  [[noreturn]] void fail(const char* where) {
    unusable_ = std::string("MuJoCo error in ") + where + ": " + last_error();
    throw std::runtime_error(unusable_);
  }

  void check_usable() const {
    if (!unusable_.empty()) throw std::runtime_error("the mujoco engine is unusable after an earlier failure: " + unusable_);
  }

  MjCharacter& at(int c) {
    return character_record(chars_, c);
  }
  const MjCharacter& at(int c) const {
    return character_record(chars_, c);
  }

  MjSettings s_;
  EngineInfo info_;
  double dt_ = 0.0005;  ///< the step the model is compiled for until step() says otherwise
  mjModel* m_ = nullptr;
  mjData* d_ = nullptr;
  std::vector<MjCharacter> chars_;
  Terrain terrain_;
  std::vector<int> geom_char_, geom_body_;
  std::string unusable_;
};

}  // namespace

EngineDescription describe_mujoco_engine() {
  EngineDescription d;
  d.name = "mujoco";
  d.library = mujoco_library();
  d.solver = "Newton, pyramidal cone, Euler (by default)";
  d.options = mujoco_options().specs();
  d.profile_entry_points = {"mj_step", "mj_contactForce", "mj_kinematics"};
  d.create = [](const OptionMap& o) -> std::unique_ptr<Engine> { return std::make_unique<MujocoEngine>(o); };
  return d;
}

}  // namespace locotest
