// "physx": the study's maximal coordinates on PhysX, one rigid dynamic per body and one D6 joint (SAPIEN's
// drive component) per joint, whose twist and swing limits are the joints' stops; a fixed root is kinematic.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "locotest/core/joint_coordinates.h"
#include "locotest/engine/joint_drive.h"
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

  std::string joint_drive() const override {
    return "D6 joint drives (implicit force-limited damped springs): the twist drive about the joint frame's x, "
           "the swing drive (one gain for both swings) along the swing error, target pose and velocity set each "
           "step; the gains' parts off those axes as explicit torques";
  }

  // The D6 drive's axes are the joint frame's (joint_frame: x the twist, y and z the swings). PhysX 5.3's swing
  // drive has one gain for both swings, so per-axis gains cannot all be implicit: the twist drive takes the
  // gains along x, the swing drive the stiffness along the swing error's direction and the damping along the
  // swing velocity's (relative to the target velocity), and the rest of the law at the step's start (the
  // gains' parts off those directions) is a torque pair, explicitly. The force limits are the twist axis's and
  // the smaller swing axis's. The target pose is the joint frame's at the target, f* target f, the target
  // velocity the child-frame one in actor 0's (the parent's) joint frame.
  void apply_drives(PxCharacter& c) override {
    const CharacterModel& m = c.model;
    if (c.d6_drives_before.empty()) {
      c.d6_drives_before.resize(m.joints.size());
      for (size_t ji = 0; ji < m.joints.size(); ++ji)
        c.d6_drives_before[ji] = {c.d6[ji]->getDrive(px::PxD6Drive::eTWIST), c.d6[ji]->getDrive(px::PxD6Drive::eSWING)};
    }
    const float big = std::numeric_limits<float>::max();
    auto limit = [&](double x) { return float(std::min(x, double(big))); };
    for (size_t ji = 0; ji < m.joints.size(); ++ji) {
      const JointDrive& d = c.drive_set[ji];
      if (!d.active) continue;
      const Joint& j = m.joints[ji];
      px::PxD6Joint* d6 = c.d6[ji];
      const Quat f = joint_frame(m, j);
      const Vec3 a[3] = {f * Vec3::UnitX(), f * Vec3::UnitY(), f * Vec3::UnitZ()};
      const px::PxRigidBody* pa = c.bodies[size_t(j.parent)].actor;
      const px::PxRigidBody* ca = c.bodies[size_t(j.child)].actor;
      const px::PxQuat pp = pa->getGlobalPose().q, pc = ca->getGlobalPose().q;
      const Quat qp(pp.w, pp.x, pp.y, pp.z), qc(pc.w, pc.x, pc.y, pc.z);
      const Vec3 e = joint_drive_error(qp, qc, d.target);
      const Vec3 w_r = rotate_inv(qc, v3(ca->getAngularVelocity()) - v3(pa->getAngularVelocity()));
      const Vec3 dv = d.target_velocity - w_r;
      // the implicit drive's torque at the step's start, child frame, beside the law's
      const double kt = joint_drive_gain(d.kp, a[0]), dt_ = joint_drive_gain(d.kd, a[0]);
      Vec3 implicit = (kt * a[0].dot(e) + dt_ * a[0].dot(dv)) * a[0];
      d6->setDrive(px::PxD6Drive::eTWIST, px::PxD6JointDrive(float(kt), float(dt_),
                                                             limit(joint_drive_limit(d.torque_limit, a[0])), false));
      if (j.type != JointType::kHinge) {
        const bool ball = j.type == JointType::kBall;
        // the swing plane: y and z for a ball joint, y alone for a universal (z is locked)
        auto in_plane = [&](const Vec3& v) { return Vec3(a[1] * a[1].dot(v) + (ball ? Vec3(a[2] * a[2].dot(v)) : Vec3::Zero())); };
        auto gain_along = [&](const Vec3& k, const Vec3& v) {
          const double n = v.norm();
          if (n > 1e-12) return joint_drive_gain(k, v / n);
          return ball ? 0.5 * (joint_drive_gain(k, a[1]) + joint_drive_gain(k, a[2])) : joint_drive_gain(k, a[1]);
        };
        const Vec3 es = in_plane(e), dvs = in_plane(dv);
        const double ks = gain_along(d.kp, es), ds = gain_along(d.kd, dvs);
        const double ls = ball ? std::min(joint_drive_limit(d.torque_limit, a[1]), joint_drive_limit(d.torque_limit, a[2]))
                               : joint_drive_limit(d.torque_limit, a[1]);
        d6->setDrive(px::PxD6Drive::eSWING, px::PxD6JointDrive(float(ks), float(ds), limit(ls), false));
        implicit += ks * es + ds * dvs;
      }
      d6->setDrivePosition(px::PxTransform(px::PxVec3(0.f), pxq((f.conjugate() * d.target * f).normalized())), false);
      const Quat qr = qp.conjugate() * qc;
      d6->setDriveVelocity(px::PxVec3(0.f), pxv(f.conjugate() * (qr * d.target_velocity)), false);
      // the rest of the law, explicitly (what the constraint's locked axes take does not matter)
      const Vec3 rest = rotate(qc, Vec3(joint_drive_torque(d, e, w_r) - implicit));
      if (rest.squaredNorm() > 0) {
        add_torque(c, j.child, pxv(rest));
        add_torque(c, j.parent, pxv(-rest));
      }
    }
  }

  void drives_off(PxCharacter& c) override {
    for (size_t ji = 0; ji < c.model.joints.size(); ++ji) {
      if (!c.drive_set[ji].active) continue;
      c.d6[ji]->setDrive(px::PxD6Drive::eTWIST, c.d6_drives_before[ji][0]);
      c.d6[ji]->setDrive(px::PxD6Drive::eSWING, c.d6_drives_before[ji][1]);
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
