// "physx": the study's maximal coordinates on PhysX, one rigid dynamic per body and one D6 joint (SAPIEN's
// drive component) per joint, whose twist and swing limits are the joints' stops; a fixed root is kinematic.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "locotest/core/joint_coordinates.h"
#include "locotest/engines/physx/physx_shared.h"

namespace locotest {
namespace physx_adapter {
namespace {

class PhysxRigidEngine final : public PhysxEngineBase {
 public:
  explicit PhysxRigidEngine(const OptionMap& o) : PhysxEngineBase(o, /*articulation=*/false) {}

 protected:
  // one rigid dynamic per body, one D6 joint per joint
  void build_character(int id, PxCharacter& c) override {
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
    for (PxBody& b : c.bodies) scene().addEntity(b.entity);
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
      a->setSolverIterationCounts(px::PxU32(settings().position_iterations), px::PxU32(settings().velocity_iterations));
      a->setSleepThreshold(0.f);  // never asleep: a resting body must still answer the controller
      a->setStabilizationThreshold(0.f);
      a->wakeUp();
    }
  }

  // a kinematic root holds exactly where it is; the joints pull the rest of the body against it
  void set_root_fixed(int, PxCharacter& c, bool fixed) override {
    auto* r = static_cast<px::PxRigidDynamic*>(c.bodies[size_t(c.root)].actor);
    if (fixed) {
      r->setLinearVelocity(px::PxVec3(0.f));
      r->setAngularVelocity(px::PxVec3(0.f));
    }
    r->setRigidBodyFlag(px::PxRigidBodyFlag::eKINEMATIC, fixed);
    c.root_fixed = fixed;
  }

  void write_bodies(PxCharacter& c, const BodyState* in) override {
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

  // the stops of every joint; the ball joints' soft stops are a spring k = ERP / (dt CFM), c = (1 - ERP) / CFM
  void set_limits(PxCharacter& c, double dt) override {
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
          if (settings().swing_limit == "pyramid") {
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
  bool d6_ball_stops(const CharacterModel& m, int ji) const override {
    if (settings().ball_stops != "d6") return false;
    const Eigen::Matrix<double, 3, 2> L = joint_coordinate_limits(m, ji);
    auto free_range = [](double lo, double hi) { return lo > hi || (lo <= -M_PI && hi >= M_PI); };
    return free_range(L(0, 0), L(0, 1)) == free_range(L(1, 0), L(1, 1));
  }

 private:
  void tune_actor(px::PxRigidBody& a) const {
    a.setLinearDamping(0.f);
    a.setAngularDamping(0.f);
    a.setMaxAngularVelocity(float(settings().max_angular_velocity));
    a.setMaxDepenetrationVelocity(float(settings().max_depenetration_velocity));
    a.setRigidBodyFlag(px::PxRigidBodyFlag::eENABLE_GYROSCOPIC_FORCES, settings().gyroscopic);
  }
};

}  // namespace

std::unique_ptr<Engine> make_physx_rigid_engine(const OptionMap& o) { return std::make_unique<PhysxRigidEngine>(o); }

}  // namespace physx_adapter
}  // namespace locotest
