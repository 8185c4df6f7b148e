// "physx-articulation": the same character as one reduced-coordinate PhysX articulation, its links in
// breadth-first order from the root; the joints' stops are hard articulation limits, the ball joints' stops
// torques (PhysxEngineBase), and a fixed root is the articulation's fixed base.
#include <algorithm>
#include <cmath>
#include <limits>

#include "locotest/core/joint_coordinates.h"
#include "locotest/engine/joint_drive.h"
#include "locotest/engines/physx/physx_shared.h"

namespace locotest {
namespace physx_adapter {
namespace {

class PhysxArticulationEngine final : public PhysxEngineBase {
 public:
  explicit PhysxArticulationEngine(const OptionMap& o) : PhysxEngineBase(o, /*articulation=*/true) {}

 protected:
  // Links in breadth-first order from the root; each inbound joint's frame is joint_frame() in both bodies.
  // PhysX's joint pose is J = exp(twist x + swing1 y + swing2 z) in the joint frame: a hinge is a revolute
  // joint about x, a ball joint a spherical one with its three axes free (its stops are torques), and a
  // universal joint a spherical one with swing2 locked, exp(alpha a + beta b), which is not the original's
  // Q(beta, b) Q(alpha, a) (PhysX articulations have no universal joint; they agree to first order).
  void build_character(int id, PxCharacter& c) override {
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
      pj->setMaxJointVelocity(float(settings().max_angular_velocity));
      pj->setFrictionCoefficient(0.f);
    }
    for (PxBody& b : c.bodies) scene().addEntity(b.entity);
    for (PxBody& b : c.bodies) {
      b.actor->setLinearDamping(0.f);
      b.actor->setAngularDamping(0.f);
      b.actor->setMaxDepenetrationVelocity(float(settings().max_depenetration_velocity));
    }
    auto* a = c.articulation->getPxArticulation();
    a->setSolverIterationCounts(px::PxU32(settings().position_iterations), px::PxU32(settings().velocity_iterations));
    a->setSleepThreshold(0.f);
    a->setStabilizationThreshold(0.f);
    a->setMaxCOMAngularVelocity(float(settings().max_angular_velocity));
    a->wakeUp();
  }

  std::string joint_drive() const override {
    return "articulation joint drives, force type (implicit springs and dampers in the joint coordinates): "
           "stiffness, damping, max force, position and velocity targets per free axis, set each step";
  }

  // Each free axis k of the joint frame (a_k in the child frame) gets the drive's gains along it,
  // K = a_k.(kp a_k) and D = a_k.(kd a_k); the position target is the joint position now plus the error
  // a_k.(kp e) / K (so the spring's error at the step's start is the law's, rotation vector of q_r* target,
  // however PhysX's spherical coordinates differ from it), the velocity target carries kd v* and the
  // damping between axes (a_k.(kd a_l), l != k), explicitly: D (v_k* - v_k) = a_k.(kd v*) - sum_l a_k.(kd a_l) v_l.
  void apply_drives(PxCharacter& c) override {
    const CharacterModel& m = c.model;
    for (size_t ji = 0; ji < m.joints.size(); ++ji) {
      const JointDrive& d = c.drive_set[ji];
      if (!d.active) continue;
      const Joint& j = m.joints[ji];
      px::PxArticulationJointReducedCoordinate* pj = c.arts[ji];
      const Quat& f = c.frames[ji];
      const px::PxQuat pp = c.bodies[size_t(j.parent)].actor->getGlobalPose().q;
      const px::PxQuat pc = c.bodies[size_t(j.child)].actor->getGlobalPose().q;
      const Vec3 e = joint_drive_error(Quat(pp.w, pp.x, pp.y, pp.z), Quat(pc.w, pc.x, pc.y, pc.z), d.target);
      const int n = c.joint_dof[ji];
      const px::PxArticulationAxis::Enum axes[3] = {px::PxArticulationAxis::eTWIST, px::PxArticulationAxis::eSWING1,
                                                    px::PxArticulationAxis::eSWING2};
      const Vec3 a[3] = {f * Vec3::UnitX(), f * Vec3::UnitY(), f * Vec3::UnitZ()};
      // the joint's coordinates and velocities from the links, as write_bodies sets them (a spherical joint's
      // getJointPosition answers what was last set, not where the joint is)
      const Quat qp(pp.w, pp.x, pp.y, pp.z), qc(pc.w, pc.x, pc.y, pc.z);
      Quat jq = f.conjugate() * qp.conjugate() * qc * f;
      if (jq.w() < 0) jq.coeffs() = -jq.coeffs();
      const Eigen::AngleAxisd aa(jq);
      const Vec3 rv = aa.angle() * aa.axis();
      const Vec3 w = f.conjugate() * rotate_inv(qc, v3(c.bodies[size_t(j.child)].actor->getAngularVelocity()) -
                                                         v3(c.bodies[size_t(j.parent)].actor->getAngularVelocity()));
      double vel[3], at[3];
      for (int k = 0; k < n; ++k) {
        vel[k] = w[k];
        at[k] = j.type == JointType::kHinge ? pj->getJointPosition(axes[k]) : rv[k];
      }
      for (int k = 0; k < n; ++k) {
        const double K = joint_drive_gain(d.kp, a[k]), D = joint_drive_gain(d.kd, a[k]);
        if (!(K > 0) && !(D > 0)) continue;
        const double pos = at[k];
        const double target = K > 0 ? pos + a[k].dot(d.kp.cwiseProduct(e)) / K : pos;
        double tv = 0;
        if (D > 0) {
          double g = a[k].dot(d.kd.cwiseProduct(d.target_velocity));
          for (int l = 0; l < n; ++l)
            if (l != k) g -= a[k].dot(d.kd.cwiseProduct(a[l])) * vel[l];
          tv = g / D;
        }
        const double lim = std::min(joint_drive_limit(d.torque_limit, a[k]), double(std::numeric_limits<float>::max()));
        pj->setDriveParams(axes[k], px::PxArticulationDrive(float(K), float(D), float(lim), px::PxArticulationDriveType::eFORCE));
        pj->setDriveTarget(axes[k], float(target), false);
        pj->setDriveVelocity(axes[k], float(tv), false);
      }
    }
  }

  void drives_off(PxCharacter& c) override {
    const px::PxArticulationAxis::Enum axes[3] = {px::PxArticulationAxis::eTWIST, px::PxArticulationAxis::eSWING1,
                                                  px::PxArticulationAxis::eSWING2};
    for (size_t ji = 0; ji < c.model.joints.size(); ++ji) {
      if (!c.drive_set[ji].active) continue;
      for (int k = 0; k < c.joint_dof[ji]; ++k)
        c.arts[ji]->setDriveParams(axes[k], px::PxArticulationDrive(0.f, 0.f, 0.f, px::PxArticulationDriveType::eNONE));
    }
  }

  // the base flag is set with the articulation out of its scene; its state is put back afterwards
  void set_root_fixed(int ch, PxCharacter& c, bool fixed) override {
    std::vector<BodyState> keep(c.bodies.size());
    read_bodies(ch, keep.data());
    auto* a = c.articulation->getPxArticulation();
    pxscene().removeArticulation(*a);
    a->setArticulationFlag(px::PxArticulationFlag::eFIX_BASE, fixed);
    pxscene().addArticulation(*a);
    c.root_fixed = fixed;
    if (fixed) keep[size_t(c.root)].velocity = keep[size_t(c.root)].angular_velocity = Vec3::Zero();
    set_bodies(ch, keep.data());
  }

  // the root's pose and velocities, then each joint's position (the rotation vector of its joint pose J) and
  // velocity (the relative angular velocity in the child's joint frame), then the links' poses from them
  void write_bodies(PxCharacter& c, const BodyState* in) override {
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
};

}  // namespace

std::unique_ptr<Engine> make_physx_articulation_engine(const OptionMap& o) {
  return std::make_unique<PhysxArticulationEngine>(o);
}

}  // namespace physx_adapter
}  // namespace locotest
