#include "locotest/engines/ode/ode_engine.h"

#include "locotest/engine/joint_drive.h"

#include <ode/ode.h>

#include <dlfcn.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <mutex>

namespace locotest {
namespace {

static_assert(sizeof(dReal) == sizeof(double), "locotest needs a double-precision ODE (Debian libode-dev)");

// ODE's informational messages (e.g. an LCP that needed a retry) are not errors: keep them off stderr
void quiet_message(int, const char*, va_list) {}

/// An internal failure ODE reported (a failed assertion on a non-finite or degenerate value, a bad argument).
class OdeFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// ODE reports internal failures through its error and debug handlers and calls abort() when a handler returns.
// locotest's handler does not return: it throws, and the exception unwinds out of the ODE call (ODE is C++ and
// built with unwind tables; its self-threaded job manager runs every job on the calling thread, so no other
// thread is left waiting). The engine world it happened in is never stepped again (OdeEngine::broken_).
[[noreturn]] void throw_ode_failure(int num, const char* msg, va_list ap) {
  char text[600];
  std::vsnprintf(text, sizeof text, msg, ap);
  throw OdeFailure("ODE error " + std::to_string(num) + ": " + text);
}

void init_ode_thread() {
  // every thread that steps a world needs ODE's per-thread data
  thread_local bool ready = false;
  if (!ready) {
    dAllocateODEDataForThread(dAllocateMaskAll);
    ready = true;
  }
}

// ODE's random generator (used by quickstep to reorder constraint rows) is one process-wide seed
std::mutex& ode_rng_mutex() {
  static std::mutex m;
  return m;
}

// The per-thread stream of ode_rng_hook.cc, when that library was loaded ahead of ODE (locotest/__init__.py).
struct RngHook {
  using Bind = unsigned long* (*)(unsigned long*);
  using Draws = unsigned long (*)();
  Bind bind = nullptr;
  Draws draws = nullptr;
  std::string why_not;             ///< why quicksteps are serialised, empty once per-thread streams are in use
  std::atomic<bool> verified{false};  ///< a quickstep has drawn through the hook: ODE calls it from now on
};

RngHook& rng_hook() {
  static RngHook* h = [] {
    auto* hook = new RngHook;
    hook->bind = reinterpret_cast<RngHook::Bind>(dlsym(RTLD_DEFAULT, "locotest_ode_rng_bind"));
    hook->draws = reinterpret_cast<RngHook::Draws>(dlsym(RTLD_DEFAULT, "locotest_ode_rng_draws"));
    auto check = reinterpret_cast<int (*)()>(dlsym(RTLD_DEFAULT, "locotest_ode_rng_selfcheck"));
    if (!hook->bind || !hook->draws || !check) {
      hook->bind = nullptr;
      hook->why_not = "the per-thread RNG library is not loaded";
    } else {
      std::lock_guard<std::mutex> lock(ode_rng_mutex());
      if (!check()) {
        hook->bind = nullptr;
        hook->why_not = "the per-thread RNG does not reproduce this ODE's dRandInt";
      } else {
        hook->why_not = "not yet seen in use by dWorldQuickStep";
      }
    }
    return hook;
  }();
  return *h;
}

std::string ode_version() {
#ifdef LOCOTEST_ODE_VERSION
  return LOCOTEST_ODE_VERSION;
#else
  return "unknown";
#endif
}

void init_ode_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    dInitODE2(0);
    dSetMessageHandler(&quiet_message);
    dSetErrorHandler(&throw_ode_failure);
    dSetDebugHandler(&throw_ode_failure);
    if (!dCheckConfiguration("ODE_double_precision"))
      throw std::runtime_error("the ODE library is not built with double precision");
  });
  init_ode_thread();
}

// the original's ODE world (docs/engines.md#ode-and-ode-quick): every figure is a default an option can change
struct OdeSettings {
  double gravity, erp, cfm, contact_surface_layer, contact_max_correcting_vel, friction, bounce_velocity;
  long max_contacts_per_pair;
  std::string broadphase;
  long quickstep_iterations = 20;  // dWorldQuickStep only (options of ode-quick)
  double quickstep_w = 1.3;
  long seed = 0;
};

OptionTable<OdeSettings> ode_option_table(bool quick) {
  using S = OdeSettings;
  OptionTable<S> t;
  t.number("gravity", &S::gravity, -9.8, Bounds::closed(-1000, 1000), "vertical gravity (m/s^2), the original's")
      .number("erp", &S::erp, 0.2, Bounds::open_closed(0, 1), "world error reduction parameter (joint drift)")
      .number("cfm", &S::cfm, 1e-10, Bounds::closed(0, 1), "world constraint force mixing (joint softness)")
      .number("contact_surface_layer", &S::contact_surface_layer, 0.001, Bounds::closed(0, 1),
              "penetration depth (m) allowed before contacts push back")
      .number("contact_max_correcting_vel", &S::contact_max_correcting_vel, 1.0, Bounds::closed(0, 1e6),
              "largest velocity (m/s) at which contacts correct penetration")
      .number("friction", &S::friction, -1, Bounds::closed(-1, 1e6),
              "Coulomb friction of every contact; < 0: min(body, ground), the original's rule")
      .number("bounce_velocity", &S::bounce_velocity, 1e-5, Bounds::closed(0, 1e6),
              "smallest approach speed (m/s) that bounces")
      .integer("max_contacts_per_pair", &S::max_contacts_per_pair, 4L, Bounds::closed(1, 64),
               "contact points generated per geom pair")
      .word("broadphase", &S::broadphase, "ground", {"ground", "hash"},
            "'ground': each character geom against the ground only; 'hash': ODE's hash space (the original's; "
            "same contacts, another order)");
  if (quick)
    t.integer("iterations", &S::quickstep_iterations, 20L, Bounds::closed(1, 100000), "quickstep (PGS) iterations")
        .number("sor_w", &S::quickstep_w, 1.3, Bounds::open_closed(0, 2), "quickstep successive over-relaxation factor")
        .integer("seed", &S::seed, 0L, Bounds::closed(0, 4294967295.0),
                 "seed of the random constraint-row order of quickstep");
  return t;
}

const OptionTable<OdeSettings>& ode_options(bool quick) {
  static const OptionTable<OdeSettings> step = ode_option_table(false), quickstep = ode_option_table(true);
  return quick ? quickstep : step;
}

struct GeomInfo {
  int character = -1;  ///< -1 for static geometry
  int body = -1;
  double friction = 0, restitution = 0, soft_cfm = 0, soft_erp = 0;
};

struct CharacterBodies {
  std::vector<dBodyID> bodies;
  std::vector<std::pair<int, int>> joint_bodies;  // (parent, child) per joint
  std::vector<dJointID> joints;                   // the joint proper (not its limit motor), per joint
  int root = 0;                                   // the model's root body (not necessarily body 0)
  dJointID root_fix = nullptr;
  std::vector<Contact> contacts;
  // the implicit drive (set_joint_drives): this step's drives, and per ball joint its user-mode angular motor,
  // made at the first active drive of that joint (explicit runs never have one)
  std::vector<JointDrive> drives;
  bool driven = false;  ///< drives hold this step's drives
  std::vector<dJointID> drive_motor;
};

// One motor row of ODE as an implicit spring-damper along the unit axis u (child frame) of a joint, from the
// drive's law tau = kp e' + kd (v* - w'), taken at the end of the step with the target held for the step:
// e' = e - h w' along u. With the row's torque lambda on the child, tau = lambda gives
//   w' = (u.(kp e) + u.(kd v*)) / (h kp_u + kd_u) - lambda / (h kp_u + kd_u),
// and ODE's motor row is J v' = vel - CFM lambda (lambda the force; ODE scales the row's CFM by 1/h in its
// matrix, so CFM here is per force), hence vel and CFM below; FMax is the torque limit along u.
struct DriveRow {
  double vel = 0, cfm = 0, fmax = 0;  ///< fmax 0: the row is off
};

DriveRow drive_row(const Vec3& u, const JointDrive& d, const Vec3& e, double h) {
  DriveRow r;
  const double kp = joint_drive_gain(d.kp, u), kd = joint_drive_gain(d.kd, u);
  const double den = h * kp + kd;
  if (!(den > 0) || !std::isfinite(den)) return r;
  r.vel = (u.dot(d.kp.cwiseProduct(e)) + u.dot(d.kd.cwiseProduct(d.target_velocity))) / den;
  r.cfm = 1.0 / den;
  r.fmax = std::min(double(dInfinity), joint_drive_limit(d.torque_limit, u));
  return r;
}

struct ContactSlot {
  int character, body;
  Vec3 point;
};

class OdeEngine final : public Engine {
 public:
  OdeEngine(const OptionMap& o, bool quick) : quick_(quick) {
    s_ = ode_options(quick).parse(quick ? "ode-quick" : "ode", o);
    hash_space_ = s_.broadphase == "hash";

    init_ode_once();
    info_.name = quick ? "ode-quick" : "ode";
    info_.library = "ODE " + ode_version();
    info_.solver = quick ? "dWorldQuickStep (PGS)" : "dWorldStep (Dantzig LCP)";
    info_.precision = "double";

    world_ = dWorldCreate();
    // ODE's default job manager is one for the whole process; a world of its own lets worlds step in parallel
    threading_ = dThreadingAllocateSelfThreadedImplementation();
    dWorldSetStepThreadingImplementation(world_, dThreadingImplementationGetFunctions(threading_), threading_);
    dWorldSetGravity(world_, 0, s_.gravity, 0);
    dWorldSetERP(world_, s_.erp);
    dWorldSetCFM(world_, s_.cfm);
    dWorldSetContactSurfaceLayer(world_, s_.contact_surface_layer);
    dWorldSetContactMaxCorrectingVel(world_, s_.contact_max_correcting_vel);
    dWorldSetQuickStepNumIterations(world_, int(s_.quickstep_iterations));
    dWorldSetQuickStepW(world_, s_.quickstep_w);
    dWorldSetAutoDisableFlag(world_, 0);
    space_ = dHashSpaceCreate(nullptr);
    contact_group_ = dJointGroupCreate(0);
    rng_seed_ = (unsigned long)s_.seed;
  }

  ~OdeEngine() override {
    // after an internal failure ODE's world may be half way through a step: leaving it be is safer than
    // handing it back to ODE's destructors (a few objects leak, once per failed world)
    if (broken_) return;
    dJointGroupDestroy(contact_group_);
    dSpaceDestroy(space_);  // destroys the geoms it holds
    dWorldSetStepThreadingImplementation(world_, nullptr, nullptr);
    dWorldDestroy(world_);
    dThreadingFreeImplementation(threading_);
  }

  const EngineInfo& info() const override { return info_; }

  OptionMap options() const override { return ode_options(quick_).values(s_); }

  int add_character(const CharacterModel& m, const std::vector<BodyState>& pose) override {
    check_usable();
    try {
      return build_character(m, pose);
    } catch (const OdeFailure& e) {
      broken_ = true;
      throw std::invalid_argument("ODE cannot build character '" + m.name + "': " + e.what());
    }
  }

  int build_character(const CharacterModel& m, const std::vector<BodyState>& pose) {
    if (!ground_) add_ground(m.ground);
    const int id = int(chars_.size());
    chars_.emplace_back();
    CharacterBodies& cb = chars_.back();
    cb.root = m.root;
    size_t n_geoms = 0;
    for (size_t i = 0; i < m.bodies.size(); ++i) {
      const Body& b = m.bodies[i];
      dBodyID body = dBodyCreate(world_);
      dMass mass;
      dMassSetParameters(&mass, b.mass, 0, 0, 0, b.inertia.x(), b.inertia.y(), b.inertia.z(), 0, 0, 0);
      dBodySetMass(body, &mass);
      dBodySetPosition(body, b.position.x(), b.position.y(), b.position.z());
      cb.bodies.push_back(body);
      for (const Shape& s : b.shapes) {
        dGeomID g = make_geom(s);
        dGeomSetBody(g, body);
        place_geom(g, s);
        auto info = std::make_unique<GeomInfo>();
        *info = {id, int(i), b.friction, b.restitution, b.soft_cfm, b.soft_erp};
        dGeomSetData(g, info.get());
        geom_info_.push_back(std::move(info));
        char_geoms_.push_back(g);
        ++n_geoms;
      }
    }
    // joints are created in the identity pose, where every zero angle is defined
    for (const Joint& j : m.joints) {
      dBodyID p = cb.bodies[j.parent], c = cb.bodies[j.child];
      const Vec3 a = m.bodies[j.parent].position + j.anchor_parent;
      cb.joint_bodies.emplace_back(j.parent, j.child);
      switch (j.type) {
        case JointType::kHinge: {
          dJointID h = dJointCreateHinge(world_, nullptr);
          dJointAttach(h, c, p);
          dJointSetHingeAnchor(h, a.x(), a.y(), a.z());
          dJointSetHingeAxis(h, j.axis.x(), j.axis.y(), j.axis.z());
          dJointSetHingeParam(h, dParamHiStop, j.limit.hi);
          dJointSetHingeParam(h, dParamLoStop, j.limit.lo);
          cb.joints.push_back(h);
          break;
        }
        case JointType::kUniversal: {
          dJointID u = dJointCreateUniversal(world_, nullptr);
          // docs/controller.md, Q1: attached (child, parent) with axis 1 = a, so a stays fixed in the child and b
          // in the parent
          if (m.quirks.universal_axes_reversed)
            dJointAttach(u, c, p);
          else
            dJointAttach(u, p, c);
          dJointSetUniversalAnchor(u, a.x(), a.y(), a.z());
          dJointSetUniversalAxis1(u, j.axis_a.x(), j.axis_a.y(), j.axis_a.z());
          dJointSetUniversalAxis2(u, j.axis_b.x(), j.axis_b.y(), j.axis_b.z());
          dJointSetUniversalParam(u, dParamHiStop, j.limit_a.hi);
          dJointSetUniversalParam(u, dParamLoStop, j.limit_a.lo);
          dJointSetUniversalParam(u, dParamHiStop2, j.limit_b.hi);
          dJointSetUniversalParam(u, dParamLoStop2, j.limit_b.lo);
          cb.joints.push_back(u);
          break;
        }
        case JointType::kBall: {
          dJointID b = dJointCreateBall(world_, nullptr);
          dJointAttach(b, c, p);
          dJointSetBallAnchor(b, a.x(), a.y(), a.z());
          cb.joints.push_back(b);
          // an Euler angular motor used only for its (soft) stops, as the original did
          dJointID mo = dJointCreateAMotor(world_, nullptr);
          dJointAttach(mo, p, c);
          dJointSetAMotorMode(mo, dAMotorEuler);
          dJointSetAMotorAxis(mo, 0, 1, j.swing1.x(), j.swing1.y(), j.swing1.z());
          dJointSetAMotorAxis(mo, 2, 2, j.twist.x(), j.twist.y(), j.twist.z());
          const BallStops st = ball_stops(j, m.quirks);
          const int hi[3] = {dParamHiStop, dParamHiStop2, dParamHiStop3};
          const int lo[3] = {dParamLoStop, dParamLoStop2, dParamLoStop3};
          const int cfm[3] = {dParamStopCFM, dParamStopCFM2, dParamStopCFM3};
          const int erp[3] = {dParamStopERP, dParamStopERP2, dParamStopERP3};
          for (int k = 0; k < 3; ++k) {
            dJointSetAMotorParam(mo, hi[k], st.axis[k].hi);
            dJointSetAMotorParam(mo, lo[k], st.axis[k].lo);
            dJointSetAMotorParam(mo, cfm[k], j.limit_cfm);
            dJointSetAMotorParam(mo, erp[k], j.limit_erp);
          }
          break;
        }
      }
    }
    // each geom may touch the ground and every terrain piece at once
    const size_t slots = n_geoms * size_t(s_.max_contacts_per_pair) * (1 + terrain_geoms_.size());
    cb.contacts.reserve(slots);
    feedback_.resize(feedback_.size() + slots);
    slots_.resize(feedback_.size());
    put_bodies(id, pose.data());
    return id;
  }

  void fix_root(int ch, bool fixed) override {
    check_usable();
    CharacterBodies& cb = at(ch);
    if (fixed && !cb.root_fix) {
      cb.root_fix = dJointCreateFixed(world_, nullptr);
      dJointAttach(cb.root_fix, cb.bodies[size_t(cb.root)], nullptr);
      dJointSetFixed(cb.root_fix);
    } else if (!fixed && cb.root_fix) {
      dJointDestroy(cb.root_fix);
      cb.root_fix = nullptr;
    }
  }

  void set_bodies(int ch, const BodyState* in) override {
    check_usable();
    try {
      put_bodies(ch, in);
    } catch (const OdeFailure& e) {
      broken_ = true;
      throw std::invalid_argument(std::string("ODE rejected the body states: ") + e.what());
    }
  }

  void put_bodies(int ch, const BodyState* in) {
    CharacterBodies& cb = at(ch);
    for (size_t i = 0; i < cb.bodies.size(); ++i) {
      const BodyState& s = in[i];
      dBodyID b = cb.bodies[i];
      dBodySetPosition(b, s.position.x(), s.position.y(), s.position.z());
      const dQuaternion q = {s.orientation.w(), s.orientation.x(), s.orientation.y(), s.orientation.z()};
      dBodySetQuaternion(b, q);
      dBodySetLinearVel(b, s.velocity.x(), s.velocity.y(), s.velocity.z());
      dBodySetAngularVel(b, s.angular_velocity.x(), s.angular_velocity.y(), s.angular_velocity.z());
    }
    if (cb.root_fix) dJointSetFixed(cb.root_fix);
  }

  void read_bodies(int ch, BodyState* out) const override {
    const CharacterBodies& cb = at(ch);
    for (size_t i = 0; i < cb.bodies.size(); ++i) {
      dBodyID b = cb.bodies[i];
      const dReal* p = dBodyGetPosition(b);
      const dReal* q = dBodyGetQuaternion(b);
      const dReal* v = dBodyGetLinearVel(b);
      const dReal* w = dBodyGetAngularVel(b);
      out[i].position = Vec3(p[0], p[1], p[2]);
      out[i].orientation = Quat(q[0], q[1], q[2], q[3]);
      out[i].velocity = Vec3(v[0], v[1], v[2]);
      out[i].angular_velocity = Vec3(w[0], w[1], w[2]);
    }
  }

  void add_joint_torques(int ch, const Vec3* tau) override {
    CharacterBodies& cb = at(ch);
    for (size_t j = 0; j < cb.joint_bodies.size(); ++j) {
      const Vec3& t = tau[j];
      dBodyAddTorque(cb.bodies[cb.joint_bodies[j].first], t.x(), t.y(), t.z());
      dBodyAddTorque(cb.bodies[cb.joint_bodies[j].second], -t.x(), -t.y(), -t.z());
    }
  }

  std::string joint_drive() const override {
    return "joint motor rows as implicit spring-dampers (hinge and universal motors; ball joints: a user-mode "
           "angular motor on the child's axes): dParamVel, dParamCFM from kp, kd and h, dParamFMax the limit";
  }

  void set_joint_drives(int ch, const JointDrive* drives) override {
    check_usable();
    CharacterBodies& cb = at(ch);
    cb.drives.assign(drives, drives + cb.joints.size());
    cb.driven = true;
  }

  void add_body_wrench(int ch, int body, const Vec3& f, const Vec3& t) override {
    CharacterBodies& cb = at(ch);
    if (body < 0 || size_t(body) >= cb.bodies.size()) throw std::out_of_range("body index out of range");
    dBodyAddForce(cb.bodies[body], f.x(), f.y(), f.z());
    dBodyAddTorque(cb.bodies[body], t.x(), t.y(), t.z());
  }

  void step(double dt) override {
    check_usable();
    try {
      step_world(dt);
    } catch (const OdeFailure& e) {
      broken_ = true;
      throw SimulationDiverged(std::string("ODE stopped inside its step (a state or force it could not handle): ") +
                               e.what());
    }
  }

  /// This step's drives as motor rows (drive_row); off for joints without an active drive.
  void apply_drives(CharacterBodies& cb, double h) {
    if (cb.drive_motor.empty()) cb.drive_motor.assign(cb.joints.size(), nullptr);
    for (size_t j = 0; j < cb.joints.size(); ++j) {
      const JointDrive& d = cb.drives[j];
      dJointID jt = cb.joints[j];
      dBodyID p = cb.bodies[size_t(cb.joint_bodies[j].first)], c = cb.bodies[size_t(cb.joint_bodies[j].second)];
      const dReal* qp = dBodyGetQuaternion(p);
      const dReal* qc = dBodyGetQuaternion(c);
      const Quat Qp(qp[0], qp[1], qp[2], qp[3]), Qc(qc[0], qc[1], qc[2], qc[3]);
      // the child-frame error, as the explicit PD's (actuation.cc)
      const Vec3 e = d.active ? joint_drive_error(Qp, Qc, d.target) : Vec3::Zero();
      auto child_axis = [&](const dVector3 a) { return rotate_inv(Qc, Vec3(a[0], a[1], a[2])).normalized(); };
      switch (dJointGetType(jt)) {
        case dJointTypeHinge: {
          // body 1 is the child: the row measures u.(w_child - w_parent)
          DriveRow r;
          if (d.active) {
            dVector3 a;
            dJointGetHingeAxis(jt, a);
            r = drive_row(child_axis(a), d, e, h);
            at_stop(dJointGetHingeAngle(jt), dJointGetHingeParam(jt, dParamLoStop),
                    dJointGetHingeParam(jt, dParamHiStop), r, d, e, child_axis(a), Qc, p, c);
          }
          dJointSetHingeParam(jt, dParamVel, r.vel);
          dJointSetHingeParam(jt, dParamFMax, r.fmax);
          if (r.fmax > 0) dJointSetHingeParam(jt, dParamCFM, r.cfm);
          break;
        }
        case dJointTypeUniversal: {
          // body 1 is the parent unless the quirk attached (child, parent): the rows then measure the parent's
          // velocity relative to the child's, and their torque is the parent's, so vel changes sign
          const double sign = dJointGetBody(jt, 0) == c ? 1.0 : -1.0;
          DriveRow r1, r2;
          if (d.active) {
            dVector3 a1, a2;
            dJointGetUniversalAxis1(jt, a1);
            dJointGetUniversalAxis2(jt, a2);
            const Vec3 u1 = child_axis(a1), u2 = child_axis(a2);
            r1 = drive_row(u1, d, e, h);
            r2 = drive_row(u2, d, e, h);
            at_stop(dJointGetUniversalAngle1(jt), dJointGetUniversalParam(jt, dParamLoStop),
                    dJointGetUniversalParam(jt, dParamHiStop), r1, d, e, u1, Qc, p, c);
            at_stop(dJointGetUniversalAngle2(jt), dJointGetUniversalParam(jt, dParamLoStop2),
                    dJointGetUniversalParam(jt, dParamHiStop2), r2, d, e, u2, Qc, p, c);
            // the damping between the two axes (perpendicular: the cross's), u1.(kd u2), explicitly
            const double d12 = u1.dot(d.kd.cwiseProduct(u2));
            if (d12 != 0) {
              const dReal* wp = dBodyGetAngularVel(p);
              const dReal* wc = dBodyGetAngularVel(c);
              const Vec3 w_r = rotate_inv(Qc, Vec3(wc[0], wc[1], wc[2]) - Vec3(wp[0], wp[1], wp[2]));
              const Vec3 t = rotate(Qc, Vec3(-d12 * (u2.dot(w_r) * u1 + u1.dot(w_r) * u2)));
              dBodyAddTorque(c, t.x(), t.y(), t.z());
              dBodyAddTorque(p, -t.x(), -t.y(), -t.z());
            }
          }
          dJointSetUniversalParam(jt, dParamVel, sign * r1.vel);
          dJointSetUniversalParam(jt, dParamFMax, r1.fmax);
          if (r1.fmax > 0) dJointSetUniversalParam(jt, dParamCFM, r1.cfm);
          dJointSetUniversalParam(jt, dParamVel2, sign * r2.vel);
          dJointSetUniversalParam(jt, dParamFMax2, r2.fmax);
          if (r2.fmax > 0) dJointSetUniversalParam(jt, dParamCFM2, r2.cfm);
          break;
        }
        case dJointTypeBall: {
          dJointID& mo = cb.drive_motor[j];
          if (!mo && !d.active) break;
          if (!mo) {
            // body 1 the child, axes fixed in it (rel 1): the child's x, y, z, given in world coordinates now
            mo = dJointCreateAMotor(world_, nullptr);
            dJointAttach(mo, c, p);
            dJointSetAMotorMode(mo, dAMotorUser);
            dJointSetAMotorNumAxes(mo, 3);
            for (int k = 0; k < 3; ++k) {
              const Vec3 a = rotate(Qc, Vec3::Unit(k));
              dJointSetAMotorAxis(mo, k, 1, a.x(), a.y(), a.z());
            }
          }
          const int vel[3] = {dParamVel, dParamVel2, dParamVel3};
          const int fmax[3] = {dParamFMax, dParamFMax2, dParamFMax3};
          const int cfm[3] = {dParamCFM, dParamCFM2, dParamCFM3};
          for (int k = 0; k < 3; ++k) {
            const DriveRow r = d.active ? drive_row(Vec3::Unit(k), d, e, h) : DriveRow();
            dJointSetAMotorParam(mo, vel[k], r.vel);
            dJointSetAMotorParam(mo, fmax[k], r.fmax);
            if (r.fmax > 0) dJointSetAMotorParam(mo, cfm[k], r.cfm);
          }
          break;
        }
        default: break;
      }
    }
  }

  /// At a stop ODE does not solve a powered motor row: it adds +-FMax along the axis as a plain torque, in the
  /// direction of dParamVel (the spring's, not the whole PD's). There the drive is the explicit PD instead: the
  /// row is off and its torque along u, at the step's start, is added to both bodies.
  static void at_stop(double angle, double lo, double hi, DriveRow& r, const JointDrive& d, const Vec3& e,
                      const Vec3& u, const Quat& Qc, dBodyID p, dBodyID c) {
    if (!(r.fmax > 0) || (angle > lo && angle < hi) || lo > hi) return;
    const dReal* wp = dBodyGetAngularVel(p);
    const dReal* wc = dBodyGetAngularVel(c);
    const Vec3 w_r = rotate_inv(Qc, Vec3(wc[0], wc[1], wc[2]) - Vec3(wp[0], wp[1], wp[2]));
    const double tau = std::clamp(u.dot(joint_drive_torque(d, e, w_r)), -r.fmax, r.fmax);
    const Vec3 t = rotate(Qc, Vec3(tau * u));
    dBodyAddTorque(c, t.x(), t.y(), t.z());
    dBodyAddTorque(p, -t.x(), -t.y(), -t.z());
    r.fmax = 0;
  }

  /// Switches every drive row off again after the step it was set for.
  void drives_off(CharacterBodies& cb) {
    for (size_t j = 0; j < cb.joints.size(); ++j) {
      dJointID jt = cb.joints[j];
      switch (dJointGetType(jt)) {
        case dJointTypeHinge: dJointSetHingeParam(jt, dParamFMax, 0); break;
        case dJointTypeUniversal:
          dJointSetUniversalParam(jt, dParamFMax, 0);
          dJointSetUniversalParam(jt, dParamFMax2, 0);
          break;
        default:
          if (j < cb.drive_motor.size() && cb.drive_motor[j])
            for (int k : {dParamFMax, dParamFMax2, dParamFMax3}) dJointSetAMotorParam(cb.drive_motor[j], k, 0);
          break;
      }
    }
    cb.driven = false;
  }

  void step_world(double dt) {
    init_ode_thread();
    for (auto& cb : chars_)
      if (cb.driven) apply_drives(cb, dt);

    dJointGroupEmpty(contact_group_);
    n_slots_ = 0;
    if (hash_space_) {
      dSpaceCollide(space_, this, &OdeEngine::near_callback);
    } else {
      // every character geom against the ground, then against each terrain piece, in creation order
      for (dGeomID g : char_geoms_) {
        collide(g, ground_);
        for (dGeomID t : terrain_geoms_) collide(g, t);
      }
      // characters sharing this world collide with each other (never with themselves)
      if (chars_.size() > 1) dSpaceCollide(space_, this, &OdeEngine::near_callback_characters);
    }
    if (quick_) {
      // quickstep shuffles constraint rows with ODE's process-wide RNG: each world has a stream of its own,
      // so that results do not depend on the threads. With the hook in use the stream is this thread's
      // for the duration of the step; without it, one world at a time gets the global seed.
      RngHook& h = rng_hook();
      // the thread's stream is bound back on every way out, an ODE failure's exception included
      struct Bound {
        RngHook& h;
        unsigned long* previous;
        ~Bound() {
          if (h.bind) h.bind(previous);
        }
      };
      if (h.verified.load(std::memory_order_acquire)) {
        Bound bound{h, h.bind(&rng_seed_)};
        dWorldQuickStep(world_, dt);
      } else {
        std::lock_guard<std::mutex> lock(ode_rng_mutex());
        dRandSetSeed(rng_seed_);
        unsigned long before = 0;
        bool hooked = false;
        {
          Bound bound{h, h.bind ? h.bind(&rng_seed_) : nullptr};
          if (h.bind) before = h.draws();
          dWorldQuickStep(world_, dt);
          hooked = h.bind && h.draws() != before;
        }
        if (hooked) {
          h.why_not.clear();
          h.verified.store(true, std::memory_order_release);
        } else {
          rng_seed_ = dRandGetSeed();  // the draws, if any, went to ODE's own generator
        }
      }
    } else {
      dWorldStep(world_, dt);
    }
    for (auto& cb : chars_)
      if (cb.driven) drives_off(cb);
    for (auto& c : chars_) c.contacts.clear();
    for (size_t k = 0; k < n_slots_; ++k) {
      const ContactSlot& s = slots_[k];
      const dJointFeedback& fb = feedback_[k];
      chars_[s.character].contacts.push_back({s.body, s.point, Vec3(fb.f1[0], fb.f1[1], fb.f1[2])});
    }
  }

  const std::vector<Contact>& contacts(int ch) const override { return at(ch).contacts; }

  void set_terrain(const Terrain& t) override {
    if (ground_) throw std::logic_error("ode: set_terrain after the first character");
    terrain_ = t;
  }

  bool read_mass_properties(int ch, double* mass, Vec3* inertia) const override {
    const CharacterBodies& cb = at(ch);
    for (size_t i = 0; i < cb.bodies.size(); ++i) {
      dMass m;
      dBodyGetMass(cb.bodies[i], &m);
      mass[i] = m.mass;
      inertia[i] = Vec3(m.I[0], m.I[5], m.I[10]);
    }
    return true;
  }

  int degrees_of_freedom(int ch) const override {
    const CharacterBodies& cb = at(ch);
    int dof = cb.root_fix ? 0 : 6;
    for (dJointID j : cb.joints) {
      switch (dJointGetType(j)) {
        case dJointTypeBall: dof += 3; break;
        case dJointTypeUniversal: dof += 2; break;
        case dJointTypeHinge: dof += 1; break;
        default: break;
      }
    }
    return dof;
  }

 private:
  CharacterBodies& at(int ch) {
    return character_record(chars_, ch);
  }
  const CharacterBodies& at(int ch) const {
    return character_record(chars_, ch);
  }

  void add_ground(const Ground& g) {
    ground_ = dCreatePlane(space_, 0, 1, 0, terrain_.ground_height);
    auto info = std::make_unique<GeomInfo>();
    *info = {-1, -1, g.friction, g.restitution, g.soft_cfm, g.soft_erp};
    dGeomSetData(ground_, info.get());
    // terrain pieces are static geoms with the ground's surface (they share its GeomInfo)
    for (const TerrainBox& b : terrain_.boxes) {
      dGeomID box = dCreateBox(space_, b.size.x(), b.size.y(), b.size.z());
      dGeomSetPosition(box, b.center.x(), b.center.y(), b.center.z());
      const dQuaternion q = {b.orientation.w(), b.orientation.x(), b.orientation.y(), b.orientation.z()};
      dGeomSetQuaternion(box, q);
      terrain_geoms_.push_back(box);
    }
    for (const TerrainPlane& p : terrain_.planes)
      terrain_geoms_.push_back(dCreatePlane(space_, p.normal.x(), p.normal.y(), p.normal.z(), p.normal.dot(p.point)));
    for (dGeomID t : terrain_geoms_) dGeomSetData(t, info.get());
    geom_info_.push_back(std::move(info));
  }

  dGeomID make_geom(const Shape& s) {
    switch (s.type) {
      case ShapeType::kCapsule:
        return dCreateCapsule(space_, s.radius, (s.p2 - s.p1).norm());
      case ShapeType::kBox:
        return dCreateBox(space_, s.size.x(), s.size.y(), s.size.z());
      case ShapeType::kSphere:
        return dCreateSphere(space_, s.radius);
    }
    return nullptr;
  }

  static void place_geom(dGeomID g, const Shape& s) {
    dGeomSetOffsetPosition(g, s.center.x(), s.center.y(), s.center.z());
    if (s.type == ShapeType::kCapsule) {
      // ODE capsules lie along local z: turn +z onto the segment by the minimal rotation
      const Quat q = Quat::FromTwoVectors(Vec3::UnitZ(), (s.p2 - s.p1).normalized());
      const dQuaternion dq = {q.w(), q.x(), q.y(), q.z()};
      dGeomSetOffsetQuaternion(g, dq);
    }
  }

  static void near_callback(void* data, dGeomID o1, dGeomID o2) {
    static_cast<OdeEngine*>(data)->collide(o1, o2);
  }

  static void near_callback_characters(void* data, dGeomID o1, dGeomID o2) {
    const GeomInfo* a = static_cast<const GeomInfo*>(dGeomGetData(o1));
    const GeomInfo* b = static_cast<const GeomInfo*>(dGeomGetData(o2));
    if (a->character >= 0 && b->character >= 0) static_cast<OdeEngine*>(data)->collide(o1, o2);
  }

  /// A contact between two geoms' surfaces: the friction (the option, else the smaller), the smaller
  /// restitution, the bounce threshold and the softness given.
  dContact contact_of(const GeomInfo* a, const GeomInfo* b, double soft_cfm, double soft_erp) const {
    dContact c;
    std::memset(&c, 0, sizeof(c));
    c.surface.mode = dContactSoftERP | dContactSoftCFM | dContactApprox1 | dContactBounce;
    c.surface.mu = s_.friction >= 0 ? s_.friction : std::min(a->friction, b->friction);
    c.surface.bounce = std::min(a->restitution, b->restitution);
    c.surface.bounce_vel = s_.bounce_velocity;
    c.surface.soft_cfm = soft_cfm;
    c.surface.soft_erp = soft_erp;
    return c;
  }

  /// Two bodies of different characters in a shared world: contact joints between them, not reported as
  /// contacts (those are the ground's, what the controllers and the fall test read).
  void collide_characters(dGeomID o1, dGeomID o2, const GeomInfo* a, const GeomInfo* b) {
    dContactGeom cg[64];
    const int n = dCollide(o1, o2, int(s_.max_contacts_per_pair), cg, sizeof(dContactGeom));
    for (int k = 0; k < n; ++k) {
      dContact c = contact_of(a, b, std::max(a->soft_cfm, b->soft_cfm), std::min(a->soft_erp, b->soft_erp));
      c.geom = cg[k];
      dJointID j = dJointCreateContact(world_, contact_group_, &c);
      dJointAttach(j, dGeomGetBody(o1), dGeomGetBody(o2));
    }
  }

  void collide(dGeomID o1, dGeomID o2) {
    const GeomInfo* a = static_cast<const GeomInfo*>(dGeomGetData(o1));
    const GeomInfo* b = static_cast<const GeomInfo*>(dGeomGetData(o2));
    // character-versus-static pairs, and pairs of two characters; never a character with itself
    if (a->character >= 0 && b->character >= 0) {
      if (a->character != b->character) collide_characters(o1, o2, a, b);
      return;
    }
    if (a->character < 0 && b->character < 0) return;
    if (a->character < 0) {
      std::swap(o1, o2);
      std::swap(a, b);
    }
    dContactGeom cg[64];
    const int n = dCollide(o1, o2, int(s_.max_contacts_per_pair), cg, sizeof(dContactGeom));
    dBodyID body = dGeomGetBody(o1);
    for (int k = 0; k < n; ++k) {
      if (n_slots_ >= feedback_.size()) return;  // cannot happen: sized to geoms x max contacts x static pieces
      // the softness of the first body of the pair, which in the original is the character body
      dContact c = contact_of(a, b, a->soft_cfm, a->soft_erp);
      c.geom = cg[k];
      dJointID j = dJointCreateContact(world_, contact_group_, &c);
      dJointAttach(j, body, nullptr);
      dJointSetFeedback(j, &feedback_[n_slots_]);
      slots_[n_slots_] = {a->character, a->body, Vec3(cg[k].pos[0], cg[k].pos[1], cg[k].pos[2])};
      ++n_slots_;
    }
  }

  void check_usable() const {
    if (broken_) throw std::runtime_error("this ODE world stopped after an internal error and cannot be used again");
  }

  bool quick_;
  bool broken_ = false;  ///< ODE failed inside a call: the world is not touched again
  bool hash_space_ = false;  ///< broadphase "hash", decided once rather than by a string compare per step
  OdeSettings s_;
  EngineInfo info_;
  dWorldID world_ = nullptr;
  dThreadingImplementationID threading_ = nullptr;
  dSpaceID space_ = nullptr;
  dJointGroupID contact_group_ = nullptr;
  dGeomID ground_ = nullptr;
  Terrain terrain_;
  std::vector<dGeomID> terrain_geoms_;
  std::vector<dGeomID> char_geoms_;
  unsigned long rng_seed_ = 0;
  std::vector<CharacterBodies> chars_;
  std::vector<std::unique_ptr<GeomInfo>> geom_info_;
  std::vector<dJointFeedback> feedback_;
  std::vector<ContactSlot> slots_;
  size_t n_slots_ = 0;
};

std::string ode_quickstep_rng() {
  init_ode_once();
  RngHook& h = rng_hook();
  std::lock_guard<std::mutex> lock(ode_rng_mutex());
  return h.verified.load() ? "per-thread streams" : "serialised: " + h.why_not;
}

}  // namespace

EngineDescription describe_ode_engine(bool quick) {
  EngineDescription d;
  d.name = quick ? "ode-quick" : "ode";
  d.library = "ODE " + ode_version();
  d.solver = quick ? "dWorldQuickStep (PGS)" : "dWorldStep (Dantzig LCP)";
  d.options = ode_options(quick).specs();
  d.profile_entry_points = {"dWorldStep", "dWorldQuickStep", "dSpaceCollide", "dJointGroupEmpty", "dCollide",
                            "dJointCreateContact"};
  d.create = [quick](const OptionMap& o) -> std::unique_ptr<Engine> { return std::make_unique<OdeEngine>(o, quick); };
  if (quick) d.details = [] { return std::map<std::string, std::string>{{"quickstep_rng", ode_quickstep_rng()}}; };
  return d;
}

}  // namespace locotest
