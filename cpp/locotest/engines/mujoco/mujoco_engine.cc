#include "locotest/engines/mujoco/mujoco_engine.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include <Eigen/SVD>

#include "locotest/core/joint_coordinates.h"

namespace locotest {
namespace {

static_assert(sizeof(mjtNum) == sizeof(double), "locotest needs MuJoCo built with double-precision mjtNum");

// ---- MuJoCo errors never unwind C++ through C frames ----------------------------------------------------
// mju_user_error must not return; the handler jumps back to the guard that made the call, which then throws.
thread_local std::jmp_buf* t_jump = nullptr;
thread_local char t_error[1024];
thread_local char t_warning[1024];

extern "C" void locotest_mujoco_error(const char* msg) {
  std::snprintf(t_error, sizeof(t_error), "%s", msg ? msg : "(no message)");
  if (t_jump) std::longjmp(*t_jump, 1);
  // an error outside a guarded call has no frame of ours to return to
  std::fprintf(stderr, "locotest: MuJoCo error outside a guarded call: %s\n", t_error);
  std::abort();
}

// warnings are counted in mjData::warning and checked after each step; keep them off stdout
extern "C" void locotest_mujoco_warning(const char* msg) {
  std::snprintf(t_warning, sizeof(t_warning), "%s", msg ? msg : "");
}

void install_handlers() {
  if (mju_user_error != &locotest_mujoco_error) mju_user_error = &locotest_mujoco_error;
  if (mju_user_warning != &locotest_mujoco_warning) mju_user_warning = &locotest_mujoco_warning;
}

/// Runs fn(arg) with MuJoCo errors caught. fn must be a plain function calling MuJoCo only: a longjmp out
/// of it skips its frame, so it must hold nothing with a destructor.
bool guarded(void (*fn)(void*), void* arg) {
  install_handlers();
  std::jmp_buf here;
  std::jmp_buf* outer = t_jump;
  t_jump = &here;
  if (setjmp(here) != 0) {
    t_jump = outer;
    return false;
  }
  fn(arg);
  t_jump = outer;
  return true;
}

struct MjCall {
  const mjModel* m;
  mjData* d;
};
void call_step(void* a) { mj_step(static_cast<MjCall*>(a)->m, static_cast<MjCall*>(a)->d); }
void call_forward(void* a) { mj_forward(static_cast<MjCall*>(a)->m, static_cast<MjCall*>(a)->d); }
// positions and velocities of every body for the new qpos/qvel, without collision or constraint solving
void call_refresh(void* a) {
  auto* c = static_cast<MjCall*>(a);
  mj_kinematics(c->m, c->d);
  mj_comPos(c->m, c->d);
  mj_comVel(c->m, c->d);
}
struct CompileCall {
  mjSpec* spec;
  mjModel* model;
};
void call_compile(void* a) {
  auto* c = static_cast<CompileCall*>(a);
  c->model = mj_compile(c->spec, nullptr);
}
struct MakeDataCall {
  const mjModel* m;
  mjData* d;
};
void call_make_data(void* a) {
  auto* c = static_cast<MakeDataCall*>(a);
  c->d = mj_makeData(c->m);
}

// ---- settings -----------------------------------------------------------------------------------------
// every figure is a default an option can change; docs/engines.md (## mujoco) gives the reasons
struct MjSettings {
  double gravity;
  std::string integrator, solver, cone;
  long iterations, ls_iterations;
  double tolerance, friction, contact_mass, contact_timeconst, contact_dampratio;
  double contact_dmin, contact_dmax, contact_width, contact_midpoint, contact_power;
  double limit_timeconst, limit_dampratio, limit_dmin, limit_dmax, limit_width;
  std::string ball_joint, cardan_branch, stop_axes;
  double armature;
};

OptionTable<MjSettings> mujoco_option_table() {
  using S = MjSettings;
  const Bounds imp = Bounds::closed(mjMINIMP, mjMAXIMP);
  OptionTable<S> t;
  t.number("gravity", &S::gravity, -9.8, Bounds::closed(-1000, 1000), "vertical gravity (m/s^2), the original's")
      .word("integrator", &S::integrator, "euler", {"euler", "implicit", "implicitfast", "rk4"},
            "semi-implicit Euler is ODE's dWorldStep integrator; nothing has joint damping for implicitfast to treat")
      .word("solver", &S::solver, "newton", {"newton", "cg", "pgs"},
            "Newton with a tight tolerance gets close to ODE's exact LCP")
      .word("cone", &S::cone, "pyramidal", {"pyramidal", "elliptic"},
            "friction cone; ODE's approximation-1 friction is a pyramid")
      .integer("iterations", &S::iterations, 100L, Bounds::closed(1, 100000), "solver iterations")
      .integer("ls_iterations", &S::ls_iterations, 50L, Bounds::closed(1, 100000), "line-search iterations")
      .number("tolerance", &S::tolerance, 1e-10, Bounds::closed(0, 1), "solver tolerance (early termination)")
      .number("friction", &S::friction, -1, Bounds::closed(-1, 1e6), "Coulomb friction; < 0: min(body, ground), as the original")
      .number("contact_mass", &S::contact_mass, 5.0, Bounds::closed_open(1e-6, 1e6),
              "kg: turns ODE's mass-independent contact spring into MuJoCo's reference per unit effective mass")
      .number("contact_timeconst", &S::contact_timeconst, 0, Bounds::closed(0, 1e3),
              "> 0 (with contact_dampratio): one solref for every contact instead of the ODE-derived ones")
      .number("contact_dampratio", &S::contact_dampratio, 0, Bounds::closed(0, 1e3),
              "> 0 (with contact_timeconst): damping ratio of that solref")
      .number("contact_dmin", &S::contact_dmin, 0.99, imp, "contact impedance at zero penetration")
      .number("contact_dmax", &S::contact_dmax, 0.99, imp, "contact impedance at contact_width")
      .number("contact_width", &S::contact_width, 0.001, Bounds::closed(0, 1), "penetration (m) over which impedance moves")
      .number("contact_midpoint", &S::contact_midpoint, 0.5, Bounds{0, 1, true, true}, "impedance curve midpoint")
      .number("contact_power", &S::contact_power, 2.0, Bounds::closed(1, 100), "impedance curve power")
      .number("limit_timeconst", &S::limit_timeconst, 0.001, Bounds::above(0),
              "hinge and universal stops are hard in ODE (ERP 0.2, CFM 1e-10): the stiffest safe reference")
      .number("limit_dampratio", &S::limit_dampratio, 1.0, Bounds::above(0), "damping ratio of hard stops")
      .number("limit_dmin", &S::limit_dmin, 0.99, imp, "stop impedance at zero violation")
      .number("limit_dmax", &S::limit_dmax, 0.99, imp, "stop impedance at limit_width")
      .number("limit_width", &S::limit_width, 0.001, Bounds::closed(0, 1), "violation over which impedance moves")
      .word("ball_joint", &S::ball_joint, "ball", {"ball", "hinges"},
            "a MuJoCo ball joint has no gimbal lock; 'hinges' is the three-hinge Cardan chain (singular at "
            "phi1 = +-pi/2; docs/controller.md, Q2)")
      .word("cardan_branch", &S::cardan_branch, "nearest", {"nearest", "principal"},
            "Cardan triple the soft stops read: 'principal' (ODE's Euler-motor angles) or 'nearest' to the stops")
      .word("stop_axes", &S::stop_axes, "gradient", {"gradient", "motor"},
            "soft-stop torques along each Cardan angle's gradient (conservative) or the motor axes (ODE's rows)")
      .number("armature", &S::armature, 0.0, Bounds::closed(0, 1e3),
              "rotor inertia on every ball-joint and hinge dof; only the 'hinges' chain needs it");
  return t;
}

const OptionTable<MjSettings>& mujoco_options() {
  static const OptionTable<MjSettings> t = mujoco_option_table();
  return t;
}

std::string mujoco_library() {
#ifdef LOCOTEST_MUJOCO_VERSION
  return std::string("MuJoCo ") + LOCOTEST_MUJOCO_VERSION;
#else
  return std::string("MuJoCo ") + mj_versionString();
#endif
}

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

// ---- per-character bookkeeping --------------------------------------------------------------------------
struct HingeChain {
  int n = 0;                 ///< hinges: 1 hinge, 2 universal, 3 ball as a Cardan chain; 0 for a ball joint
  int qpos[3] = {-1, -1, -1};
  int dof[3] = {-1, -1, -1};
  Vec3 axis[3];              ///< in the identity pose (parent = child = world axes)
  int ball_qpos = -1, ball_dof = -1;  ///< a MuJoCo ball joint
};

/// The soft stops of one ball joint, ODE style: per Cardan coordinate a spring-damper acting only past a stop.
struct SoftStops {
  int joint = -1;
  bool active[3] = {false, false, false};
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  double erp = 0.2, cfm = 0.1;
  /// Sum of the excursions of phi beyond the active stops (0 inside them).
  double violation(const Vec3& phi) const {
    double v = 0;
    for (int k = 0; k < 3; ++k)
      if (active[k]) v += std::max(0.0, std::max(phi[k] - hi[k], lo[k] - phi[k]));
    return v;
  }
};

constexpr double kMaxStopGain = 3.0;

double wrap_angle(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a <= -M_PI) a += 2 * M_PI;
  return a;
}

struct MjCharacter {
  CharacterModel model;
  bool fixed = false;
  std::vector<int> body;  ///< MuJoCo body id per character body
  int root_qpos = -1, root_dof = -1;
  std::vector<HingeChain> joints;
  std::vector<SoftStops> stops;
  std::vector<Contact> contacts;
};

/// The spec elements of one character while its model is being built (their compiled ids come after).
struct Built {
  std::vector<mjsBody*> bodies;
  std::vector<std::array<mjsJoint*, 3>> joints;
  mjsJoint* root_joint = nullptr;
  std::vector<std::pair<mjsGeom*, int>> geoms;
};

// which coordinates of joint_coordinates() each hinge of the chain takes, in chain order
void chain_layout(const Joint& j, const CharacterQuirks& q, int* n, Vec3 axes[3], int coord[3]) {
  switch (j.type) {
    case JointType::kHinge:
      *n = 1;
      axes[0] = j.axis;
      coord[0] = 0;
      break;
    case JointType::kUniversal:
      *n = 2;
      if (q.universal_axes_reversed) {
        // docs/controller.md, Q1: q_rel = Q(beta, b) Q(alpha, a): first about the child axis b, then about the
        // parent axis a
        axes[0] = j.axis_b;
        coord[0] = 1;
        axes[1] = j.axis_a;
        coord[1] = 0;
      } else {
        axes[0] = j.axis_a;
        coord[0] = 0;
        axes[1] = j.axis_b;
        coord[1] = 1;
      }
      break;
    case JointType::kBall:
      // q_rel = Q(phi0, swing1) Q(phi1, swing2) Q(phi2, twist): the Cardan chain of ODE's Euler motor
      *n = 3;
      axes[0] = j.swing1;
      axes[1] = j.swing2;
      axes[2] = j.twist;
      for (int k = 0; k < 3; ++k) coord[k] = k;
      break;
  }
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
    write_state(at(c), in);
    MjCall call{m_, d_};
    if (!guarded(&call_forward, &call)) fail("mj_forward");
    check_state();
  }

  void read_bodies(int c, BodyState* out) const override {
    check_usable();
    const MjCharacter& ch = at(c);
    for (size_t i = 0; i < ch.body.size(); ++i) {
      const int b = ch.body[i];
      const mjtNum* p = d_->xipos + 3 * b;
      const mjtNum* q = d_->xquat + 4 * b;
      mjtNum v[6];
      // world-oriented 6D velocity at the body's CM (rot:lin)
      mj_objectVelocity(m_, d_, mjOBJ_BODY, b, v, 0);
      out[i].position = Vec3(p[0], p[1], p[2]);
      out[i].orientation = Quat(q[0], q[1], q[2], q[3]);
      out[i].velocity = Vec3(v[3], v[4], v[5]);
      out[i].angular_velocity = Vec3(v[0], v[1], v[2]);
    }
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
      apply_softness();
    }
    apply_soft_stops(dt);
    const int bad_before = bad_warnings();
    const int full_before = d_->warning[mjWARN_CONTACTFULL].number + d_->warning[mjWARN_CNSTRFULL].number;
    MjCall call{m_, d_};
    if (!guarded(&call_step, &call)) fail("mj_step");
    read_contacts();
    std::memset(d_->xfrc_applied, 0, sizeof(mjtNum) * 6 * size_t(m_->nbody));
    if (!guarded(&call_refresh, &call)) fail("mj_kinematics");
    if (d_->warning[mjWARN_CONTACTFULL].number + d_->warning[mjWARN_CNSTRFULL].number > full_before) {
      unusable_ = std::string("MuJoCo ran out of contact/constraint memory: ") + t_warning;
      throw std::runtime_error(unusable_);
    }
    if (bad_warnings() > bad_before) {
      unusable_ = std::string("MuJoCo reports a numerical blow-up: ") + t_warning;
      throw SimulationDiverged(unusable_);
    }
    check_state();
  }

  const std::vector<Contact>& contacts(int c) const override { return at(c).contacts; }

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

  double body_friction(const Body& b, const Ground& g) const {
    return s_.friction >= 0 ? s_.friction : std::min(b.friction, g.friction);
  }

  /// Builds one mjModel holding every character; each character is moved to states[c].
  void rebuild(const std::vector<std::vector<BodyState>>& states) {
    mjSpec* spec = mj_makeSpec();
    if (!spec) throw std::runtime_error("mujoco: mj_makeSpec failed");
    struct SpecOwner {
      mjSpec* s;
      ~SpecOwner() { mj_deleteSpec(s); }
    } owner{spec};

    mjsCompiler& cc = spec->compiler;
    cc.degree = 0;  // radians
    cc.autolimits = 0;
    cc.inertiafromgeom = mjINERTIAFROMGEOM_FALSE;  // inertia exactly as the character gives it
    cc.boundmass = 0;
    cc.boundinertia = 0;
    cc.settotalmass = -1;
    cc.balanceinertia = 0;
    cc.fusestatic = 0;
    cc.alignfree = 0;
    mjOption& op = spec->option;
    op.timestep = dt_;
    op.gravity[0] = 0;
    op.gravity[1] = s_.gravity;  // y is up
    op.gravity[2] = 0;
    op.integrator = s_.integrator == "euler"      ? mjINT_EULER
                    : s_.integrator == "implicit" ? mjINT_IMPLICIT
                    : s_.integrator == "rk4"      ? mjINT_RK4
                                                  : mjINT_IMPLICITFAST;
    op.solver = s_.solver == "newton" ? mjSOL_NEWTON : s_.solver == "cg" ? mjSOL_CG : mjSOL_PGS;
    op.cone = s_.cone == "pyramidal" ? mjCONE_PYRAMIDAL : mjCONE_ELLIPTIC;
    op.iterations = int(s_.iterations);
    op.ls_iterations = int(s_.ls_iterations);
    op.tolerance = s_.tolerance;
    // a blow-up must be seen, not silently reset
    op.disableflags |= mjDSBL_AUTORESET;
    spec->memory = mjtSize(16 << 20) + mjtSize(chars_.size()) * mjtSize(4 << 20);

    mjsBody* world = mjs_findBody(spec, "world");
    const Ground& ground = chars_.front().model.ground;
    mjsGeom* plane = mjs_addGeom(world, nullptr);
    plane->type = mjGEOM_PLANE;
    plane->size[0] = plane->size[1] = 0;  // infinite
    plane->size[2] = 1;
    // MuJoCo planes face +z: turn +z onto +y
    plane->quat[0] = std::sqrt(0.5);
    plane->quat[1] = -std::sqrt(0.5);
    plane->quat[2] = plane->quat[3] = 0;
    // ground: contype 2, affinity 1; character geoms: contype 1, affinity 2 -> only character-ground pairs
    plane->contype = 2;
    plane->conaffinity = 1;
    plane->condim = 3;
    plane->priority = 0;
    plane->friction[0] = ground.friction;
    mjs_setName(plane->element, "ground");

    std::vector<Built> built(chars_.size());
    for (size_t c = 0; c < chars_.size(); ++c) {
      MjCharacter& ch = chars_[c];
      const CharacterModel& cm = ch.model;
      Built& b = built[c];
      b.bodies.assign(cm.bodies.size(), nullptr);
      b.joints.assign(cm.joints.size(), {nullptr, nullptr, nullptr});
      const std::string prefix = "c" + std::to_string(c) + "/";
      auto make_body = [&](mjsBody* parent, int i) {
        const Body& bd = cm.bodies[i];
        mjsBody* mb = mjs_addBody(parent, nullptr);
        mjs_setName(mb->element, (prefix + bd.name).c_str());
        // the body frame is the CM frame: inertial at the origin, principal axes = body axes
        mb->mass = bd.mass;
        for (int k = 0; k < 3; ++k) {
          mb->ipos[k] = 0;
          mb->inertia[k] = bd.inertia[k];
        }
        mb->iquat[0] = 1;
        mb->iquat[1] = mb->iquat[2] = mb->iquat[3] = 0;
        mb->explicitinertial = 1;
        const double mu = body_friction(bd, cm.ground);
        for (const Shape& sh : bd.shapes) {
          mjsGeom* g = mjs_addGeom(mb, nullptr);
          switch (sh.type) {
            case ShapeType::kCapsule:
              g->type = mjGEOM_CAPSULE;
              for (int k = 0; k < 3; ++k) {
                g->fromto[k] = sh.p1[k];
                g->fromto[3 + k] = sh.p2[k];
              }
              g->size[0] = sh.radius;
              break;
            case ShapeType::kBox:
              g->type = mjGEOM_BOX;
              for (int k = 0; k < 3; ++k) {
                g->pos[k] = sh.center[k];
                g->size[k] = 0.5 * sh.size[k];
              }
              break;
            case ShapeType::kSphere:
              g->type = mjGEOM_SPHERE;
              for (int k = 0; k < 3; ++k) g->pos[k] = sh.center[k];
              g->size[0] = sh.radius;
              break;
          }
          g->contype = 1;
          g->conaffinity = 2;
          g->condim = 3;
          // the character geom decides friction and softness of its ground contacts
          g->priority = 1;
          g->friction[0] = mu;
          g->mass = 0;
          g->density = 0;
          b.geoms.emplace_back(g, i);
        }
        b.bodies[i] = mb;
        return mb;
      };
      const int root = cm.root;
      mjsBody* rb = make_body(world, root);
      if (ch.fixed) {
        // no joint: the root is welded to the world where it stands (moved by writing body_pos)
        const BodyState& rs = states[c][root];
        for (int k = 0; k < 3; ++k) rb->pos[k] = rs.position[k];
        const Quat q = rs.orientation.normalized();
        rb->quat[0] = q.w();
        rb->quat[1] = q.x();
        rb->quat[2] = q.y();
        rb->quat[3] = q.z();
      } else {
        for (int k = 0; k < 3; ++k) rb->pos[k] = cm.bodies[root].position[k];
        b.root_joint = mjs_addFreeJoint(rb);
        mjs_setName(b.root_joint->element, (prefix + "root").c_str());
        b.root_joint->align = mjALIGNFREE_FALSE;
      }
      for (int j : cm.breadth_first_joints()) {
        const Joint& jt = cm.joints[j];
        // identity pose: every frame is world-aligned, so offsets are plain differences
        mjsBody* mb = make_body(b.bodies[jt.parent], jt.child);
        const Vec3 off = cm.bodies[jt.child].position - cm.bodies[jt.parent].position;
        for (int k = 0; k < 3; ++k) mb->pos[k] = off[k];
        int n = 0, coord[3];
        Vec3 axes[3];
        chain_layout(jt, cm.quirks, &n, axes, coord);
        Eigen::Matrix<double, 3, 2> lim = joint_coordinate_limits(cm, j);
        if (jt.type == JointType::kBall && s_.ball_joint == "ball") {
          // the stops act as ODE's Euler-motor stops do, as torques (apply_soft_stops)
          mjsJoint* h = mjs_addJoint(mb, nullptr);
          h->type = mjJNT_BALL;
          mjs_setName(h->element, (prefix + jt.name).c_str());
          for (int a = 0; a < 3; ++a) h->pos[a] = jt.anchor_child[a];
          h->armature = s_.armature;
          h->limited = mjLIMITED_FALSE;
          b.joints[j][0] = h;
          continue;
        }
        for (int k = 0; k < n; ++k) {
          mjsJoint* h = mjs_addJoint(mb, nullptr);
          h->type = mjJNT_HINGE;
          mjs_setName(h->element, (prefix + jt.name + "/" + std::to_string(k)).c_str());
          for (int a = 0; a < 3; ++a) {
            h->pos[a] = jt.anchor_child[a];
            h->axis[a] = axes[k][a];
          }
          h->armature = s_.armature;
          const double lo = lim(coord[k], 0), hi = lim(coord[k], 1);
          // a stop beyond +-pi on both sides never binds in ODE's Euler angles: no limit
          const bool unlimited = lo <= -M_PI && hi >= M_PI;
          const bool soft = jt.type == JointType::kBall;
          if (!unlimited && !soft) {
            h->limited = mjLIMITED_TRUE;
            h->range[0] = lo;
            h->range[1] = hi;
            h->solref_limit[0] = s_.limit_timeconst;
            h->solref_limit[1] = s_.limit_dampratio;
            h->solimp_limit[0] = s_.limit_dmin;
            h->solimp_limit[1] = s_.limit_dmax;
            h->solimp_limit[2] = s_.limit_width;
          } else {
            h->limited = mjLIMITED_FALSE;
          }
          b.joints[j][k] = h;
        }
      }
    }

    CompileCall cc_call{spec, nullptr};
    if (!guarded(&call_compile, &cc_call)) fail("mj_compile");
    if (!cc_call.model) throw std::runtime_error(std::string("mujoco: model compilation failed: ") + mjs_getError(spec));
    MakeDataCall md{cc_call.model, nullptr};
    if (!guarded(&call_make_data, &md) || !md.d) {
      mj_deleteModel(cc_call.model);
      fail("mj_makeData");
    }
    release();
    m_ = cc_call.model;
    d_ = md.d;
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

  void finish_rebuild(std::vector<Built>& built, const std::vector<std::vector<BodyState>>& states) {
    // ids of the compiled objects
    geom_char_.assign(size_t(m_->ngeom), -1);
    geom_body_.assign(size_t(m_->ngeom), -1);
    for (size_t c = 0; c < chars_.size(); ++c) {
      MjCharacter& ch = chars_[c];
      const CharacterModel& cm = ch.model;
      Built& b = built[c];
      ch.body.assign(cm.bodies.size(), -1);
      for (size_t i = 0; i < cm.bodies.size(); ++i) ch.body[i] = mjs_getId(b.bodies[i]->element);
      ch.root_qpos = ch.root_dof = -1;
      if (b.root_joint) {
        const int jid = mjs_getId(b.root_joint->element);
        ch.root_qpos = m_->jnt_qposadr[jid];
        ch.root_dof = m_->jnt_dofadr[jid];
      }
      ch.joints.assign(cm.joints.size(), HingeChain{});
      ch.stops.clear();
      for (size_t j = 0; j < cm.joints.size(); ++j) {
        const Joint& jt = cm.joints[j];
        HingeChain& hc = ch.joints[j];
        int coord[3];
        chain_layout(jt, cm.quirks, &hc.n, hc.axis, coord);
        if (jt.type == JointType::kBall) {
          const Eigen::Matrix<double, 3, 2> lim = joint_coordinate_limits(cm, int(j));
          SoftStops st;
          st.joint = int(j);
          st.erp = jt.limit_erp;
          st.cfm = jt.limit_cfm;
          for (int k = 0; k < 3; ++k) {
            st.lo[k] = lim(k, 0);
            st.hi[k] = lim(k, 1);
            st.active[k] = !(st.lo[k] <= -M_PI && st.hi[k] >= M_PI);
          }
          ch.stops.push_back(st);
        }
        if (jt.type == JointType::kBall && s_.ball_joint == "ball") {
          const int jid = mjs_getId(b.joints[j][0]->element);
          hc.n = 0;
          hc.ball_qpos = m_->jnt_qposadr[jid];
          hc.ball_dof = m_->jnt_dofadr[jid];
          continue;
        }
        for (int k = 0; k < hc.n; ++k) {
          const int jid = mjs_getId(b.joints[j][k]->element);
          hc.qpos[k] = m_->jnt_qposadr[jid];
          hc.dof[k] = m_->jnt_dofadr[jid];
        }
      }
      for (const auto& g : b.geoms) {
        const int gid = mjs_getId(g.first->element);
        geom_char_[gid] = int(c);
        geom_body_[gid] = g.second;
      }
      ch.contacts.reserve(b.geoms.size() * 8);
    }
    verify_model();
    apply_softness();
    for (size_t c = 0; c < chars_.size(); ++c) write_state(chars_[c], states[c].data());
    MjCall call{m_, d_};
    if (!guarded(&call_forward, &call)) fail("mj_forward");
    check_state();
  }

  /// The compiled model must carry the character's figures exactly: masses, inertias, CM frames, joints.
  void verify_model() const {
    auto fail_check = [](const std::string& what) {
      throw std::runtime_error("mujoco: the compiled model differs from the character description: " + what);
    };
    for (const MjCharacter& ch : chars_) {
      const CharacterModel& cm = ch.model;
      for (size_t i = 0; i < cm.bodies.size(); ++i) {
        const Body& bd = cm.bodies[i];
        const int b = ch.body[i];
        if (std::abs(m_->body_mass[b] - bd.mass) > 1e-9) fail_check("mass of " + bd.name);
        for (int k = 0; k < 3; ++k) {
          if (std::abs(m_->body_inertia[3 * b + k] - bd.inertia[k]) > 1e-9) fail_check("inertia of " + bd.name);
          if (m_->body_ipos[3 * b + k] != 0) fail_check("CM offset of " + bd.name);
        }
        if (m_->body_iquat[4 * b] != 1) fail_check("inertia frame of " + bd.name);
      }
      for (size_t j = 0; j < cm.joints.size(); ++j) {
        const Joint& jt = cm.joints[j];
        const HingeChain& hc = ch.joints[j];
        if (hc.ball_dof >= 0) {
          int jid = -1;
          for (int q = 0; q < m_->njnt; ++q)
            if (m_->jnt_dofadr[q] == hc.ball_dof) jid = q;
          if (jid < 0 || m_->jnt_type[jid] != mjJNT_BALL || m_->jnt_bodyid[jid] != ch.body[jt.child])
            fail_check("joint layout of " + jt.name);
          for (int a = 0; a < 3; ++a)
            if (std::abs(m_->jnt_pos[3 * jid + a] - jt.anchor_child[a]) > 1e-9) fail_check("anchor of " + jt.name);
          continue;
        }
        const int expect = jt.type == JointType::kHinge ? 1 : jt.type == JointType::kUniversal ? 2 : 3;
        if (hc.n != expect) fail_check("hinge count of " + jt.name);
        for (int k = 0; k < hc.n; ++k) {
          // the joint's hinges sit in the child body, in chain order
          int jid = -1;
          for (int q = 0; q < m_->njnt; ++q)
            if (m_->jnt_dofadr[q] == hc.dof[k]) jid = q;
          if (jid < 0 || m_->jnt_type[jid] != mjJNT_HINGE || m_->jnt_bodyid[jid] != ch.body[jt.child])
            fail_check("joint layout of " + jt.name);
          for (int a = 0; a < 3; ++a) {
            if (std::abs(m_->jnt_axis[3 * jid + a] - hc.axis[k][a]) > 1e-9) fail_check("axis of " + jt.name);
            if (std::abs(m_->jnt_pos[3 * jid + a] - jt.anchor_child[a]) > 1e-9) fail_check("anchor of " + jt.name);
          }
        }
      }
    }
  }

  /// ODE's contact softness of each body, turned into a MuJoCo reference at the current dt.
  void apply_softness() {
    const double dt = m_->opt.timestep;
    for (int g = 0; g < m_->ngeom; ++g) {
      if (geom_char_[g] < 0) continue;
      const Body& bd = chars_[geom_char_[g]].model.bodies[geom_body_[g]];
      double tc, zeta;
      if (s_.contact_timeconst > 0) {
        tc = s_.contact_timeconst;
        zeta = s_.contact_dampratio;
      } else {
        // ODE spring per contact: k = ERP/(dt CFM) N/m, c = (1 - ERP)/CFM N s/m; per unit effective mass
        // these are k/m and c/m, i.e. natural frequency w = sqrt(k/m) and damping ratio c/(2 sqrt(k m));
        // MuJoCo's (timeconst, dampratio) reference gives w = 1/(timeconst dampratio), damping 2/timeconst
        const double k = bd.soft_erp / (dt * bd.soft_cfm) / s_.contact_mass;
        const double b = (1 - bd.soft_erp) / bd.soft_cfm / s_.contact_mass;
        tc = 2.0 / b;
        zeta = b / (2.0 * std::sqrt(k));
        // MuJoCo's reference is unstable below two steps: stiffest stable, at most critically damped
        if (tc < 2 * dt) {
          tc = 2 * dt;
          zeta = std::min(zeta, 1.0);
        }
      }
      m_->geom_solref[mjNREF * g] = tc;
      m_->geom_solref[mjNREF * g + 1] = zeta;
      mjtNum* imp = m_->geom_solimp + mjNIMP * g;
      imp[0] = s_.contact_dmin;
      imp[1] = s_.contact_dmax;
      imp[2] = s_.contact_width;
      imp[3] = s_.contact_midpoint;
      imp[4] = s_.contact_power;
    }
  }

  /// ODE's soft Euler-motor stops, from the body states as ODE computes them: per Cardan coordinate phi_k
  /// about its world axis u_k (swing1 in the parent, swing2 after phi0, twist in the child), beyond a stop
  /// a torque k (stop - phi_k) - c (u_k . w_rel) with k = ERP/(dt CFM), c = (1 - ERP)/CFM that pushes back,
  /// never pulls; +tau on the child, -tau on the parent, like the original's stop rows.
  void apply_soft_stops(double dt) {
    for (const MjCharacter& ch : chars_)
      for (const SoftStops& st : ch.stops) {
        const Joint& jt = ch.model.joints[st.joint];
        const int bp = ch.body[jt.parent], bc = ch.body[jt.child];
        const Quat qp(d_->xquat[4 * bp], d_->xquat[4 * bp + 1], d_->xquat[4 * bp + 2], d_->xquat[4 * bp + 3]);
        const Quat qc(d_->xquat[4 * bc], d_->xquat[4 * bc + 1], d_->xquat[4 * bc + 2], d_->xquat[4 * bc + 3]);
        Vec3 phi = joint_coordinates(ch.model, st.joint, qp, qc);
        double over = st.violation(phi);
        if (over <= 0) continue;
        if (s_.cardan_branch == "nearest") {
          // the same rotation as (phi0 + pi, +-pi - phi1, phi2 + pi): past the Cardan singularity the
          // principal angles jump by pi, and a stop reading them would kick; take the branch nearer the stops
          const Vec3 alt(wrap_angle(phi[0] + M_PI), (phi[1] >= 0 ? M_PI : -M_PI) - phi[1], wrap_angle(phi[2] + M_PI));
          const double over_alt = st.violation(alt);
          if (over_alt < over) {
            phi = alt;
            over = over_alt;
          }
          if (over <= 0) continue;
        }
        // cvel's rotational part is the world angular velocity
        const Vec3 w_rel = Vec3(d_->cvel[6 * bc], d_->cvel[6 * bc + 1], d_->cvel[6 * bc + 2]) -
                           Vec3(d_->cvel[6 * bp], d_->cvel[6 * bp + 1], d_->cvel[6 * bp + 2]);
        const Vec3 u[3] = {rotate(qp, jt.swing1), rotate(qp * axis_angle(phi[0], jt.swing1), jt.swing2),
                           rotate(qc, jt.twist)};
        const double kp = st.erp / (dt * st.cfm), kd = (1 - st.erp) / st.cfm;
        // w_rel = sum_k phi_k' u_k, so phi_k' = g_k . w_rel with g_k the rows of [u0 u1 u2]^-1; a torque
        // s_k g_k does the work s_k phi_k', which keeps the stop springs conservative
        Vec3 g[3] = {u[0], u[1], u[2]};
        if (s_.stop_axes == "gradient") {
          Mat3 U;
          for (int k = 0; k < 3; ++k) U.col(k) = u[k];
          // near phi1 = +-pi/2 the gradients of phi0 and phi2 grow like 1/cos(phi1): capped, so that the
          // explicit spring stays stable (k |g|^2 dt^2 / I well below 1 for the lightest limbs)
          if (std::abs(U.determinant()) > 1e-9) {
            const Mat3 inv = U.inverse();
            for (int k = 0; k < 3; ++k) {
              g[k] = inv.row(k).transpose();
              const double n = g[k].norm();
              if (n > kMaxStopGain) g[k] *= kMaxStopGain / n;
            }
          }
        }
        Vec3 tau = Vec3::Zero();
        for (int k = 0; k < 3; ++k) {
          if (!st.active[k]) continue;
          const double rate = g[k].dot(w_rel);
          if (phi[k] > st.hi[k])
            tau += std::min(0.0, -kp * (phi[k] - st.hi[k]) - kd * rate) * g[k];
          else if (phi[k] < st.lo[k])
            tau += std::max(0.0, kp * (st.lo[k] - phi[k]) - kd * rate) * g[k];
        }
        mjtNum* tp = d_->xfrc_applied + 6 * bp + 3;
        mjtNum* tc = d_->xfrc_applied + 6 * bc + 3;
        for (int a = 0; a < 3; ++a) {
          tc[a] += tau[a];
          tp[a] -= tau[a];
        }
      }
  }

  // ---- state ------------------------------------------------------------------------------------------
  void write_state(MjCharacter& ch, const BodyState* in) {
    const CharacterModel& cm = ch.model;
    const BodyState& r = in[cm.root];
    const Quat qr = r.orientation.normalized();
    if (ch.fixed) {
      const int b = ch.body[cm.root];
      for (int k = 0; k < 3; ++k) m_->body_pos[3 * b + k] = r.position[k];
      m_->body_quat[4 * b] = qr.w();
      m_->body_quat[4 * b + 1] = qr.x();
      m_->body_quat[4 * b + 2] = qr.y();
      m_->body_quat[4 * b + 3] = qr.z();
    } else {
      mjtNum* q = d_->qpos + ch.root_qpos;
      mjtNum* v = d_->qvel + ch.root_dof;
      const Vec3 w_local = rotate_inv(qr, r.angular_velocity);
      for (int k = 0; k < 3; ++k) {
        q[k] = r.position[k];
        v[k] = r.velocity[k];        // free joint: linear velocity of the body origin (= CM), world frame
        v[3 + k] = w_local[k];       // angular velocity in the body frame
      }
      q[3] = qr.w();
      q[4] = qr.x();
      q[5] = qr.y();
      q[6] = qr.z();
    }
    for (size_t j = 0; j < cm.joints.size(); ++j) {
      const Joint& jt = cm.joints[j];
      const HingeChain& hc = ch.joints[j];
      const Quat qp = in[jt.parent].orientation.normalized(), qc = in[jt.child].orientation.normalized();
      if (hc.ball_qpos >= 0) {
        // ball joint: qpos is the child's rotation in the parent, qvel its angular velocity in the child frame
        const Quat q_rel = (qp.conjugate() * qc).normalized();
        const Vec3 w_c = rotate_inv(qc, in[jt.child].angular_velocity - in[jt.parent].angular_velocity);
        mjtNum* q = d_->qpos + hc.ball_qpos;
        q[0] = q_rel.w();
        q[1] = q_rel.x();
        q[2] = q_rel.y();
        q[3] = q_rel.z();
        for (int k = 0; k < 3; ++k) d_->qvel[hc.ball_dof + k] = w_c[k];
        continue;
      }
      const Vec3 coords = joint_coordinates(cm, int(j), qp, qc);
      int n = 0, coord[3];
      Vec3 axes[3];
      chain_layout(jt, cm.quirks, &n, axes, coord);
      // relative angular velocity in the parent frame = sum of hinge rates times their current axes
      const Vec3 w_rel = rotate_inv(qp, in[jt.child].angular_velocity - in[jt.parent].angular_velocity);
      Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
      Quat acc = Quat::Identity();
      for (int k = 0; k < n; ++k) {
        const double angle = coords[coord[k]];
        d_->qpos[hc.qpos[k]] = angle;
        J.col(k) = rotate(acc, axes[k]);
        acc = acc * axis_angle(angle, axes[k]);
      }
      if (n == 1) {
        d_->qvel[hc.dof[0]] = J.col(0).dot(w_rel);
      } else {
        // least squares: a state off the joint's reachable velocities keeps its nearest part
        // unused columns are zero and get zero rates
        const Eigen::JacobiSVD<Eigen::Matrix3d> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
        const Vec3 rates = svd.solve(w_rel);
        for (int k = 0; k < n; ++k) d_->qvel[hc.dof[k]] = rates[k];
      }
    }
  }

  void read_contacts() {
    for (MjCharacter& ch : chars_) ch.contacts.clear();
    for (int i = 0; i < d_->ncon; ++i) {
      const mjContact& con = d_->contact[i];
      if (con.exclude != 0 || con.efc_address < 0) continue;
      const int g0 = con.geom[0], g1 = con.geom[1];
      const int c0 = g0 >= 0 ? geom_char_[g0] : -1, c1 = g1 >= 0 ? geom_char_[g1] : -1;
      if ((c0 >= 0) == (c1 >= 0)) continue;
      mjtNum f[6];
      mj_contactForce(m_, d_, i, f);
      // the contact-frame force acts on geom[1]; frame rows are the normal and the two tangents
      Vec3 fw = Vec3::Zero();
      for (int r = 0; r < 3; ++r)
        for (int a = 0; a < 3; ++a) fw[a] += f[r] * con.frame[3 * r + a];
      int ch = c1, body = geom_body_[g1 >= 0 ? g1 : 0];
      if (c0 >= 0) {
        fw = -fw;
        ch = c0;
        body = geom_body_[g0];
      }
      chars_[ch].contacts.push_back({body, Vec3(con.pos[0], con.pos[1], con.pos[2]), fw});
    }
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
    unusable_ = std::string("MuJoCo error in ") + where + ": " + t_error;
    throw std::runtime_error(unusable_);
  }

  void check_usable() const {
    if (!unusable_.empty()) throw std::runtime_error("the mujoco engine is unusable after an earlier failure: " + unusable_);
  }

  MjCharacter& at(int c) {
    if (c < 0 || size_t(c) >= chars_.size()) throw std::out_of_range("character id out of range");
    return chars_[c];
  }
  const MjCharacter& at(int c) const {
    if (c < 0 || size_t(c) >= chars_.size()) throw std::out_of_range("character id out of range");
    return chars_[c];
  }

  MjSettings s_;
  EngineInfo info_;
  double dt_ = 0.0005;  ///< the step the model is compiled for until step() says otherwise
  mjModel* m_ = nullptr;
  mjData* d_ = nullptr;
  std::vector<MjCharacter> chars_;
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
