// The scene both PhysX adapters build on (PhysxEngineBase: the ground and terrain, the characters' bodies as
// the Engine interface reads and pushes them, the torque stops, the step), the option table, and
// describe_physx_engine, which hands each name its adapter (physx_rigid.cc, physx_articulation.cc).
#include "locotest/engines/physx/physx_engine.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "locotest/engines/physx/physx_shared.h"

namespace locotest {
namespace physx_adapter {
namespace {

OptionTable<PhysxSettings> physx_option_table(bool articulation) {
  using S = PhysxSettings;
  OptionTable<S> t;
  t.number("gravity", &S::gravity, -9.8, Bounds::closed(-1000, 1000), "vertical gravity (m/s^2), the original's")
      .word("solver", &S::solver, "tgs", {"tgs", "pgs"},
            "temporal Gauss-Seidel (SAPIEN's default) or projected Gauss-Seidel (PhysX's own default)")
      .integer("position_iterations", &S::position_iterations, 32L, Bounds::closed(1, 255),
               "solver position iterations per body (PhysX: 4): joints and stops stay tight under the controller's torques")
      .integer("velocity_iterations", &S::velocity_iterations, 4L, Bounds::closed(0, 255),
               "solver velocity iterations per body (PhysX: 1)")
      .flag("enhanced_determinism", &S::enhanced_determinism, false,
            "PhysX's eENABLE_ENHANCED_DETERMINISM; reruns are bit-identical without it (one world, one thread)")
      .flag("friction_every_iteration", &S::friction_every_iteration, true,
            "PGS: solve friction in every iteration, not only the last few (SAPIEN's default); TGS always does")
      .flag("pcm", &S::pcm, true, "persistent contact manifolds (PhysX's default contact generation)")

      .number("contact_offset", &S::contact_offset, 0.002, Bounds::closed_open(0.0, 1.0),
              "distance (m) at which a shape starts generating contacts (PhysX: 0.02); small, so that only "
              "touching points are reported")
      .number("rest_offset", &S::rest_offset, 0.0, Bounds::closed_open(-0.1, 0.1),
              "distance (m) at which shapes come to rest (PhysX's default: touching)")
      .number("bounce_threshold", &S::bounce_threshold, 0.2, Bounds::closed(0, 1e6),
              "smallest approach speed (m/s) that bounces (PhysX's default; SAPIEN's: 2; the original's: 1e-5)")
      .number("friction", &S::friction, -1, Bounds::closed(-1, 1e6),
              "Coulomb friction of every contact; < 0: min(body, ground), the original's rule")
      .number("restitution", &S::restitution, -1, Bounds::closed(-1, 1),
              "restitution of every contact; < 0: min(body, ground), the original's rule")
      .number("max_depenetration_velocity", &S::max_depenetration_velocity, 1.0, Bounds::above(0),
              "largest velocity (m/s) at which contacts correct penetration: ODE's max correcting velocity "
              "(PhysX: unlimited)")
      .number("max_angular_velocity", &S::max_angular_velocity, 1e4, Bounds::above(0),
              "cap on every body's angular velocity (rad/s) (PhysX: 100, which a falling head reaches here; ODE has none)");
  // an articulation's links integrate their gyroscopic terms in reduced coordinates already
  if (!articulation)
    t.flag("gyroscopic", &S::gyroscopic, true,
           "integrate the gyroscopic term of every body (PhysX: off); ODE, the original's engine, includes it");
  if (!articulation)
    t.word("swing_limit", &S::swing_limit, "pyramid", {"pyramid", "cone"},
           "ball-joint swing stops: a pyramid (one range per swing axis, as the original's per-axis stops) or "
           "PhysX's elliptical cone (symmetric, the larger bound of each axis)")
        .word("ball_stops", &S::ball_stops, "torques", {"torques", "d6"},
              "ball-joint stops: the original's Euler-motor stops as torques (core/soft_stops; what the conformance "
              "suite checks) or PhysX's D6 twist and swing limits, soft with the character's spring");
  t.word("broad_phase", &S::broad_phase, "sap", {"sap", "abp", "pabp"},
         "broad phase: sweep and prune, which keeps its buffers from one step to the next, or automatic box "
         "pruning (SAPIEN's) or its parallel form, which allocate their sort buffers every step (the motion is "
         "the same bits with each)");
  t.integer("cpu_workers", &S::cpu_workers, 0L, Bounds::closed(0, 64),
            "PhysX worker threads per world: 0 steps on the calling thread, so locotest's own pool is the only one");
  return t;
}

const char* solver_text(bool articulation) {
  return articulation ? "reduced-coordinate articulation, TGS or PGS (option solver)"
                      : "rigid dynamics, D6 joints, TGS or PGS (option solver)";
}

// collision groups in SAPIEN's filter (two shapes collide iff (A.g0 & B.g1 or A.g1 & B.g0) and not (A.g2 & B.g2
// with the same g3)): characters touch the ground and, in a shared world, each other; never themselves
constexpr uint32_t kGroundBit = 1, kCharacterBit = 2, kSelfBit = 1;
constexpr bool kCharactersCollide = true;
std::array<uint32_t, 4> ground_groups() { return {kGroundBit, kCharacterBit, 0, 0}; }
std::array<uint32_t, 4> character_groups(int character) {
  // a character never collides with itself (the original's bodies of one character do not touch)
  return {kCharacterBit, kGroundBit | (kCharactersCollide ? kCharacterBit : 0u), kSelfBit,
          uint32_t(character + 1) & 0xffffu};
}

}  // namespace

const OptionTable<PhysxSettings>& physx_options(bool articulation) {
  static const OptionTable<PhysxSettings> maximal = physx_option_table(false);
  static const OptionTable<PhysxSettings> reduced = physx_option_table(true);
  return articulation ? reduced : maximal;
}

const char* engine_name(bool articulation) { return articulation ? "physx-articulation" : "physx"; }

std::string physx_library() {
  std::string v = "PhysX " + std::to_string(PX_PHYSICS_VERSION_MAJOR) + "." + std::to_string(PX_PHYSICS_VERSION_MINOR) +
                  "." + std::to_string(PX_PHYSICS_VERSION_BUGFIX);
#ifdef LOCOTEST_SAPIEN_VERSION
  v += std::string(" (sapien ") + LOCOTEST_SAPIEN_VERSION + ")";
#endif
  return v;
}

// ---- the scene both adapters build on -----------------------------------------------------------------
PhysxEngineBase::PhysxEngineBase(const OptionMap& o, bool articulation)
    : articulation_(articulation), kinematic_root_(!articulation) {
  s_ = physx_options(articulation).parse(engine_name(articulation), o);
  if (articulation_) s_.ball_stops = "torques";
  info_.name = engine_name(articulation);
  info_.library = physx_library();
  info_.solver = std::string(articulation ? "articulation, " : "rigid dynamics, D6 joints, ") +
                 (s_.solver == "tgs" ? "TGS" : "PGS");
  info_.precision = "single";

  std::lock_guard<std::mutex> lock(build_mutex());
  check_thread_keys(engine_name(articulation));
  system_ = make_physx_system(s_);
  live_.count();
  scene_ = std::make_shared<sp::Scene>(std::vector<std::shared_ptr<sp::System>>{system_});
  pxscene_ = system_->getPxScene();
  // our own contact reports instead of SAPIEN's, which allocate a list per pair and step
  pxscene_->setSimulationEventCallback(&sink_);

  // the ground: a static plane (PhysX's plane is x <= 0 in its frame: turn +x onto +y)
  ground_material_ = std::make_shared<spx::PhysxMaterial>(2.5f, 2.5f, 0.35f);
  combine_min(*ground_material_);
  ground_ = std::make_shared<sp::Entity>();
  auto ground = std::make_shared<spx::PhysxRigidStaticComponent>();
  auto plane = std::make_shared<spx::PhysxCollisionShapePlane>(ground_material_);
  plane->setLocalPose(sp::Pose(sp::Vec3(0.f), sp::Quat(sp::Vec3(0.f, 0.f, 1.f), float(M_PI / 2))));
  plane->setCollisionGroups(ground_groups());
  plane->setContactOffset(float(s_.contact_offset));
  plane->setRestOffset(float(s_.rest_offset));
  ground->attachCollision(plane);
  ground_->addComponent(ground);
  scene_->addEntity(ground_);
}

PhysxEngineBase::~PhysxEngineBase() {
  std::lock_guard<std::mutex> lock(build_mutex());
  if (pxscene_) pxscene_->setSimulationEventCallback(nullptr);
  chars_.clear();
  if (scene_) scene_->clear();
  scene_.reset();
  system_.reset();
}

// kept until the first character, which builds it beside the ground (build_terrain)
void PhysxEngineBase::set_terrain(const Terrain& t) {
  if (!chars_.empty()) throw std::logic_error(std::string(info_.name) + ": set_terrain after the first character");
  terrain_ = t;
}

int PhysxEngineBase::add_character(const CharacterModel& m, const std::vector<BodyState>& pose) {
  if (pose.size() != m.bodies.size()) throw std::invalid_argument("pose must hold one state per body");
  std::lock_guard<std::mutex> lock(build_mutex());
  if (chars_.empty()) {
    set_ground(m.ground);
    build_terrain();
  }
  const int id = int(chars_.size());
  chars_.push_back(std::make_unique<PxCharacter>());
  PxCharacter& c = *chars_.back();
  c.model = m;
  c.root = m.root;
  build_character(id, c);
  size_t n_shapes = 0;
  for (size_t i = 0; i < m.bodies.size(); ++i) {
    n_shapes += m.bodies[i].shapes.size();
    sink_.owners[c.bodies[i].actor] = {id, int(i)};
  }
  for (size_t j = 0; j < m.joints.size(); ++j)
    if (m.joints[j].type == JointType::kBall && !d6_ball_stops(m, int(j))) {
      SoftBallStops st = soft_ball_stops(m, int(j));
      if (st.active[0] || st.active[1] || st.active[2]) c.torque_stops.push_back(st);
    }
  c.contacts.reserve((n_shapes * 8 + 16) * (1 + terrain_.boxes.size() + terrain_.planes.size()));
  sink_.lists.clear();
  for (auto& ch : chars_) sink_.lists.push_back(&ch->contacts);
  set_limits(c, tuned_dt_);
  set_bodies(id, pose.data());
  return id;
}

void PhysxEngineBase::fix_root(int ch, bool fixed) {
  PxCharacter& c = at(ch);
  if (fixed == c.root_fixed) return;
  set_root_fixed(ch, c, fixed);
}

void PhysxEngineBase::set_bodies(int ch, const BodyState* in) {
  PxCharacter& c = at(ch);
  for (size_t i = 0; i < c.bodies.size(); ++i) {
    const BodyState& s = in[i];
    if (!s.position.allFinite() || !s.orientation.coeffs().allFinite() || !s.velocity.allFinite() ||
        !s.angular_velocity.allFinite() || s.orientation.norm() < 1e-12)
      throw std::invalid_argument("body state " + std::to_string(i) + " is not finite (or has a zero quaternion)");
  }
  write_bodies(c, in);
}

void PhysxEngineBase::read_bodies(int ch, BodyState* out) const {
  const PxCharacter& c = at(ch);
  for (size_t i = 0; i < c.bodies.size(); ++i) {
    const px::PxRigidBody* a = c.bodies[i].actor;
    const px::PxTransform t = a->getGlobalPose();
    out[i].position = v3(t.p);
    out[i].orientation = Quat(t.q.w, t.q.x, t.q.y, t.q.z);
    out[i].velocity = v3(a->getLinearVelocity());
    out[i].angular_velocity = v3(a->getAngularVelocity());
  }
}

bool PhysxEngineBase::read_mass_properties(int ch, double* mass, Vec3* inertia) const {
  const PxCharacter& c = at(ch);
  for (size_t i = 0; i < c.bodies.size(); ++i) {
    mass[i] = c.bodies[i].actor->getMass();
    inertia[i] = v3(c.bodies[i].actor->getMassSpaceInertiaTensor());
  }
  return true;
}

int PhysxEngineBase::degrees_of_freedom(int ch) const {
  const PxCharacter& c = at(ch);
  int n = c.root_fixed ? 0 : 6;
  for (int d : c.joint_dof) n += d;
  return n;
}

void PhysxEngineBase::add_joint_torques(int ch, const Vec3* tau) {
  PxCharacter& c = at(ch);
  for (size_t j = 0; j < c.model.joints.size(); ++j) {
    const Joint& jt = c.model.joints[j];
    const px::PxVec3 t = pxv(tau[j]);
    add_torque(c, jt.parent, t);
    add_torque(c, jt.child, -t);
  }
}

void PhysxEngineBase::add_body_wrench(int ch, int body, const Vec3& f, const Vec3& t) {
  PxCharacter& c = at(ch);
  if (body < 0 || size_t(body) >= c.bodies.size()) throw std::out_of_range("body index out of range");
  if (c.root_fixed && body == c.root && kinematic_root_) return;  // kinematic: it takes no forces
  c.bodies[size_t(body)].actor->addForce(pxv(f), px::PxForceMode::eFORCE, false);
  add_torque(c, body, pxv(t));
}

void PhysxEngineBase::set_joint_drives(int ch, const JointDrive* drives) {
  PxCharacter& c = at(ch);
  c.drive_set.assign(drives, drives + c.model.joints.size());
  c.driven = true;
}

void PhysxEngineBase::step(double dt) {
  if (!(dt > 0) || !std::isfinite(dt)) throw std::invalid_argument("dt must be a positive finite number");
  if (!unusable_.empty()) throw std::runtime_error("the physx engine is unusable after an earlier failure: " + unusable_);
  if (dt != tuned_dt_) {
    tuned_dt_ = dt;
    for (auto& c : chars_) set_limits(*c, dt);
  }
  for (auto& c : chars_) apply_torque_stops(*c, dt);
  for (auto& c : chars_)
    if (c->driven) apply_drives(*c);
  for (auto& c : chars_) c->contacts.clear();
  sink_.inv_dt = 1.0 / dt;
  std::vector<Scratch>& scratch = thread_scratch();
  pxscene_->simulate(float(dt), nullptr, scratch.data(), px::PxU32(scratch.size() * sizeof(Scratch)));
  pxscene_->fetchResults(true);
  for (auto& c : chars_)
    if (c->driven) {
      drives_off(*c);
      c->driven = false;
    }
  for (auto& c : chars_)
    for (const PxBody& b : c->bodies) {
      const px::PxTransform t = b.actor->getGlobalPose();
      if (!t.isFinite() || !b.actor->getLinearVelocity().isFinite() || !b.actor->getAngularVelocity().isFinite()) {
        unusable_ = "PhysX state is not finite";
        throw SimulationDiverged(unusable_);
      }
    }
}

// PhysX's solver takes its temporary memory from here before it asks the heap. simulate() and fetchResults()
// both run inside step(), on the thread that steps the world, so the worlds a thread steps share one block:
// its first step makes it, and it is held per thread, not per world
std::vector<PhysxEngineBase::Scratch>& PhysxEngineBase::thread_scratch() {
  thread_local std::vector<Scratch> block(kScratchBytes / sizeof(Scratch), Scratch{});
  return block;
}

void PhysxEngineBase::add_torque(PxCharacter& c, int body, const px::PxVec3& t) {
  if (c.root_fixed && body == c.root && kinematic_root_) return;  // kinematic: it takes no forces
  c.bodies[size_t(body)].actor->addTorque(t, px::PxForceMode::eFORCE, false);
}

void PhysxEngineBase::combine_min(spx::PhysxMaterial& m) {
  m.getPxMaterial()->setFrictionCombineMode(px::PxCombineMode::eMIN);
  m.getPxMaterial()->setRestitutionCombineMode(px::PxCombineMode::eMIN);
}

void PhysxEngineBase::set_ground(const Ground& g) {
  const float mu = float(s_.friction >= 0 ? s_.friction : g.friction);
  const float e = float(s_.restitution >= 0 ? s_.restitution : g.restitution);
  ground_material_->setStaticFriction(mu);
  ground_material_->setDynamicFriction(mu);
  ground_material_->setRestitution(e);
}

// The terrain beside the ground: the ground plane's actor moved to terrain_.ground_height, and one static actor whose
// shapes are the boxes and the half-spaces, each with the ground's material, collision groups and offsets, so
// that the filter, the contact reports (ContactSink: an actor that is no character's is the ground) and the
// material's combine rule treat them as the ground. The empty terrain builds nothing: the flat ground keeps
// its bits.
void PhysxEngineBase::build_terrain() {
  if (terrain_.empty()) return;
  // the ground's actor moves (SAPIEN fixes a shape's local pose once it is attached)
  ground_->setPose(sp::Pose(sp::Vec3(0.f, float(terrain_.ground_height), 0.f)));
  if (terrain_.boxes.empty() && terrain_.planes.empty()) return;
  auto statics = std::make_shared<spx::PhysxRigidStaticComponent>();
  auto add = [&](std::shared_ptr<spx::PhysxCollisionShape> shape, const sp::Pose& pose) {
    shape->setLocalPose(pose);
    shape->setCollisionGroups(ground_groups());
    shape->setContactOffset(float(s_.contact_offset));
    shape->setRestOffset(float(s_.rest_offset));
    statics->attachCollision(shape);
  };
  for (const TerrainBox& b : terrain_.boxes)
    add(std::make_shared<spx::PhysxCollisionShapeBox>(spv(0.5 * b.size), ground_material_),
        sp::Pose(spv(b.center), spq(b.orientation.normalized())));
  for (const TerrainPlane& p : terrain_.planes) {
    // PhysX's plane is x <= 0 in its frame: +x turned onto the normal, through the plane's point nearest the
    // origin (single precision keeps more of the plane there than at a far point)
    const Vec3 n = p.normal.normalized();
    add(std::make_shared<spx::PhysxCollisionShapePlane>(ground_material_),
        sp::Pose(spv(n * n.dot(p.point)), spq(Quat::FromTwoVectors(Vec3::UnitX(), n))));
  }
  terrain_entity_ = std::make_shared<sp::Entity>();
  terrain_entity_->addComponent(statics);
  scene_->addEntity(terrain_entity_);
}

std::shared_ptr<spx::PhysxMaterial> PhysxEngineBase::body_material(const Body& b) {
  const float mu = float(s_.friction >= 0 ? s_.friction : b.friction);
  const float e = float(s_.restitution >= 0 ? s_.restitution : b.restitution);
  auto m = std::make_shared<spx::PhysxMaterial>(mu, mu, e);
  combine_min(*m);
  return m;
}

// the body's shapes, then its mass and principal moments (SAPIEN recomputes the mass when a shape is added)
void PhysxEngineBase::dress_body(int id, const Body& b, spx::PhysxRigidBodyComponent& comp) {
  auto mat = body_material(b);
  for (const Shape& s : b.shapes) {
    std::shared_ptr<spx::PhysxCollisionShape> shape;
    sp::Pose local;
    switch (s.type) {
      case ShapeType::kCapsule: {
        // PhysX's capsule lies along its local x: turn +x onto the segment
        const Vec3 d = s.p2 - s.p1;
        const Quat q = d.norm() > 0 ? Quat::FromTwoVectors(Vec3::UnitX(), d.normalized()) : Quat::Identity();
        shape = std::make_shared<spx::PhysxCollisionShapeCapsule>(float(s.radius), float(0.5 * d.norm()), mat);
        local = sp::Pose(spv(0.5 * (s.p1 + s.p2)), spq(q));
        break;
      }
      case ShapeType::kBox:
        shape = std::make_shared<spx::PhysxCollisionShapeBox>(spv(0.5 * s.size), mat);
        local = sp::Pose(spv(s.center));
        break;
      case ShapeType::kSphere:
        shape = std::make_shared<spx::PhysxCollisionShapeSphere>(float(s.radius), mat);
        local = sp::Pose(spv(s.center));
        break;
    }
    shape->setLocalPose(local);
    shape->setCollisionGroups(character_groups(id));
    shape->setContactOffset(float(s_.contact_offset));
    shape->setRestOffset(float(s_.rest_offset));
    comp.attachCollision(shape);
  }
  comp.setAutoComputeMass(false);
  comp.setMass(float(b.mass));
  comp.setInertia(spv(b.inertia));
  comp.setCMassLocalPose(sp::Pose());
}

// The joint frame (columns x, y, z, the same in both bodies in the identity pose). D6's twist is about x,
// its swings about y and z, and its angles are q = swing * twist with the twist in the child.
Quat PhysxEngineBase::joint_frame(const CharacterModel& m, const Joint& j) {
  Vec3 x, y;
  switch (j.type) {
    case JointType::kHinge:
      x = j.axis.normalized();
      y = x.unitOrthogonal();
      break;
    case JointType::kUniversal: {
      // docs/controller.md, Q1: q_rel = Q(beta, b) Q(alpha, a) with b fixed in the parent: the swing about y = b,
      // then the twist about x = a (without the quirk, the other way round)
      const bool rev = m.quirks.universal_axes_reversed;
      x = (rev ? j.axis_a : j.axis_b).normalized();
      y = (rev ? j.axis_b : j.axis_a);
      y = (y - y.dot(x) * x).normalized();
      break;
    }
    case JointType::kBall:
      // twist about the child's twist axis, swings about swing1 (y) and twist x swing1 (z = -swing2)
      x = j.twist.normalized();
      y = j.swing1;
      y = (y - y.dot(x) * x).normalized();
      break;
  }
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = x.cross(y);
  return Quat(r).normalized();
}

// the original's Euler-motor stops as torque pairs (ball_stops = "torques", and the shoulders)
void PhysxEngineBase::apply_torque_stops(PxCharacter& c, double dt) {
  for (const SoftBallStops& st : c.torque_stops) {
    const Joint& j = c.model.joints[size_t(st.joint)];
    const px::PxRigidBody* p = c.bodies[size_t(j.parent)].actor;
    const px::PxRigidBody* ch = c.bodies[size_t(j.child)].actor;
    const px::PxQuat qp = p->getGlobalPose().q, qc = ch->getGlobalPose().q;
    const Vec3 w_rel = v3(ch->getAngularVelocity() - p->getAngularVelocity());
    Vec3 tau;
    if (soft_ball_stop_torque(c.model, st, Quat(qp.w, qp.x, qp.y, qp.z), Quat(qc.w, qc.x, qc.y, qc.z), w_rel, dt,
                              /*nearest_branch=*/true, /*gradient=*/true, &tau)) {
      add_torque(c, j.child, pxv(tau));
      add_torque(c, j.parent, -pxv(tau));
    }
  }
}

}  // namespace physx_adapter

EngineDescription describe_physx_engine(bool articulation) {
  using namespace physx_adapter;
  EngineDescription d;
  d.name = engine_name(articulation);
  d.library = physx_library();
  d.solver = solver_text(articulation);
  d.options = physx_options(articulation).specs();
  d.profile_entry_points = {"physx::NpScene::simulate", "physx::NpScene::fetchResults"};
  d.create = [articulation](const OptionMap& o) -> std::unique_ptr<Engine> {
    return articulation ? make_physx_articulation_engine(o) : make_physx_rigid_engine(o);
  };
  return d;
}

}  // namespace locotest
