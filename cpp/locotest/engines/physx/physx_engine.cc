#include "locotest/engines/physx/physx_engine.h"

#include <sapien/entity.h>
#include <sapien/physx/articulation.h>
#include <sapien/physx/articulation_link_component.h>
#include <sapien/physx/collision_shape.h>
#include <sapien/physx/joint_component.h>
#include <sapien/physx/material.h>
#include <sapien/physx/physx_default.h>
#include <sapien/physx/physx_system.h>
#include <sapien/physx/rigid_component.h>
#include <sapien/scene.h>

#include <pthread.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <string>
#include <unordered_map>

#include "locotest/core/joint_coordinates.h"
#include "locotest/core/soft_stops.h"

namespace locotest {
namespace {

namespace px = ::physx;
namespace sp = ::sapien;
namespace spx = ::sapien::physx;

// ---- settings -----------------------------------------------------------------------------------------
// every figure is a default an option can change; docs/engines.md (## physx) is generated from this table
struct PhysxSettings {
  double gravity;
  std::string solver;
  long position_iterations, velocity_iterations;
  bool enhanced_determinism, friction_every_iteration, pcm, gyroscopic;
  double contact_offset, rest_offset, bounce_threshold, friction, restitution;
  double max_depenetration_velocity, max_angular_velocity;
  std::string swing_limit, ball_stops, broad_phase;
  long cpu_workers;
};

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

const OptionTable<PhysxSettings>& physx_options(bool articulation) {
  static const OptionTable<PhysxSettings> maximal = physx_option_table(false);
  static const OptionTable<PhysxSettings> reduced = physx_option_table(true);
  return articulation ? reduced : maximal;
}

const char* engine_name(bool articulation) { return articulation ? "physx-articulation" : "physx"; }
const char* solver_text(bool articulation) {
  return articulation ? "reduced-coordinate articulation, TGS or PGS (option solver)"
                      : "rigid dynamics, D6 joints, TGS or PGS (option solver)";
}

std::string physx_library() {
  std::string v = "PhysX " + std::to_string(PX_PHYSICS_VERSION_MAJOR) + "." + std::to_string(PX_PHYSICS_VERSION_MINOR) +
                  "." + std::to_string(PX_PHYSICS_VERSION_BUGFIX);
#ifdef LOCOTEST_SAPIEN_VERSION
  v += std::string(" (sapien ") + LOCOTEST_SAPIEN_VERSION + ")";
#endif
  return v;
}


// SAPIEN's scene configuration is process-wide (PhysxDefault), and PhysX's factory is one per process: a world
// is built, changed and released under this lock; worlds step in parallel without it
std::mutex& build_mutex() {
  static std::mutex m;
  return m;
}

// Every PhysX 5.3 scene takes one of the process's thread-local keys (PxTlsAlloc, a pthread key; glibc has
// 1024 in all) and gives it back when released. When none is left PhysX does not notice: the scene keeps key 0
// and deletes it when released, which is another library's key (Python's own thread-state key: the next
// time the interpreter looked up a thread it ended the process, "Couldn't create autoTSSkey mapping", after
// 2,000 PhysX worlds). So a world is refused while fewer keys are free than making one takes (SAPIEN's scene
// and ours, for a moment both), with the count of PhysX worlds alive. Called under build_mutex().
std::atomic<int> g_live_worlds{0};

void check_thread_keys(const char* engine) {
  constexpr int kNeeded = 2, kSpare = 4;  // the two scenes of a build, and a few for other libraries
  pthread_key_t keys[kNeeded + kSpare];
  int made = 0;
  while (made < kNeeded + kSpare && pthread_key_create(&keys[made], nullptr) == 0) ++made;
  for (int i = 0; i < made; ++i) pthread_key_delete(keys[i]);
  if (made < kNeeded + kSpare)
    throw std::runtime_error(
        std::string(engine) + ": no thread-local key is left for another PhysX world (" +
        std::to_string(g_live_worlds.load()) + " PhysX worlds are alive; PhysX 5.3 holds one of the process's "
        "1024 pthread keys per scene). Release some worlds first, or put the characters into one engine world "
        "(World(..., shared_world=True)), which is one scene for all of them");
}

px::PxVec3 pxv(const Vec3& v) { return px::PxVec3(float(v.x()), float(v.y()), float(v.z())); }
Vec3 v3(const px::PxVec3& v) { return Vec3(v.x, v.y, v.z); }
sp::Vec3 spv(const Vec3& v) { return sp::Vec3(float(v.x()), float(v.y()), float(v.z())); }
sp::Quat spq(const Quat& q) { return sp::Quat(float(q.w()), float(q.x()), float(q.y()), float(q.z())); }
px::PxQuat pxq(const Quat& q) { return px::PxQuat(float(q.x()), float(q.y()), float(q.z()), float(q.w())); }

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

// Pairs of touching shapes live in pools of slabs (PxSceneDesc::contactPairSlabSize, PhysX's default 256 pairs a
// slab); a world of one character holds a few dozen pairs, and PhysX preallocates a whole slab of its pair
// records (about 0.4 MB) with the first pair. Slabs of this many pairs keep a small world small; a crowd in one
// world adds slabs as its pairs grow, as it did before. The slab size is memory only: it leaves every bit alone.
constexpr px::PxU32 kContactPairSlab = 32;

// SAPIEN's CPU system, whose scene is made again with SAPIEN's own settings, read back from the scene it made
// (SAPIEN's scene description sets no slab size), and the slab size above.
class SlimPhysxSystem final : public spx::PhysxSystemCpu {
 public:
  explicit SlimPhysxSystem(px::PxBroadPhaseType::Enum broad_phase) {
    px::PxScene* old = mPxScene;
    px::PxSceneDesc d(old->getPhysics().getTolerancesScale());
    d.gravity = old->getGravity();
    d.simulationEventCallback = old->getSimulationEventCallback();
    d.contactModifyCallback = old->getContactModifyCallback();
    d.ccdContactModifyCallback = old->getCCDContactModifyCallback();
    d.filterShaderData = old->getFilterShaderData();
    d.filterShaderDataSize = old->getFilterShaderDataSize();
    d.filterShader = old->getFilterShader();
    d.filterCallback = old->getFilterCallback();
    d.kineKineFilteringMode = old->getKinematicKinematicFilteringMode();
    d.staticKineFilteringMode = old->getStaticKinematicFilteringMode();
    d.broadPhaseType = broad_phase;
    d.limits = old->getLimits();
    d.frictionType = old->getFrictionType();
    d.solverType = old->getSolverType();
    d.bounceThresholdVelocity = old->getBounceThresholdVelocity();
    d.frictionOffsetThreshold = old->getFrictionOffsetThreshold();
    d.frictionCorrelationDistance = old->getFrictionCorrelationDistance();
    d.flags = old->getFlags();
    d.cpuDispatcher = old->getCpuDispatcher();
    d.cudaContextManager = old->getCudaContextManager();
    d.userData = old->userData;
    d.solverBatchSize = old->getSolverBatchSize();
    d.solverArticulationBatchSize = old->getSolverArticulationBatchSize();
    d.maxBiasCoefficient = old->getMaxBiasCoefficient();
    d.contactReportStreamBufferSize = old->getContactReportStreamBufferSize();
    d.ccdMaxPasses = old->getCCDMaxPasses();
    d.ccdThreshold = old->getCCDThreshold();
    d.ccdMaxSeparation = old->getCCDMaxSeparation();
    d.wakeCounterResetValue = old->getWakeCounterResetValue();
    d.gpuDynamicsConfig = old->getGpuDynamicsConfig();
    d.staticStructure = old->getStaticStructure();
    d.dynamicStructure = old->getDynamicStructure();
    d.dynamicTreeRebuildRateHint = old->getDynamicTreeRebuildRateHint();
    // the adapter asks no scene queries (raycasts, overlaps): their trees are not rebuilt after every step,
    // which grew a build stack on the heap each time (measured with gdb on PxArray::growAndPushBack)
    d.sceneQueryUpdateMode = px::PxSceneQueryUpdateMode::eBUILD_DISABLED_COMMIT_DISABLED;
    d.contactPairSlabSize = kContactPairSlab;
    if (old->getNbActors(px::PxActorTypeFlag::eRIGID_STATIC | px::PxActorTypeFlag::eRIGID_DYNAMIC) != 0 ||
        old->getNbArticulations() != 0 || old->getNbConstraints() != 0)
      throw std::logic_error("physx: SAPIEN's new scene is not empty");
    px::PxScene* made = old->getPhysics().createScene(d);
    if (!made) throw std::runtime_error("physx: PhysX could not create a scene");
    old->release();
    mPxScene = made;
  }
};

// the contacts of a step, gathered from PhysX's contact reports into lists reserved beforehand
class ContactSink final : public px::PxSimulationEventCallback {
 public:
  struct Owner {
    int character, body;
  };
  std::unordered_map<const px::PxActor*, Owner> owners;
  std::vector<std::vector<Contact>*> lists;  // per character
  double inv_dt = 0;

  ContactSink() { points_.resize(256); }

  void onContact(const px::PxContactPairHeader& header, const px::PxContactPair* pairs, px::PxU32 n) override {
    const Owner* side[2] = {find(header.actors[0]), find(header.actors[1])};
    if (!side[0] && !side[1]) return;
    // two characters of a shared world: PhysX resolves the contact; it is not reported (the contacts that the
    // controllers and the fall test read are the ground's and the terrain's, as on the other engines)
    if (side[0] && side[1]) return;
    for (px::PxU32 i = 0; i < n; ++i) {
      const px::PxContactPair& cp = pairs[i];
      if (cp.events & px::PxPairFlag::eNOTIFY_TOUCH_LOST) continue;
      const px::PxU32 k = cp.extractContacts(points_.data(), px::PxU32(points_.size()));
      for (px::PxU32 j = 0; j < k; ++j) {
        const px::PxContactPairPoint& p = points_[j];
        // a speculative point that pushed nothing is not a touch (ODE reports overlaps only)
        if (p.separation > 0 && p.impulse.isZero()) continue;
        // the impulse acts on the first shape's actor along the normal, which points the way it is pushed
        for (int s = 0; s < 2; ++s) {
          if (!side[s]) continue;
          const double sign = s == 0 ? 1.0 : -1.0;
          lists[size_t(side[s]->character)]->push_back(
              {side[s]->body, v3(p.position), v3(p.impulse) * (sign * inv_dt)});
        }
      }
    }
  }
  void onConstraintBreak(px::PxConstraintInfo*, px::PxU32) override {}
  void onWake(px::PxActor**, px::PxU32) override {}
  void onSleep(px::PxActor**, px::PxU32) override {}
  void onTrigger(px::PxTriggerPair*, px::PxU32) override {}
  void onAdvance(const px::PxRigidBody* const*, const px::PxTransform*, const px::PxU32) override {}

 private:
  const Owner* find(const px::PxActor* a) const {
    auto it = owners.find(a);
    return it == owners.end() ? nullptr : &it->second;
  }
  std::vector<px::PxContactPairPoint> points_;
};

// one body as PhysX holds it: its SAPIEN component (which owns the PhysX actor) and the actor itself
struct PxBody {
  std::shared_ptr<sp::Entity> entity;
  std::shared_ptr<spx::PhysxRigidBodyComponent> component;
  px::PxRigidBody* actor = nullptr;
};

struct PxCharacter {
  CharacterModel model;
  std::vector<PxBody> bodies;
  std::vector<std::shared_ptr<spx::PhysxDriveComponent>> drives;  // maximal: one D6 joint per joint
  std::vector<px::PxD6Joint*> d6;
  std::vector<SoftBallStops> torque_stops;  // ball joints whose stops are torques
  std::shared_ptr<spx::PhysxArticulation> articulation;       // physx-articulation
  std::vector<px::PxArticulationJointReducedCoordinate*> arts;  // per joint, its child link's inbound joint
  std::vector<Quat> frames;                                     // per joint, the joint frame (both bodies)
  std::vector<int> joint_dof;
  int root = 0;
  bool root_fixed = false;
  std::vector<Contact> contacts;
};

// ---- the engine -----------------------------------------------------------------------------------------
class PhysxEngine final : public Engine {
 public:
  PhysxEngine(const OptionMap& o, bool articulation) : articulation_(articulation) {
    s_ = physx_options(articulation).parse(engine_name(articulation), o);
    if (articulation_) s_.ball_stops = "torques";
    info_.name = engine_name(articulation);
    info_.library = physx_library();
    info_.solver = std::string(articulation ? "articulation, " : "rigid dynamics, D6 joints, ") +
                   (s_.solver == "tgs" ? "TGS" : "PGS");
    info_.precision = "single";

    std::lock_guard<std::mutex> lock(build_mutex());
    check_thread_keys(engine_name(articulation));
    spx::PhysxSceneConfig cfg;
    cfg.gravity = sp::Vec3(0.f, float(s_.gravity), 0.f);
    cfg.bounceThreshold = float(s_.bounce_threshold);
    cfg.enablePCM = s_.pcm;
    cfg.enableTGS = s_.solver == "tgs";
    cfg.enableCCD = false;
    cfg.enableEnhancedDeterminism = s_.enhanced_determinism;
    cfg.enableFrictionEveryIteration = s_.friction_every_iteration;
    cfg.cpuWorkers = uint32_t(s_.cpu_workers);
    spx::PhysxDefault::setSceneConfig(cfg);
    system_ = std::make_shared<SlimPhysxSystem>(s_.broad_phase == "sap"    ? px::PxBroadPhaseType::eSAP
                                                : s_.broad_phase == "abp" ? px::PxBroadPhaseType::eABP
                                                                          : px::PxBroadPhaseType::ePABP);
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

  ~PhysxEngine() override {
    std::lock_guard<std::mutex> lock(build_mutex());
    if (pxscene_) pxscene_->setSimulationEventCallback(nullptr);
    chars_.clear();
    if (scene_) scene_->clear();
    scene_.reset();
    system_.reset();
  }

  const EngineInfo& info() const override { return info_; }
  OptionMap options() const override { return physx_options(articulation_).values(s_); }

  // kept until the first character, which builds it beside the ground (build_terrain)
  void set_terrain(const Terrain& t) override {
    if (!chars_.empty()) throw std::logic_error(std::string(info_.name) + ": set_terrain after the first character");
    terrain_ = t;
  }

  int add_character(const CharacterModel& m, const std::vector<BodyState>& pose) override {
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
    if (articulation_)
      build_articulation(id, c);
    else
      build_bodies(id, c);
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

  void fix_root(int ch, bool fixed) override {
    PxCharacter& c = at(ch);
    if (fixed == c.root_fixed) return;
    if (articulation_) {
      // the base flag is set with the articulation out of its scene; its state is put back afterwards
      std::vector<BodyState> keep(c.bodies.size());
      read_bodies(ch, keep.data());
      auto* a = c.articulation->getPxArticulation();
      pxscene_->removeArticulation(*a);
      a->setArticulationFlag(px::PxArticulationFlag::eFIX_BASE, fixed);
      pxscene_->addArticulation(*a);
      c.root_fixed = fixed;
      if (fixed) keep[size_t(c.root)].velocity = keep[size_t(c.root)].angular_velocity = Vec3::Zero();
      set_bodies(ch, keep.data());
      return;
    }
    auto* r = static_cast<px::PxRigidDynamic*>(c.bodies[size_t(c.root)].actor);
    if (fixed) {
      r->setLinearVelocity(px::PxVec3(0.f));
      r->setAngularVelocity(px::PxVec3(0.f));
    }
    // a kinematic root holds exactly where it is; the joints pull the rest of the body against it
    r->setRigidBodyFlag(px::PxRigidBodyFlag::eKINEMATIC, fixed);
    c.root_fixed = fixed;
  }

  void set_bodies(int ch, const BodyState* in) override {
    PxCharacter& c = at(ch);
    for (size_t i = 0; i < c.bodies.size(); ++i) {
      const BodyState& s = in[i];
      if (!s.position.allFinite() || !s.orientation.coeffs().allFinite() || !s.velocity.allFinite() ||
          !s.angular_velocity.allFinite() || s.orientation.norm() < 1e-12)
        throw std::invalid_argument("body state " + std::to_string(i) + " is not finite (or has a zero quaternion)");
    }
    if (articulation_) {
      set_articulation_state(c, in);
      return;
    }
    for (size_t i = 0; i < c.bodies.size(); ++i) {
      auto* a = static_cast<px::PxRigidDynamic*>(c.bodies[i].actor);
      const BodyState& s = in[i];
      const px::PxTransform t(pxv(s.position), pxq(s.orientation.normalized()));
      if (c.root_fixed && int(i) == c.root) {
        a->setGlobalPose(t);
        a->setKinematicTarget(t);
        continue;
      }
      a->setGlobalPose(t);
      a->setLinearVelocity(pxv(s.velocity));
      a->setAngularVelocity(pxv(s.angular_velocity));
    }
  }

  void read_bodies(int ch, BodyState* out) const override {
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

  bool read_mass_properties(int ch, double* mass, Vec3* inertia) const override {
    const PxCharacter& c = at(ch);
    for (size_t i = 0; i < c.bodies.size(); ++i) {
      mass[i] = c.bodies[i].actor->getMass();
      inertia[i] = v3(c.bodies[i].actor->getMassSpaceInertiaTensor());
    }
    return true;
  }

  int degrees_of_freedom(int ch) const override {
    const PxCharacter& c = at(ch);
    int n = c.root_fixed ? 0 : 6;
    for (int d : c.joint_dof) n += d;
    return n;
  }

  void add_joint_torques(int ch, const Vec3* tau) override {
    PxCharacter& c = at(ch);
    for (size_t j = 0; j < c.model.joints.size(); ++j) {
      const Joint& jt = c.model.joints[j];
      const px::PxVec3 t = pxv(tau[j]);
      add_torque(c, jt.parent, t);
      add_torque(c, jt.child, -t);
    }
  }

  void add_body_wrench(int ch, int body, const Vec3& f, const Vec3& t) override {
    PxCharacter& c = at(ch);
    if (body < 0 || size_t(body) >= c.bodies.size()) throw std::out_of_range("body index out of range");
    if (c.root_fixed && body == c.root && !articulation_) return;  // kinematic: it takes no forces
    c.bodies[size_t(body)].actor->addForce(pxv(f), px::PxForceMode::eFORCE, false);
    add_torque(c, body, pxv(t));
  }

  void step(double dt) override {
    if (!(dt > 0) || !std::isfinite(dt)) throw std::invalid_argument("dt must be a positive finite number");
    if (!unusable_.empty()) throw std::runtime_error("the physx engine is unusable after an earlier failure: " + unusable_);
    if (dt != tuned_dt_) {
      tuned_dt_ = dt;
      for (auto& c : chars_) set_limits(*c, dt);
    }
    for (auto& c : chars_) apply_torque_stops(*c, dt);
    for (auto& c : chars_) c->contacts.clear();
    sink_.inv_dt = 1.0 / dt;
    std::vector<Scratch>& scratch = thread_scratch();
    pxscene_->simulate(float(dt), nullptr, scratch.data(), px::PxU32(scratch.size() * sizeof(Scratch)));
    pxscene_->fetchResults(true);
    for (auto& c : chars_)
      for (const PxBody& b : c->bodies) {
        const px::PxTransform t = b.actor->getGlobalPose();
        if (!t.isFinite() || !b.actor->getLinearVelocity().isFinite() || !b.actor->getAngularVelocity().isFinite()) {
          unusable_ = "PhysX state is not finite";
          throw SimulationDiverged(unusable_);
        }
      }
  }

  const std::vector<Contact>& contacts(int ch) const override { return at(ch).contacts; }

 private:
  // 16 KiB blocks, 16-byte aligned, as PhysX asks of its scratch memory
  struct alignas(16) Scratch {
    unsigned char bytes[16];
  };
  static constexpr size_t kScratchBytes = 16 * 16384;
  // PhysX's solver takes its temporary memory from here before it asks the heap. simulate() and fetchResults()
  // both run inside step(), on the thread that steps the world, so the worlds a thread steps share one block:
  // its first step makes it, and it is held per thread, not per world
  static std::vector<Scratch>& thread_scratch() {
    thread_local std::vector<Scratch> block(kScratchBytes / sizeof(Scratch), Scratch{});
    return block;
  }

  PxCharacter& at(int c) { return *character_record(chars_, c); }
  const PxCharacter& at(int c) const { return *character_record(chars_, c); }

  void add_torque(PxCharacter& c, int body, const px::PxVec3& t) {
    if (c.root_fixed && body == c.root && !articulation_) return;  // kinematic: it takes no forces
    c.bodies[size_t(body)].actor->addTorque(t, px::PxForceMode::eFORCE, false);
  }

  static void combine_min(spx::PhysxMaterial& m) {
    m.getPxMaterial()->setFrictionCombineMode(px::PxCombineMode::eMIN);
    m.getPxMaterial()->setRestitutionCombineMode(px::PxCombineMode::eMIN);
  }

  void set_ground(const Ground& g) {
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
  void build_terrain() {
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

  std::shared_ptr<spx::PhysxMaterial> body_material(const Body& b) {
    const float mu = float(s_.friction >= 0 ? s_.friction : b.friction);
    const float e = float(s_.restitution >= 0 ? s_.restitution : b.restitution);
    auto m = std::make_shared<spx::PhysxMaterial>(mu, mu, e);
    combine_min(*m);
    return m;
  }

  // the body's shapes, then its mass and principal moments (SAPIEN recomputes the mass when a shape is added)
  void dress_body(int id, const Body& b, spx::PhysxRigidBodyComponent& comp) {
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

  void tune_actor(px::PxRigidBody& a) const {
    a.setLinearDamping(0.f);
    a.setAngularDamping(0.f);
    a.setMaxAngularVelocity(float(s_.max_angular_velocity));
    a.setMaxDepenetrationVelocity(float(s_.max_depenetration_velocity));
    a.setRigidBodyFlag(px::PxRigidBodyFlag::eENABLE_GYROSCOPIC_FORCES, s_.gyroscopic);
  }

  // ---- maximal coordinates: one rigid dynamic per body, one D6 joint per joint ---------------------------
  void build_bodies(int id, PxCharacter& c) {
    const CharacterModel& m = c.model;
    for (const Body& b : m.bodies) {
      auto comp = std::make_shared<spx::PhysxRigidDynamicComponent>();
      dress_body(id, b, *comp);
      auto e = std::make_shared<sp::Entity>();
      e->addComponent(comp);
      e->setPose(sp::Pose(spv(b.position)));  // identity pose: every joint's zero angles are defined here
      c.bodies.push_back({e, comp, comp->getPxActor()});
    }
    for (size_t ji = 0; ji < m.joints.size(); ++ji) {
      const Joint& j = m.joints[ji];
      auto child = std::static_pointer_cast<spx::PhysxRigidDynamicComponent>(c.bodies[size_t(j.child)].component);
      auto drive = spx::PhysxDriveComponent::Create(child);
      drive->setParent(c.bodies[size_t(j.parent)].component);
      const Quat frame = joint_frame(m, j);
      drive->setParentAnchorPose(sp::Pose(spv(j.anchor_parent), spq(frame)));
      drive->setChildAnchorPose(sp::Pose(spv(j.anchor_child), spq(frame)));
      c.bodies[size_t(j.child)].entity->addComponent(drive);
      auto* d6 = static_cast<px::PxD6Joint*>(drive->getPxJoint());
      c.drives.push_back(drive);
      c.d6.push_back(d6);
      for (auto ax : {px::PxD6Axis::eX, px::PxD6Axis::eY, px::PxD6Axis::eZ}) d6->setMotion(ax, px::PxD6Motion::eLOCKED);
      c.joint_dof.push_back(j.type == JointType::kHinge ? 1 : j.type == JointType::kUniversal ? 2 : 3);
    }
    for (PxBody& b : c.bodies) scene_->addEntity(b.entity);
    for (size_t ji = 0; ji < m.joints.size(); ++ji) {
      px::PxRigidActor *a0 = nullptr, *a1 = nullptr;
      c.d6[ji]->getActors(a0, a1);
      // the D6 angles are those of actor 1's frame relative to actor 0's: the child's relative to the parent's
      if (a0 != c.bodies[size_t(m.joints[ji].parent)].actor || a1 != c.bodies[size_t(m.joints[ji].child)].actor)
        throw std::logic_error("physx: SAPIEN's drive joint does not have the parent as actor 0");
    }
    for (PxBody& b : c.bodies) {
      auto* a = static_cast<px::PxRigidDynamic*>(b.actor);
      tune_actor(*a);
      a->setSolverIterationCounts(px::PxU32(s_.position_iterations), px::PxU32(s_.velocity_iterations));
      a->setSleepThreshold(0.f);  // never asleep: a resting body must still answer the controller
      a->setStabilizationThreshold(0.f);
      a->wakeUp();
    }
  }

  // The joint frame (columns x, y, z, the same in both bodies in the identity pose). D6's twist is about x,
  // its swings about y and z, and its angles are q = swing * twist with the twist in the child.
  static Quat joint_frame(const CharacterModel& m, const Joint& j) {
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

  // the stops of every joint; the ball joints' soft stops are a spring k = ERP / (dt CFM), c = (1 - ERP) / CFM
  void set_limits(PxCharacter& c, double dt) {
    if (articulation_) return;  // hard stops, set when built; the ball joints' stops are torques
    const CharacterModel& m = c.model;
    constexpr double kReach = M_PI - 1e-3;  // PhysX's swing and twist limits lie inside (-pi, pi)
    auto free_range = [](Range r) { return r.lo > r.hi || (r.lo <= -M_PI && r.hi >= M_PI); };
    auto clamp = [&](Range r) { return Range{std::max(r.lo, -kReach), std::min(r.hi, kReach)}; };
    for (size_t ji = 0; ji < m.joints.size(); ++ji) {
      const Joint& j = m.joints[ji];
      px::PxD6Joint* d = c.d6[ji];
      switch (j.type) {
        case JointType::kHinge: {
          d->setMotion(px::PxD6Axis::eSWING1, px::PxD6Motion::eLOCKED);
          d->setMotion(px::PxD6Axis::eSWING2, px::PxD6Motion::eLOCKED);
          if (free_range(j.limit)) {
            d->setMotion(px::PxD6Axis::eTWIST, px::PxD6Motion::eFREE);
          } else {
            const Range r = clamp(j.limit);
            d->setMotion(px::PxD6Axis::eTWIST, px::PxD6Motion::eLIMITED);
            d->setTwistLimit(px::PxJointAngularLimitPair(float(r.lo), float(r.hi)));
          }
          break;
        }
        case JointType::kUniversal: {
          const bool rev = m.quirks.universal_axes_reversed;
          const Range rx = rev ? j.limit_a : j.limit_b, ry = rev ? j.limit_b : j.limit_a;
          d->setMotion(px::PxD6Axis::eSWING2, px::PxD6Motion::eLOCKED);
          if (free_range(rx)) {
            d->setMotion(px::PxD6Axis::eTWIST, px::PxD6Motion::eFREE);
          } else {
            const Range r = clamp(rx);
            d->setMotion(px::PxD6Axis::eTWIST, px::PxD6Motion::eLIMITED);
            d->setTwistLimit(px::PxJointAngularLimitPair(float(r.lo), float(r.hi)));
          }
          if (free_range(ry)) {
            d->setMotion(px::PxD6Axis::eSWING1, px::PxD6Motion::eFREE);
          } else {
            const Range r = clamp(ry);
            d->setMotion(px::PxD6Axis::eSWING1, px::PxD6Motion::eLIMITED);
            d->setPyramidSwingLimit(px::PxJointLimitPyramid(float(r.lo), float(r.hi), -1.f, 1.f));
          }
          break;
        }
        case JointType::kBall: {
          if (!d6_ball_stops(m, int(ji))) {
            for (auto ax : {px::PxD6Axis::eTWIST, px::PxD6Axis::eSWING1, px::PxD6Axis::eSWING2})
              d->setMotion(ax, px::PxD6Motion::eFREE);
            break;
          }
          const Eigen::Matrix<double, 3, 2> L = joint_coordinate_limits(m, int(ji));
          // coordinate 0 about swing1 = y, 1 about swing2 = -z, 2 about the twist = x
          const Range twist{L(2, 0), L(2, 1)}, sy{L(0, 0), L(0, 1)}, sz{-L(1, 1), -L(1, 0)};
          const px::PxSpring spring(float(j.limit_erp / (dt * j.limit_cfm)), float((1 - j.limit_erp) / j.limit_cfm));
          if (free_range(twist)) {
            d->setMotion(px::PxD6Axis::eTWIST, px::PxD6Motion::eFREE);
          } else {
            const Range r = clamp(twist);
            d->setMotion(px::PxD6Axis::eTWIST, px::PxD6Motion::eLIMITED);
            d->setTwistLimit(px::PxJointAngularLimitPair(float(r.lo), float(r.hi), spring));
          }
          const bool fy = free_range(sy), fz = free_range(sz);
          if (fy && fz) {
            d->setMotion(px::PxD6Axis::eSWING1, px::PxD6Motion::eFREE);
            d->setMotion(px::PxD6Axis::eSWING2, px::PxD6Motion::eFREE);
            break;
          }
          const Range ry = fy ? Range{-kReach, kReach} : clamp(sy), rz = fz ? Range{-kReach, kReach} : clamp(sz);
          d->setMotion(px::PxD6Axis::eSWING1, px::PxD6Motion::eLIMITED);
          d->setMotion(px::PxD6Axis::eSWING2, px::PxD6Motion::eLIMITED);
          if (s_.swing_limit == "pyramid") {
            d->setPyramidSwingLimit(
                px::PxJointLimitPyramid(float(ry.lo), float(ry.hi), float(rz.lo), float(rz.hi), spring));
          } else {
            // an elliptical cone about x: symmetric, so each axis keeps the larger of its two bounds
            const double cy = std::max(-ry.lo, ry.hi), cz = std::max(-rz.lo, rz.hi);
            d->setSwingLimit(px::PxJointLimitCone(float(cy), float(cz), spring));
          }
          break;
        }
      }
    }
  }

  // whether a ball joint's stops are D6 limits: asked for, and expressible. PhysX's pyramid limits both swings
  // or one with the other locked; one swing limited and the other free (the shoulders) it does not support,
  // and the cone would make the one-sided stop symmetric: such a joint keeps the Euler-motor stops as torques
  // ---- reduced coordinates: one articulation per character ------------------------------------------------
  // Links in breadth-first order from the root; each inbound joint's frame is joint_frame() in both bodies.
  // PhysX's joint pose is J = exp(twist x + swing1 y + swing2 z) in the joint frame: a hinge is a revolute
  // joint about x, a ball joint a spherical one with its three axes free (its stops are torques), and a
  // universal joint a spherical one with swing2 locked, exp(alpha a + beta b), which is not the original's
  // Q(beta, b) Q(alpha, a) (PhysX articulations have no universal joint; they agree to first order).
  void build_articulation(int id, PxCharacter& c) {
    const CharacterModel& m = c.model;
    std::vector<std::shared_ptr<spx::PhysxArticulationLinkComponent>> links(m.bodies.size());
    c.bodies.resize(m.bodies.size());
    c.arts.assign(m.joints.size(), nullptr);
    c.frames.assign(m.joints.size(), Quat::Identity());
    c.joint_dof.assign(m.joints.size(), 0);
    auto make_link = [&](int b, std::shared_ptr<spx::PhysxArticulationLinkComponent> parent) {
      auto link = spx::PhysxArticulationLinkComponent::Create(parent);
      dress_body(id, m.bodies[size_t(b)], *link);
      auto e = std::make_shared<sp::Entity>();
      e->addComponent(link);
      e->setPose(sp::Pose(spv(m.bodies[size_t(b)].position)));
      links[size_t(b)] = link;
      c.bodies[size_t(b)] = {e, link, link->getPxActor()};
    };
    make_link(m.root, nullptr);
    c.articulation = links[size_t(m.root)]->getArticulation();
    for (int ji : m.breadth_first_joints()) {
      const Joint& j = m.joints[size_t(ji)];
      make_link(j.child, links[size_t(j.parent)]);
      auto joint = links[size_t(j.child)]->getJoint();
      const bool revolute = j.type == JointType::kHinge;
      // SAPIEN's own joint type setter has no spherical joint: the raw joint gets its type below
      if (revolute) joint->setType(px::PxArticulationJointType::eREVOLUTE);
      const Quat frame = joint_frame(m, j);
      joint->setAnchorPoseInParent(sp::Pose(spv(j.anchor_parent), spq(frame)));
      joint->setAnchorPoseInChild(sp::Pose(spv(j.anchor_child), spq(frame)));
      c.frames[size_t(ji)] = frame;
      px::PxArticulationJointReducedCoordinate* pj = links[size_t(j.child)]->getPxActor()->getInboundJoint();
      c.arts[size_t(ji)] = pj;
      pj->setJointType(revolute ? px::PxArticulationJointType::eREVOLUTE : px::PxArticulationJointType::eSPHERICAL);
      auto motion = [&](px::PxArticulationAxis::Enum ax, Range r, bool free_axis) {
        if (free_axis || r.lo > r.hi || (r.lo <= -M_PI && r.hi >= M_PI)) {
          pj->setMotion(ax, px::PxArticulationMotion::eFREE);
        } else {
          pj->setMotion(ax, px::PxArticulationMotion::eLIMITED);
          pj->setLimitParams(ax, px::PxArticulationLimit(float(std::max(r.lo, -M_PI + 1e-3)),
                                                         float(std::min(r.hi, M_PI - 1e-3))));
        }
      };
      for (auto ax : {px::PxArticulationAxis::eTWIST, px::PxArticulationAxis::eSWING1, px::PxArticulationAxis::eSWING2})
        pj->setMotion(ax, px::PxArticulationMotion::eLOCKED);
      switch (j.type) {
        case JointType::kHinge:
          motion(px::PxArticulationAxis::eTWIST, j.limit, false);
          c.joint_dof[size_t(ji)] = 1;
          break;
        case JointType::kUniversal: {
          const bool rev = m.quirks.universal_axes_reversed;
          motion(px::PxArticulationAxis::eTWIST, rev ? j.limit_a : j.limit_b, false);
          motion(px::PxArticulationAxis::eSWING1, rev ? j.limit_b : j.limit_a, false);
          c.joint_dof[size_t(ji)] = 2;
          break;
        }
        case JointType::kBall:
          for (auto ax : {px::PxArticulationAxis::eTWIST, px::PxArticulationAxis::eSWING1, px::PxArticulationAxis::eSWING2})
            motion(ax, {}, true);
          c.joint_dof[size_t(ji)] = 3;
          break;
      }
      pj->setMaxJointVelocity(float(s_.max_angular_velocity));
      pj->setFrictionCoefficient(0.f);
    }
    for (PxBody& b : c.bodies) scene_->addEntity(b.entity);
    for (PxBody& b : c.bodies) {
      b.actor->setLinearDamping(0.f);
      b.actor->setAngularDamping(0.f);
      b.actor->setMaxDepenetrationVelocity(float(s_.max_depenetration_velocity));
    }
    auto* a = c.articulation->getPxArticulation();
    a->setSolverIterationCounts(px::PxU32(s_.position_iterations), px::PxU32(s_.velocity_iterations));
    a->setSleepThreshold(0.f);
    a->setStabilizationThreshold(0.f);
    a->setMaxCOMAngularVelocity(float(s_.max_angular_velocity));
    a->wakeUp();
  }

  // the root's pose and velocities, then each joint's position (the rotation vector of its joint pose J) and
  // velocity (the relative angular velocity in the child's joint frame), then the links' poses from them
  void set_articulation_state(PxCharacter& c, const BodyState* in) {
    const CharacterModel& m = c.model;
    auto* a = c.articulation->getPxArticulation();
    const BodyState& r = in[size_t(c.root)];
    a->setRootGlobalPose(px::PxTransform(pxv(r.position), pxq(r.orientation.normalized())));
    a->setRootLinearVelocity(pxv(c.root_fixed ? Vec3::Zero() : r.velocity));
    a->setRootAngularVelocity(pxv(c.root_fixed ? Vec3::Zero() : r.angular_velocity));
    for (size_t ji = 0; ji < m.joints.size(); ++ji) {
      const Joint& j = m.joints[ji];
      const Quat qp = in[size_t(j.parent)].orientation.normalized(), qc = in[size_t(j.child)].orientation.normalized();
      const Quat& f = c.frames[ji];
      Quat jq = f.conjugate() * qp.conjugate() * qc * f;
      if (jq.w() < 0) jq.coeffs() = -jq.coeffs();
      const Eigen::AngleAxisd aa(jq);
      Vec3 rv = aa.angle() * aa.axis();
      // in the child's joint frame, whose axes carry the spherical joint's velocities (a hinge: either)
      const Vec3 w = f.conjugate() * (qc.conjugate() * (in[size_t(j.child)].angular_velocity - in[size_t(j.parent)].angular_velocity));
      px::PxArticulationJointReducedCoordinate* pj = c.arts[ji];
      if (j.type == JointType::kHinge) {
        pj->setJointPosition(px::PxArticulationAxis::eTWIST, float(joint_coordinates(m, int(ji), qp, qc)[0]));
        pj->setJointVelocity(px::PxArticulationAxis::eTWIST, float(w.x()));
        continue;
      }
      pj->setJointPosition(px::PxArticulationAxis::eTWIST, float(rv.x()));
      pj->setJointPosition(px::PxArticulationAxis::eSWING1, float(rv.y()));
      pj->setJointVelocity(px::PxArticulationAxis::eTWIST, float(w.x()));
      pj->setJointVelocity(px::PxArticulationAxis::eSWING1, float(w.y()));
      if (j.type == JointType::kBall) {
        pj->setJointPosition(px::PxArticulationAxis::eSWING2, float(rv.z()));
        pj->setJointVelocity(px::PxArticulationAxis::eSWING2, float(w.z()));
      }
    }
    a->updateKinematic(px::PxArticulationKinematicFlag::ePOSITION);
  }

  bool d6_ball_stops(const CharacterModel& m, int ji) const {
    if (articulation_ || s_.ball_stops != "d6") return false;
    const Eigen::Matrix<double, 3, 2> L = joint_coordinate_limits(m, ji);
    auto free_range = [](double lo, double hi) { return lo > hi || (lo <= -M_PI && hi >= M_PI); };
    return free_range(L(0, 0), L(0, 1)) == free_range(L(1, 0), L(1, 1));
  }

  // the original's Euler-motor stops as torque pairs (ball_stops = "torques", and the shoulders)
  void apply_torque_stops(PxCharacter& c, double dt) {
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

  bool articulation_;
  PhysxSettings s_;
  EngineInfo info_;
  double tuned_dt_ = 5e-4;
  std::string unusable_;
  ContactSink sink_;
  // counts this world among the PhysX worlds alive from its scene's making to the end (for check_thread_keys)
  struct LiveWorld {
    bool counted = false;
    void count() { counted = true, ++g_live_worlds; }
    ~LiveWorld() { if (counted) --g_live_worlds; }
  } live_;
  std::shared_ptr<spx::PhysxSystemCpu> system_;
  std::shared_ptr<sp::Scene> scene_;
  px::PxScene* pxscene_ = nullptr;
  std::shared_ptr<spx::PhysxMaterial> ground_material_;
  std::shared_ptr<sp::Entity> ground_;
  Terrain terrain_;
  std::shared_ptr<sp::Entity> terrain_entity_;  // the terrain's boxes and half-spaces (build_terrain)
  std::vector<std::unique_ptr<PxCharacter>> chars_;
};

}  // namespace

EngineDescription describe_physx_engine(bool articulation) {
  EngineDescription d;
  d.name = engine_name(articulation);
  d.library = physx_library();
  d.solver = solver_text(articulation);
  d.options = physx_options(articulation).specs();
  d.profile_entry_points = {"physx::NpScene::simulate", "physx::NpScene::fetchResults"};
  d.create = [articulation](const OptionMap& o) -> std::unique_ptr<Engine> {
    return std::make_unique<PhysxEngine>(o, articulation);
  };
  return d;
}

}  // namespace locotest
