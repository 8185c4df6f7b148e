#include "locotest/engines/bullet/bullet_engine.h"

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>

#include "locotest/core/joint_coordinates.h"

namespace locotest {
namespace {

static_assert(sizeof(btScalar) == sizeof(double), "locotest needs a double-precision Bullet (pkg-config bullet-float64)");

// Every figure is a default an option can change (bullet_options). Where it differs from Bullet's own default,
// the doc says why; docs/engines.md (## bullet) is generated from the same table.
struct BulletSettings {
  double gravity;
  long iterations;
  double erp, cfm, contact_erp, contact_cfm, friction, restitution, bounce_velocity, linear_slop;
  bool split_impulse;
  double warmstarting_factor;
  bool two_friction_directions;
  double ball_stop_erp, ball_stop_cfm;
  std::string gyroscopic;
  long plane_contact_points;
};

OptionTable<BulletSettings> bullet_option_table() {
  using S = BulletSettings;
  OptionTable<S> t;
  t.number("gravity", &S::gravity, -9.8, Bounds::closed(-1000, 1000), "vertical gravity (m/s^2), the original's")
      .integer("iterations", &S::iterations, 50L, Bounds::closed(1, 100000),
               "solver sweeps (Bullet: 10); PGS needs more to approach the exact LCP the original solved")
      .number("erp", &S::erp, 0.2, Bounds::open_closed(0, 1), "joints and hard stops, as ODE's world ERP")
      .number("cfm", &S::cfm, 0.0, Bounds::closed(0, 1), "Bullet's global CFM (relative to each row's effective mass)")
      .number("contact_erp", &S::contact_erp, -1, Bounds::closed(-1, 1),
              "contact ERP; < 0: each character body's soft ERP, as the original")
      .number("contact_cfm", &S::contact_cfm, -1, Bounds::closed(-1, 1),
              "contact CFM (ODE units); < 0: each character body's soft CFM, as the original")
      .number("friction", &S::friction, -1, Bounds::closed(-1, 1e6), "Coulomb friction; < 0: min(body, ground), as the original")
      .number("restitution", &S::restitution, -1, Bounds::closed(-1, 1),
              "restitution; < 0: min(body, ground), as the original")
      .number("bounce_velocity", &S::bounce_velocity, 1e-5, Bounds::closed(0, 1e6),
              "smallest approach speed (m/s) that bounces (Bullet: 0.2; the original: 1e-5)")
      .number("linear_slop", &S::linear_slop, 0.001, Bounds::closed_open(0, 0.1),
              "allowed penetration (m) (Bullet: 0); plays ODE's contact surface layer")
      .flag("split_impulse", &S::split_impulse, false,
            "split position correction from velocity (Bullet: on); off keeps the contact a spring-damper as in ODE")
      .number("warmstarting_factor", &S::warmstarting_factor, 0.85, Bounds::closed(0, 1),
              "share of the last step's impulses the solver starts from")
      .flag("two_friction_directions", &S::two_friction_directions, true,
            "two fixed friction directions, ODE's pyramid (Bullet: one, along the slip)")
      .number("ball_stop_erp", &S::ball_stop_erp, -1, Bounds::closed(-1, 1),
              "ERP of ball-joint stops; < 0: the character's (0.2)")
      .number("ball_stop_cfm", &S::ball_stop_cfm, -1, Bounds::closed(-1, 1e6),
              "CFM of ball-joint stops (ODE units); < 0: the character's (0.1, 4000 N m/rad at 0.5 ms)")
      .word("gyroscopic", &S::gyroscopic, "explicit", {"explicit", "implicit_body", "implicit_world", "none"},
            "gyroscopic term (Bullet: implicit_body); ODE adds the explicit term")
      .integer("plane_contact_points", &S::plane_contact_points, 4L, Bounds::closed(1, 16),
               "contact points probed for a box on the plane per step (Bullet: 1); ODE gives all corners at once");
  return t;
}

std::string bullet_library() {
#ifdef LOCOTEST_BULLET_VERSION
  return std::string("Bullet ") + LOCOTEST_BULLET_VERSION;
#else
  return "Bullet unknown";
#endif
}

const OptionTable<BulletSettings>& bullet_options() {
  static const OptionTable<BulletSettings> t = bullet_option_table();
  return t;
}

btVector3 bt(const Vec3& v) { return btVector3(v.x(), v.y(), v.z()); }

// Bullet wraps every Euler limit into [-pi, pi] (a 100 rad "no stop" would become -0.53 rad), and an empty range
// means "free". An Euler angle only reaches [-reach, reach] (pi, or pi/2 for the middle one), so a stop beyond
// that never binds: clamp it there, and free an axis whose stops both lie beyond it.
Range euler_range(Range r, double reach) {
  if (r.lo > r.hi || (r.lo <= -reach && r.hi >= reach)) return {1.0, -1.0};
  return {std::max(r.lo, -reach), std::min(r.hi, reach)};
}
btQuaternion bt(const Quat& q) { return btQuaternion(q.x(), q.y(), q.z(), q.w()); }

// a joint frame whose columns are the given (orthonormal, right-handed) axes, placed at `origin`
btTransform frame(const Vec3& x, const Vec3& y, const Vec3& z, const Vec3& origin) {
  btMatrix3x3 m(x.x(), y.x(), z.x(), x.y(), y.y(), z.y(), x.z(), y.z(), z.z());
  return btTransform(m, bt(origin));
}

// One soft stop of a ball joint: Bullet's 6-DoF Euler constraint with a single limited angle and nothing else.
// ODE solves a stop row with CFM c as (A + c/dt) lambda = b (A = J M^-1 J^T): a spring-damper with
// k = erp / (dt c) and d = (1 - erp) / c beyond the stop. Bullet cannot take that CFM on a joint row (its
// Gauss-Seidel step for the row does not include it and diverges once c/dt > 2 A), so the row is scaled
// instead: with r = A / (A + c/dt), error r b_pos and velocity damping r give lambda = r b / A, ODE's impulse
// for the row on its own. One constraint per angle, because the damping factor is per constraint.
class SoftEulerStop final : public btGeneric6DofConstraint {
 public:
  SoftEulerStop(btRigidBody& a, btRigidBody& b, const btTransform& fa, const btTransform& fb, int axis, double ode_cfm)
      : btGeneric6DofConstraint(a, b, fa, fb, /*useLinearReferenceFrameA=*/true), axis_(axis), ode_cfm_(ode_cfm) {
    setLinearLowerLimit(btVector3(1, 1, 1));  // lower > upper: free
    setLinearUpperLimit(btVector3(-1, -1, -1));
  }

  void getInfo2(btConstraintInfo2* info) override {
    btGeneric6DofConstraint::getInfo2(info);
    if (ode_cfm_ <= 0 || !getRotationalLimitMotor(axis_)->needApplyTorques()) return;
    // the stop is the only row
    const btVector3 j1(info->m_J1angularAxis[0], info->m_J1angularAxis[1], info->m_J1angularAxis[2]);
    const btVector3 j2(info->m_J2angularAxis[0], info->m_J2angularAxis[1], info->m_J2angularAxis[2]);
    const double a = j1.dot(getRigidBodyA().getInvInertiaTensorWorld() * j1) +
                     j2.dot(getRigidBodyB().getInvInertiaTensorWorld() * j2);
    if (!(a > 0)) return;
    const double r = a / (a + ode_cfm_ * info->fps);
    info->m_constraintError[0] *= r;
    info->m_damping *= r;
  }

 private:
  int axis_;
  double ode_cfm_;
};

struct BodyMaterial {
  double friction = 0, restitution = 0, soft_cfm = 0, soft_erp = 0;
};

struct CharacterBodies {
  std::vector<std::unique_ptr<btCollisionShape>> shapes;  // children before the compound that holds them
  std::vector<std::unique_ptr<btRigidBody>> bodies;
  std::vector<BodyMaterial> materials;
  std::vector<std::unique_ptr<btTypedConstraint>> joints;
  std::vector<std::pair<int, int>> joint_bodies;  // (parent, child) per joint
  int joint_dof = 0;                              // degrees of freedom the joints leave
  int root = 0;                                   // the model's root body (not necessarily body 0)
  std::unique_ptr<btFixedConstraint> root_fix;
  std::vector<Contact> contacts;
  // Bullet keeps a rotation matrix; the quaternion last handed out per body keeps the sign continuous, as an
  // integrated quaternion (ODE's) is, so that relative rotations do not jump by a full turn
  mutable std::vector<Quat> last_orientation;
};

class BulletEngine;

// the degrees of freedom a joint constraint leaves between its two bodies (its stops are extra rows)
int constraint_dof(const btTypedConstraint& c) {
  switch (c.getConstraintType()) {
    case HINGE_CONSTRAINT_TYPE:
      return 1;
    case POINT2POINT_CONSTRAINT_TYPE:
      return 3;
    case D6_CONSTRAINT_TYPE: {
      const auto& d = static_cast<const btGeneric6DofConstraint&>(c);
      int free = 0;
      btVector3 lo, hi;
      d.getLinearLowerLimit(lo);
      d.getLinearUpperLimit(hi);
      for (int k = 0; k < 3; ++k) free += lo[k] < hi[k] || lo[k] > hi[k];
      d.getAngularLowerLimit(lo);
      d.getAngularUpperLimit(hi);
      for (int k = 0; k < 3; ++k) free += lo[k] < hi[k] || lo[k] > hi[k];
      return free;
    }
    default:
      return 0;
  }
}

// the world hands its fresh contact manifolds to the adapter before the solver sees them
class TunedWorld final : public btDiscreteDynamicsWorld {
 public:
  TunedWorld(btDispatcher* d, btBroadphaseInterface* b, btConstraintSolver* s, btCollisionConfiguration* c,
             BulletEngine* owner)
      : btDiscreteDynamicsWorld(d, b, s, c), owner_(owner) {}
  void performDiscreteCollisionDetection() override;

 private:
  BulletEngine* owner_;
};

constexpr int kCharacterGroup = btBroadphaseProxy::CharacterFilter;
constexpr int kGroundGroup = btBroadphaseProxy::StaticFilter;

/// Bodies of different characters (a shared world) collide, bodies of one character never: a character body's
/// user index is its character, the ground's -1. The group and mask test of Bullet's own filter comes first.
struct OtherCharactersFilter final : btOverlapFilterCallback {
  bool needBroadphaseCollision(btBroadphaseProxy* a, btBroadphaseProxy* b) const override {
    if (!(a->m_collisionFilterGroup & b->m_collisionFilterMask) || !(b->m_collisionFilterGroup & a->m_collisionFilterMask))
      return false;
    const auto* oa = static_cast<const btCollisionObject*>(a->m_clientObject);
    const auto* ob = static_cast<const btCollisionObject*>(b->m_clientObject);
    return oa->getUserIndex() < 0 || ob->getUserIndex() < 0 || oa->getUserIndex() != ob->getUserIndex();
  }
};

class BulletEngine final : public Engine {
 public:
  explicit BulletEngine(const OptionMap& o) {
    s_ = bullet_options().parse("bullet", o);

    info_.name = "bullet";
    info_.library = bullet_library();
    info_.solver = "btSequentialImpulseConstraintSolver";
    info_.precision = "double";

    // Bullet's default pools hold 4096 manifolds and 4096 collision algorithms, about 7 MB resident per
    // world; one character needs a few dozen, and Bullet allocates beyond a pool when it runs out
    btDefaultCollisionConstructionInfo pools;
    pools.m_defaultMaxPersistentManifoldPoolSize = 128;
    pools.m_defaultMaxCollisionAlgorithmPoolSize = 128;
    config_ = std::make_unique<btDefaultCollisionConfiguration>(pools);
    // a box meeting the plane: probe this many tilted supports per step so all its corners appear at once
    if (s_.plane_contact_points > 1)
      config_->setPlaneConvexMultipointIterations(int(s_.plane_contact_points), int(s_.plane_contact_points));
    dispatcher_ = std::make_unique<btCollisionDispatcher>(config_.get());
    broadphase_ = std::make_unique<btDbvtBroadphase>();
    solver_ = std::make_unique<btSequentialImpulseConstraintSolver>();
    world_ = std::make_unique<TunedWorld>(dispatcher_.get(), broadphase_.get(), solver_.get(), config_.get(), this);
    world_->getPairCache()->setOverlapFilterCallback(&filter_);
    world_->setGravity(btVector3(0, s_.gravity, 0));
    btContactSolverInfo& si = world_->getSolverInfo();
    si.m_numIterations = int(s_.iterations);
    si.m_erp = s_.erp;
    si.m_globalCfm = s_.cfm;
    si.m_splitImpulse = s_.split_impulse ? 1 : 0;
    si.m_linearSlop = s_.linear_slop;
    si.m_warmstartingFactor = s_.warmstarting_factor;
    si.m_restitutionVelocityThreshold = s_.bounce_velocity;
    si.m_solverMode = SOLVER_SIMD;
    if (s_.warmstarting_factor > 0) si.m_solverMode |= SOLVER_USE_WARMSTARTING;
    if (s_.two_friction_directions)
      si.m_solverMode |= SOLVER_USE_2_FRICTION_DIRECTIONS | SOLVER_DISABLE_VELOCITY_DEPENDENT_FRICTION_DIRECTION;
    // the fixed anchor a held root is tied to; it never enters the world
    anchor_shape_ = std::make_unique<btSphereShape>(0.01);
    anchor_ = std::make_unique<btRigidBody>(0.0, nullptr, anchor_shape_.get());
  }

  ~BulletEngine() override {
    for (auto& c : chars_) {
      if (c.root_fix) world_->removeConstraint(c.root_fix.get());
      for (auto& j : c.joints) world_->removeConstraint(j.get());
      for (auto& b : c.bodies) world_->removeRigidBody(b.get());
    }
    for (auto& t : terrain_bodies_) world_->removeRigidBody(t.get());
    if (ground_) world_->removeRigidBody(ground_.get());
  }

  void set_terrain(const Terrain& t) override {
    if (ground_) throw std::logic_error("bullet: set_terrain after the first character");
    terrain_ = t;
  }

  const EngineInfo& info() const override { return info_; }

  OptionMap options() const override { return bullet_options().values(s_); }


  int add_character(const CharacterModel& m, const std::vector<BodyState>& pose) override {
    if (pose.size() != m.bodies.size()) throw std::invalid_argument("pose must hold one state per body");
    if (!ground_) add_ground(m.ground);
    const int id = int(chars_.size());
    chars_.emplace_back();
    CharacterBodies& cb = chars_.back();
    cb.root = m.root;
    size_t n_shapes = 0;
    for (size_t i = 0; i < m.bodies.size(); ++i) {
      const Body& b = m.bodies[i];
      btCollisionShape* shape = make_body_shape(b, cb);
      n_shapes += b.shapes.size();
      // the principal moments as given, not the shapes' own
      btRigidBody::btRigidBodyConstructionInfo ci(b.mass, nullptr, shape, bt(b.inertia));
      ci.m_startWorldTransform = btTransform(btQuaternion::getIdentity(), bt(b.position));
      ci.m_friction = b.friction;
      ci.m_restitution = b.restitution;
      auto body = std::make_unique<btRigidBody>(ci);
      body->setActivationState(DISABLE_DEACTIVATION);
      body->setDamping(0, 0);
      body->setFlags(gyroscopic_flag());
      body->setUserIndex(id);
      body->setUserIndex2(int(i));
      world_->addRigidBody(body.get(), kCharacterGroup, kGroundGroup | kCharacterGroup);
      cb.bodies.push_back(std::move(body));
      cb.materials.push_back({b.friction, b.restitution, b.soft_cfm, b.soft_erp});
      cb.last_orientation.push_back(Quat::Identity());
    }
    // joints are created in the identity pose, where every zero angle is defined
    for (size_t ji = 0; ji < m.joints.size(); ++ji) {
      const Joint& j = m.joints[ji];
      btRigidBody& p = *cb.bodies[j.parent];
      btRigidBody& c = *cb.bodies[j.child];
      cb.joint_bodies.emplace_back(j.parent, j.child);
      std::vector<std::unique_ptr<btTypedConstraint>> stops;
      cb.joints.push_back(make_joint(m, int(ji), p, c, &stops));
      cb.joint_dof += constraint_dof(*cb.joints.back());
      world_->addConstraint(cb.joints.back().get(), /*disableCollisionsBetweenLinkedBodies=*/true);
      for (auto& st : stops) {
        world_->addConstraint(st.get(), true);
        cb.joints.push_back(std::move(st));
      }
    }
    cb.contacts.reserve((n_shapes * 4 + 8) * (1 + terrain_bodies_.size()));
    set_bodies(id, pose.data());
    return id;
  }

  void fix_root(int ch, bool fixed) override {
    CharacterBodies& cb = at(ch);
    if (fixed && !cb.root_fix) {
      btRigidBody& root = *cb.bodies[size_t(cb.root)];
      cb.root_fix = std::make_unique<btFixedConstraint>(root, *anchor_, btTransform::getIdentity(),
                                                        root.getCenterOfMassTransform());
      world_->addConstraint(cb.root_fix.get(), true);
    } else if (!fixed && cb.root_fix) {
      world_->removeConstraint(cb.root_fix.get());
      cb.root_fix.reset();
    }
  }

  void set_bodies(int ch, const BodyState* in) override {
    CharacterBodies& cb = at(ch);
    for (size_t i = 0; i < cb.bodies.size(); ++i) {
      const BodyState& s = in[i];
      if (!s.position.allFinite() || !s.orientation.coeffs().allFinite() || !s.velocity.allFinite() ||
          !s.angular_velocity.allFinite() || s.orientation.norm() < 1e-12)
        throw std::invalid_argument("body state " + std::to_string(i) + " is not finite (or has a zero quaternion)");
      btRigidBody& b = *cb.bodies[i];
      const Quat q = s.orientation.normalized();
      b.setCenterOfMassTransform(btTransform(bt(q), bt(s.position)));
      cb.last_orientation[i] = q;
      b.setLinearVelocity(bt(s.velocity));
      b.setAngularVelocity(bt(s.angular_velocity));
      b.setInterpolationLinearVelocity(bt(s.velocity));
      b.setInterpolationAngularVelocity(bt(s.angular_velocity));
    }
    if (cb.root_fix)
      cb.root_fix->setFrames(btTransform::getIdentity(), cb.bodies[size_t(cb.root)]->getCenterOfMassTransform());
  }

  bool read_mass_properties(int ch, double* mass, Vec3* inertia) const override {
    const CharacterBodies& cb = at(ch);
    for (size_t i = 0; i < cb.bodies.size(); ++i) {
      const btRigidBody& b = *cb.bodies[i];
      mass[i] = 1.0 / b.getInvMass();
      const btVector3 inv = b.getInvInertiaDiagLocal();
      inertia[i] = Vec3(1.0 / inv.x(), 1.0 / inv.y(), 1.0 / inv.z());
    }
    return true;
  }

  int degrees_of_freedom(int ch) const override {
    const CharacterBodies& cb = at(ch);
    return (cb.root_fix ? 0 : 6) + cb.joint_dof;
  }

  void read_bodies(int ch, BodyState* out) const override {
    const CharacterBodies& cb = at(ch);
    for (size_t i = 0; i < cb.bodies.size(); ++i) {
      const btRigidBody& b = *cb.bodies[i];
      const btTransform& t = b.getCenterOfMassTransform();
      const btVector3& p = t.getOrigin();
      const btQuaternion q = t.getRotation();
      const btVector3& v = b.getLinearVelocity();
      const btVector3& w = b.getAngularVelocity();
      out[i].position = Vec3(p.x(), p.y(), p.z());
      Quat o(q.w(), q.x(), q.y(), q.z());
      if (o.coeffs().dot(cb.last_orientation[i].coeffs()) < 0) o.coeffs() = -o.coeffs();
      cb.last_orientation[i] = o;
      out[i].orientation = o;
      out[i].velocity = Vec3(v.x(), v.y(), v.z());
      out[i].angular_velocity = Vec3(w.x(), w.y(), w.z());
    }
  }

  void add_joint_torques(int ch, const Vec3* tau) override {
    CharacterBodies& cb = at(ch);
    for (size_t j = 0; j < cb.joint_bodies.size(); ++j) {
      const btVector3 t = bt(tau[j]);
      cb.bodies[cb.joint_bodies[j].first]->applyTorque(t);
      cb.bodies[cb.joint_bodies[j].second]->applyTorque(-t);
    }
  }

  // docs/engines.md#bullet: what Bullet offers for joint PD, and why none of it is an implicit drive here
  void set_joint_drives(int, const JointDrive*) override {
    throw std::invalid_argument(
        "engine 'bullet' has no implicit joint drive (pd=\"engine\"): btGeneric6DofSpring2Constraint's springs "
        "are explicit (stiffness and damping act on the state at the start of the step, as an explicit PD), and "
        "the hinge and 6-DoF motors of its rigid-body constraints are velocity motors with an impulse limit, with "
        "no position target; only btMultiBody's joint motors (which this maximal-coordinate adapter does not use) "
        "take a position target");
  }

  void add_body_wrench(int ch, int body, const Vec3& f, const Vec3& t) override {
    CharacterBodies& cb = at(ch);
    if (body < 0 || size_t(body) >= cb.bodies.size()) throw std::out_of_range("body index out of range");
    cb.bodies[body]->applyCentralForce(bt(f));
    cb.bodies[body]->applyTorque(bt(t));
  }

  void step(double dt) override {
    if (!(dt > 0) || !std::isfinite(dt)) throw std::invalid_argument("dt must be a positive finite number");
    // no sub-steps, no interpolation: exactly one step of dt (forces are cleared after it)
    world_->stepSimulation(dt, 0, dt);
    read_contacts(dt);
  }

  const std::vector<Contact>& contacts(int ch) const override { return at(ch).contacts; }

  // contact parameters of the original, set on every point of every manifold before the solver runs
  void tune_contacts() {
    const int n = dispatcher_->getNumManifolds();
    for (int k = 0; k < n; ++k) {
      btPersistentManifold* mf = dispatcher_->getManifoldByIndexInternal(k);
      const BodyMaterial* a = material(mf->getBody0());
      const BodyMaterial* b = material(mf->getBody1());
      const BodyMaterial* body = a ? a : b;
      const BodyMaterial* other = a ? b : nullptr;
      if (!body) continue;
      const BodyMaterial& ground = other ? *other : ground_material_;
      const double mu = s_.friction >= 0 ? s_.friction : std::min(body->friction, ground.friction);
      const double e = s_.restitution >= 0 ? s_.restitution : std::min(body->restitution, ground.restitution);
      // the softness of the character body, as in the original
      const double cfm = s_.contact_cfm >= 0 ? s_.contact_cfm : body->soft_cfm;
      const double erp = s_.contact_erp >= 0 ? s_.contact_erp : body->soft_erp;
      for (int i = 0; i < mf->getNumContacts(); ++i) {
        btManifoldPoint& pt = mf->getContactPoint(i);
        pt.m_combinedFriction = mu;
        pt.m_combinedRestitution = e;
        pt.m_combinedRollingFriction = 0;
        pt.m_combinedSpinningFriction = 0;
        pt.m_contactCFM = cfm;
        pt.m_contactERP = erp;
        pt.m_contactPointFlags |= BT_CONTACT_FLAG_HAS_CONTACT_CFM | BT_CONTACT_FLAG_HAS_CONTACT_ERP;
      }
    }
  }

 private:
  CharacterBodies& at(int ch) {
    return character_record(chars_, ch);
  }
  const CharacterBodies& at(int ch) const {
    return character_record(chars_, ch);
  }

  // the material of a character body, or nullptr for the ground
  const BodyMaterial* material(const btCollisionObject* o) const {
    const int ch = o->getUserIndex();
    if (ch < 0 || size_t(ch) >= chars_.size()) return nullptr;
    return &chars_[ch].materials[o->getUserIndex2()];
  }

  int gyroscopic_flag() const {
    if (s_.gyroscopic == "explicit") return BT_ENABLE_GYROSCOPIC_FORCE_EXPLICIT;
    if (s_.gyroscopic == "implicit_body") return BT_ENABLE_GYROSCOPIC_FORCE_IMPLICIT_BODY;
    if (s_.gyroscopic == "implicit_world") return BT_ENABLE_GYROSCOPIC_FORCE_IMPLICIT_WORLD;
    return 0;
  }

  void add_ground(const Ground& g) {
    ground_shape_ = std::make_unique<btStaticPlaneShape>(btVector3(0, 1, 0), terrain_.ground_height);
    btRigidBody::btRigidBodyConstructionInfo ci(0.0, nullptr, ground_shape_.get());
    ci.m_friction = g.friction;
    ci.m_restitution = g.restitution;
    ground_ = std::make_unique<btRigidBody>(ci);
    ground_->setUserIndex(-1);
    ground_->setUserIndex2(-1);
    ground_material_ = {g.friction, g.restitution, g.soft_cfm, g.soft_erp};
    world_->addRigidBody(ground_.get(), kGroundGroup, btBroadphaseProxy::AllFilter ^ kGroundGroup);
    // terrain pieces: static bodies like the ground (user index -1: the ground's material in tune_contacts)
    auto add_static = [&](std::unique_ptr<btCollisionShape> shape, const btTransform& where) {
      btRigidBody::btRigidBodyConstructionInfo tci(0.0, nullptr, shape.get());
      tci.m_friction = g.friction;
      tci.m_restitution = g.restitution;
      tci.m_startWorldTransform = where;
      auto body = std::make_unique<btRigidBody>(tci);
      body->setUserIndex(-1);
      body->setUserIndex2(-1);
      world_->addRigidBody(body.get(), kGroundGroup, btBroadphaseProxy::AllFilter ^ kGroundGroup);
      terrain_shapes_.push_back(std::move(shape));
      terrain_bodies_.push_back(std::move(body));
    };
    for (const TerrainBox& b : terrain_.boxes)
      add_static(std::make_unique<btBoxShape>(bt(0.5 * b.size)), btTransform(bt(b.orientation), bt(b.center)));
    for (const TerrainPlane& p : terrain_.planes)
      add_static(std::make_unique<btStaticPlaneShape>(bt(p.normal), p.normal.dot(p.point)), btTransform::getIdentity());
  }

  static std::unique_ptr<btCollisionShape> make_shape(const Shape& s, btTransform* local) {
    switch (s.type) {
      case ShapeType::kCapsule: {
        // Bullet capsules lie along local y: turn +y onto the segment by the minimal rotation
        const Vec3 d = s.p2 - s.p1;
        const Quat q = d.norm() > 0 ? Quat::FromTwoVectors(Vec3::UnitY(), d.normalized()) : Quat::Identity();
        *local = btTransform(bt(q), bt(0.5 * (s.p1 + s.p2)));
        return std::make_unique<btCapsuleShape>(s.radius, d.norm());
      }
      case ShapeType::kBox:
        *local = btTransform(btQuaternion::getIdentity(), bt(s.center));
        return std::make_unique<btBoxShape>(bt(0.5 * s.size));
      case ShapeType::kSphere:
        *local = btTransform(btQuaternion::getIdentity(), bt(s.center));
        return std::make_unique<btSphereShape>(s.radius);
    }
    throw std::invalid_argument("unknown shape type");
  }

  static bool is_identity(const btTransform& t) {
    return t.getOrigin().length2() == 0 && t.getRotation() == btQuaternion::getIdentity();
  }

  btCollisionShape* make_body_shape(const Body& b, CharacterBodies& cb) {
    if (b.shapes.empty()) {
      // a body without geometry still needs a shape for Bullet; give it one that never touches anything
      auto empty = std::make_unique<btCompoundShape>();
      cb.shapes.push_back(std::move(empty));
      return cb.shapes.back().get();
    }
    btTransform local;
    if (b.shapes.size() == 1) {
      auto s = make_shape(b.shapes[0], &local);
      if (is_identity(local)) {
        cb.shapes.push_back(std::move(s));
        return cb.shapes.back().get();
      }
      auto compound = std::make_unique<btCompoundShape>(true, 1);
      compound->addChildShape(local, s.get());
      cb.shapes.push_back(std::move(s));
      cb.shapes.push_back(std::move(compound));
      return cb.shapes.back().get();
    }
    auto compound = std::make_unique<btCompoundShape>(true, int(b.shapes.size()));
    for (const Shape& sh : b.shapes) {
      auto s = make_shape(sh, &local);
      compound->addChildShape(local, s.get());
      cb.shapes.push_back(std::move(s));
    }
    cb.shapes.push_back(std::move(compound));
    return cb.shapes.back().get();
  }

  // body A of every joint constraint is the child, body B the parent: Bullet's angles then read the child's
  // rotation relative to the parent (checked in tests/conformance/test_engine_bullet.py against joint_coordinates)
  std::unique_ptr<btTypedConstraint> make_joint(const CharacterModel& m, int ji, btRigidBody& p, btRigidBody& c,
                                                std::vector<std::unique_ptr<btTypedConstraint>>* extra) {
    const Joint& j = m.joints[ji];
    const Body& bp = m.bodies[j.parent];
    const Body& bc = m.bodies[j.child];
    const Vec3 anchor = bp.position + j.anchor_parent;  // world, identity pose
    const Vec3 in_parent = anchor - bp.position, in_child = anchor - bc.position;
    switch (j.type) {
      case JointType::kHinge: {
        const Vec3 z = j.axis.normalized();
        const Vec3 x = z.unitOrthogonal(), y = z.cross(x);
        auto h = std::make_unique<btHingeConstraint>(c, p, frame(x, y, z, in_child), frame(x, y, z, in_parent),
                                                     /*useReferenceFrameA=*/false);
        // ODE's hard stop: world ERP, no bounce (Bullet's limit otherwise scales ERP by 0.3 and bounces)
        // a range of a full turn or more is no stop at all (Bullet would wrap it)
        if (j.limit.lo <= j.limit.hi && j.limit.hi - j.limit.lo < 2 * SIMD_PI)
          h->setLimit(j.limit.lo, j.limit.hi, 0.9, 1.0, 0.0);
        return h;
      }
      case JointType::kUniversal: {
        // Euler x fixed in the parent, z fixed in the child, the middle angle locked at 0: a universal joint.
        // docs/controller.md, Q1: the original's ankle keeps b in the parent (shin) and a in the child (foot),
        // q = Q(beta, b) Q(alpha, a)
        const bool reversed = m.quirks.universal_axes_reversed;
        const Vec3 x = (reversed ? j.axis_b : j.axis_a).normalized();
        const Vec3 z = (reversed ? j.axis_a : j.axis_b).normalized();
        const Vec3 y = z.cross(x);
        const Range rx = reversed ? j.limit_b : j.limit_a, rz = reversed ? j.limit_a : j.limit_b;
        auto u = std::make_unique<btGeneric6DofConstraint>(c, p, frame(x, y, z, in_child), frame(x, y, z, in_parent),
                                                           /*useLinearReferenceFrameA=*/true);
        lock_linear(*u);
        const Range ex = euler_range(rx, SIMD_PI), ez = euler_range(rz, SIMD_PI);
        u->setAngularLowerLimit(btVector3(ex.lo, 0, ez.lo));
        u->setAngularUpperLimit(btVector3(ex.hi, 0, ez.hi));
        for (int k = 0; k < 3; ++k) {
          u->setParam(BT_CONSTRAINT_STOP_ERP, s_.erp, 3 + k);
          u->setParam(BT_CONSTRAINT_STOP_CFM, 0.0, 3 + k);
        }
        return u;
      }
      case JointType::kBall: {
        // the socket, then one soft stop per limited Euler angle. Euler axes (swing1, swing2, swing1 x swing2):
        // x fixed in the parent, z (= -twist) in the child, as the original's Euler angular motor; the stops in
        // the convention of joint_coordinate_limits (coordinate 2 is about +twist = -z)
        auto socket = std::make_unique<btPoint2PointConstraint>(c, p, bt(in_child), bt(in_parent));
        const Vec3 x = j.swing1.normalized();
        const Vec3 y = j.swing2.normalized();
        const Vec3 z = x.cross(y);
        const Eigen::Matrix<double, 3, 2> L = joint_coordinate_limits(m, ji);
        const Range r[3] = {euler_range({L(0, 0), L(0, 1)}, SIMD_PI), euler_range({L(1, 0), L(1, 1)}, SIMD_HALF_PI),
                            euler_range({-L(2, 1), -L(2, 0)}, SIMD_PI)};
        const double erp = s_.ball_stop_erp >= 0 ? s_.ball_stop_erp : j.limit_erp;
        const double cfm = s_.ball_stop_cfm >= 0 ? s_.ball_stop_cfm : j.limit_cfm;
        for (int k = 0; k < 3; ++k) {
          if (r[k].lo > r[k].hi) continue;  // no stop on this angle
          auto st = std::make_unique<SoftEulerStop>(c, p, frame(x, y, z, in_child), frame(x, y, z, in_parent), k, cfm);
          btVector3 lo(1, 1, 1), hi(-1, -1, -1);
          lo[k] = r[k].lo;
          hi[k] = r[k].hi;
          st->setAngularLowerLimit(lo);
          st->setAngularUpperLimit(hi);
          st->setParam(BT_CONSTRAINT_STOP_ERP, erp, 3 + k);
          st->setParam(BT_CONSTRAINT_STOP_CFM, 0.0, 3 + k);
          extra->push_back(std::move(st));
        }
        return socket;
      }
    }
    throw std::invalid_argument("unknown joint type");
  }

  void lock_linear(btGeneric6DofConstraint& g) const {
    g.setLinearLowerLimit(btVector3(0, 0, 0));
    g.setLinearUpperLimit(btVector3(0, 0, 0));
    for (int k = 0; k < 3; ++k) {
      g.setParam(BT_CONSTRAINT_STOP_ERP, s_.erp, k);
      g.setParam(BT_CONSTRAINT_STOP_CFM, 0.0, k);
    }
  }

  void read_contacts(double dt) {
    for (auto& c : chars_) c.contacts.clear();
    const double inv_dt = 1.0 / dt;
    const int n = dispatcher_->getNumManifolds();
    for (int k = 0; k < n; ++k) {
      const btPersistentManifold* mf = dispatcher_->getManifoldByIndexInternal(k);
      const btCollisionObject* o0 = mf->getBody0();
      const btCollisionObject* o1 = mf->getBody1();
      const bool first = material(o0) != nullptr;
      const btCollisionObject* body = first ? o0 : o1;
      if (!material(body)) continue;
      if (first && material(o1)) continue;  // two characters of a shared world: not a ground contact
      const double sign = first ? 1.0 : -1.0;  // Bullet's impulses act on body 0
      CharacterBodies& cb = chars_[body->getUserIndex()];
      for (int i = 0; i < mf->getNumContacts(); ++i) {
        const btManifoldPoint& pt = mf->getContactPoint(i);
        btVector3 imp = pt.m_normalWorldOnB * pt.m_appliedImpulse + pt.m_lateralFrictionDir1 * pt.m_appliedImpulseLateral1;
        if (s_.two_friction_directions) imp += pt.m_lateralFrictionDir2 * pt.m_appliedImpulseLateral2;
        // a manifold keeps points up to 2 cm apart: report those that touch or pushed, as ODE reports overlaps
        if (pt.getDistance() > 0 && pt.m_appliedImpulse == 0) continue;
        const btVector3& at = first ? pt.getPositionWorldOnA() : pt.getPositionWorldOnB();
        const btVector3 f = imp * (sign * inv_dt);
        cb.contacts.push_back({body->getUserIndex2(), Vec3(at.x(), at.y(), at.z()), Vec3(f.x(), f.y(), f.z())});
      }
    }
  }

  BulletSettings s_;
  EngineInfo info_;
  // declaration order is destruction order reversed: the world goes before what it uses
  std::unique_ptr<btDefaultCollisionConfiguration> config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btDbvtBroadphase> broadphase_;
  OtherCharactersFilter filter_;
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver_;
  std::unique_ptr<btCollisionShape> anchor_shape_;
  std::unique_ptr<btRigidBody> anchor_;
  std::unique_ptr<btCollisionShape> ground_shape_;
  Terrain terrain_;
  std::vector<std::unique_ptr<btCollisionShape>> terrain_shapes_;
  std::vector<std::unique_ptr<btRigidBody>> terrain_bodies_;
  std::vector<CharacterBodies> chars_;
  std::unique_ptr<btRigidBody> ground_;
  BodyMaterial ground_material_;
  std::unique_ptr<TunedWorld> world_;
};

void TunedWorld::performDiscreteCollisionDetection() {
  btDiscreteDynamicsWorld::performDiscreteCollisionDetection();
  owner_->tune_contacts();
}

}  // namespace

EngineDescription describe_bullet_engine() {
  EngineDescription d;
  d.name = "bullet";
  d.library = bullet_library();
  d.solver = "btSequentialImpulseConstraintSolver";
  d.options = bullet_options().specs();
  d.profile_entry_points = {"btDiscreteDynamicsWorld::stepSimulation"};
  d.create = [](const OptionMap& o) -> std::unique_ptr<Engine> { return std::make_unique<BulletEngine>(o); };
  return d;
}

}  // namespace locotest
