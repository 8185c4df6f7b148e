// What the two PhysX adapters share, private to this folder: the settings and their option table, the
// process-wide pieces (physx_process.cc: the build lock, the thread-key guard, the scene factory, the contact
// sink), and PhysxEngineBase, the scene both build on (physx_engine.cc). The rigid-body adapter "physx" is in
// physx_rigid.cc, the articulation adapter "physx-articulation" in physx_articulation.cc.
#pragma once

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

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "locotest/core/soft_stops.h"
#include "locotest/engine/registry.h"

namespace locotest {
namespace physx_adapter {

namespace px = ::physx;
namespace sp = ::sapien;
namespace spx = ::sapien::physx;

// ---- settings (physx_engine.cc) ------------------------------------------------------------------------
// every figure is a default an option can change; docs/engines.md (## physx) is generated from the table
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

const OptionTable<PhysxSettings>& physx_options(bool articulation);
const char* engine_name(bool articulation);
std::string physx_library();

// ---- process-wide pieces (physx_process.cc) ------------------------------------------------------------
// SAPIEN's scene configuration is process-wide (PhysxDefault), and PhysX's factory is one per process: a world
// is built, changed and released under this lock; worlds step in parallel without it
std::mutex& build_mutex();

// refuses a world while too few pthread keys are free for its scene (the reason is at the definition).
// Called under build_mutex().
void check_thread_keys(const char* engine);

// counts one world among the PhysX worlds alive, from its scene's making to its end (for check_thread_keys)
struct LiveWorld {
  bool counted = false;
  void count();
  ~LiveWorld();
};

// SAPIEN's CPU system for one world, made with the scene configuration that s asks for. Called under
// build_mutex(): it sets SAPIEN's process-wide scene configuration first.
std::shared_ptr<spx::PhysxSystemCpu> make_physx_system(const PhysxSettings& s);

inline px::PxVec3 pxv(const Vec3& v) { return px::PxVec3(float(v.x()), float(v.y()), float(v.z())); }
inline Vec3 v3(const px::PxVec3& v) { return Vec3(v.x, v.y, v.z); }
inline sp::Vec3 spv(const Vec3& v) { return sp::Vec3(float(v.x()), float(v.y()), float(v.z())); }
inline sp::Quat spq(const Quat& q) { return sp::Quat(float(q.w()), float(q.x()), float(q.y()), float(q.z())); }
inline px::PxQuat pxq(const Quat& q) { return px::PxQuat(float(q.x()), float(q.y()), float(q.z()), float(q.w())); }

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

  void onContact(const px::PxContactPairHeader& header, const px::PxContactPair* pairs, px::PxU32 n) override;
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

// ---- the scene both adapters build on (physx_engine.cc) ------------------------------------------------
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
  std::vector<JointDrive> drive_set;  ///< this step's implicit drives (set_joint_drives), while driven
  bool driven = false;
  std::vector<std::array<px::PxD6JointDrive, 2>> d6_drives_before;  ///< per joint, twist and swing before
};

// One PhysX world: its scene, the ground and terrain, the characters' bodies as the Engine interface reads and
// pushes them, the torque stops, and the step. How a character is built, held and set is the adapter's.
class PhysxEngineBase : public Engine {
 public:
  PhysxEngineBase(const OptionMap& o, bool articulation);
  ~PhysxEngineBase() override;

  const EngineInfo& info() const override { return info_; }
  OptionMap options() const override { return physx_options(articulation_).values(s_); }
  void set_terrain(const Terrain& t) override;
  int add_character(const CharacterModel& m, const std::vector<BodyState>& pose) override;
  void fix_root(int ch, bool fixed) override;
  void set_bodies(int ch, const BodyState* in) override;
  void read_bodies(int ch, BodyState* out) const override;
  bool read_mass_properties(int ch, double* mass, Vec3* inertia) const override;
  int degrees_of_freedom(int ch) const override;
  void add_joint_torques(int ch, const Vec3* tau) override;
  void add_body_wrench(int ch, int body, const Vec3& f, const Vec3& t) override;
  void set_joint_drives(int ch, const JointDrive* drives) override;
  void step(double dt) override;
  const std::vector<Contact>& contacts(int ch) const override { return at(ch).contacts; }

 protected:
  // the character's bodies and joints, added to the scene (c.model and c.root are set)
  virtual void build_character(int id, PxCharacter& c) = 0;
  // the root made fixed or free again (fixed differs from c.root_fixed, which the adapter updates)
  virtual void set_root_fixed(int ch, PxCharacter& c, bool fixed) = 0;
  // the bodies' states, checked finite already
  virtual void write_bodies(PxCharacter& c, const BodyState* in) = 0;
  // the joints' stops for a step of dt (the maximal adapter's D6 limits; none for the articulation)
  virtual void set_limits(PxCharacter&, double) {}
  // this step's drives (c.drive_set) handed to PhysX's joint drives, and switched off again after the step
  virtual void apply_drives(PxCharacter&) {}
  virtual void drives_off(PxCharacter&) {}
  // whether ball joint ji's stops are D6 limits rather than torques (only the maximal adapter's may be)
  virtual bool d6_ball_stops(const CharacterModel&, int) const { return false; }

  PxCharacter& at(int c) { return *character_record(chars_, c); }
  const PxCharacter& at(int c) const { return *character_record(chars_, c); }
  void add_torque(PxCharacter& c, int body, const px::PxVec3& t);
  // the body's shapes, then its mass and principal moments
  void dress_body(int id, const Body& b, spx::PhysxRigidBodyComponent& comp);
  static Quat joint_frame(const CharacterModel& m, const Joint& j);

  const PhysxSettings& settings() const { return s_; }
  sp::Scene& scene() { return *scene_; }
  px::PxScene& pxscene() { return *pxscene_; }

 private:
  // 16 KiB blocks, 16-byte aligned, as PhysX asks of its scratch memory
  struct alignas(16) Scratch {
    unsigned char bytes[16];
  };
  static constexpr size_t kScratchBytes = 16 * 16384;
  static std::vector<Scratch>& thread_scratch();

  static void combine_min(spx::PhysxMaterial& m);
  void set_ground(const Ground& g);
  void build_terrain();
  std::shared_ptr<spx::PhysxMaterial> body_material(const Body& b);
  void apply_torque_stops(PxCharacter& c, double dt);

  bool articulation_;
  bool kinematic_root_;  // a fixed root is a kinematic actor, which takes no forces (the maximal adapter)
  PhysxSettings s_;
  EngineInfo info_;
  double tuned_dt_ = 5e-4;
  std::string unusable_;
  ContactSink sink_;
  LiveWorld live_;
  std::shared_ptr<spx::PhysxSystemCpu> system_;
  std::shared_ptr<sp::Scene> scene_;
  px::PxScene* pxscene_ = nullptr;
  std::shared_ptr<spx::PhysxMaterial> ground_material_;
  std::shared_ptr<sp::Entity> ground_;
  Terrain terrain_;
  std::shared_ptr<sp::Entity> terrain_entity_;  // the terrain's boxes and half-spaces (build_terrain)
  std::vector<std::unique_ptr<PxCharacter>> chars_;
};

// ---- the adapters --------------------------------------------------------------------------------------
std::unique_ptr<Engine> make_physx_rigid_engine(const OptionMap& o);         // physx_rigid.cc
std::unique_ptr<Engine> make_physx_articulation_engine(const OptionMap& o);  // physx_articulation.cc

}  // namespace physx_adapter
}  // namespace locotest
