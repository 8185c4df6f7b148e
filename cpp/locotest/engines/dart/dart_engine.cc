#include "locotest/engines/dart/dart_engine.h"

#include <dart/collision/CollisionFilter.hpp>
#include <dart/collision/CollisionObject.hpp>
#include <dart/collision/dart/DARTCollisionDetector.hpp>
#include <dart/collision/fcl/FCLCollisionDetector.hpp>
#include <dart/config.hpp>
#include <dart/constraint/BoxedLcpConstraintSolver.hpp>
#include <dart/constraint/ContactConstraint.hpp>
#include <dart/constraint/DantzigBoxedLcpSolver.hpp>
#include <dart/constraint/JointConstraint.hpp>
#include <dart/constraint/PgsBoxedLcpSolver.hpp>
#include <dart/dynamics/BallJoint.hpp>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/BoxShape.hpp>
#include <dart/dynamics/DegreeOfFreedom.hpp>
#include <dart/dynamics/FreeJoint.hpp>
#include <dart/dynamics/RevoluteJoint.hpp>
#include <dart/dynamics/ShapeNode.hpp>
#include <dart/dynamics/Skeleton.hpp>
#include <dart/dynamics/SphereShape.hpp>
#include <dart/dynamics/UniversalJoint.hpp>
#include <dart/dynamics/WeldJoint.hpp>
#include <dart/simulation/World.hpp>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <mutex>
#include <shared_mutex>
#include <unordered_map>

#include <Eigen/SVD>

#include "locotest/core/joint_coordinates.h"
#include "locotest/core/soft_stops.h"
#include "locotest/engine/joint_drive.h"

namespace locotest {
namespace {

namespace dd = dart::dynamics;
namespace dc = dart::constraint;
namespace dl = dart::collision;

// ---- settings -----------------------------------------------------------------------------------------
// every figure is a default an option can change; docs/engines.md (## dart) gives the reasons
struct DartSettings {
  double gravity;
  std::string lcp_solver, collision;
  bool secondary_pgs, fcl_primitives;
  double friction, restitution, contact_erp, contact_error_allowance, contact_max_erv, contact_cfm;
  double limit_error_allowance;
  long max_contacts;
};

OptionTable<DartSettings> dart_option_table() {
  using S = DartSettings;
  OptionTable<S> t;
  t.number("gravity", &S::gravity, -9.8, Bounds::closed(-1000, 1000), "vertical gravity (m/s^2), the original's")
      .word("lcp_solver", &S::lcp_solver, "dantzig", {"dantzig", "pgs"},
            "boxed LCP solver: Dantzig's pivoting method is exact, like ODE's dWorldStep; PGS iterates")
      .flag("secondary_pgs", &S::secondary_pgs, true,
            "DART's fallback: when Dantzig fails on a step, PGS solves it (DART's default)")
      .word("collision", &S::collision, "fcl", {"fcl", "dart"},
            "FCL's analytic box and sphere pairs (a capsule against the ground is its two end spheres); DART's "
            "own detector ('dart') has the same pairs")
      .flag("fcl_primitives", &S::fcl_primitives, true,
            "FCL's analytic boxes and spheres, not the mesh approximations DART uses by default")
      .number("friction", &S::friction, -1, Bounds::closed(-1, 1e6),
              "Coulomb friction of every contact; < 0: min(body, ground), the original's rule")
      .number("restitution", &S::restitution, -1, Bounds::closed(-1, 1),
              "restitution of every contact; < 0: min(body, ground), the original's rule")
      .number("contact_erp", &S::contact_erp, 0.2, Bounds::closed(0, 1),
              "share of a penetration corrected per step: the original's contact ERP (DART's own is 0.01)")
      .number("contact_error_allowance", &S::contact_error_allowance, 0.001, Bounds::closed(0, 1),
              "penetration (m) left uncorrected: ODE's contact surface layer of the original")
      .number("contact_max_erv", &S::contact_max_erv, 1.0, Bounds::closed(0, 1e6),
              "largest velocity (m/s) at which contacts correct penetration: ODE's max correcting velocity")
      .number("contact_cfm", &S::contact_cfm, 1e-5, Bounds::closed(1e-9, 1),
              "relative constraint force mixing of contact rows (DART's default)")
      .number("limit_error_allowance", &S::limit_error_allowance, 0.0, Bounds::closed(0, 1),
              "stop violation (rad) DART's stop lets pass before it acts: none, as in ODE's hard stops")
      .integer("max_contacts", &S::max_contacts, 1000L, Bounds::closed(1, 1000000),
               "contacts the collision detector reports per step, all characters together (DART's default)");
  return t;
}

const OptionTable<DartSettings>& dart_options() {
  static const OptionTable<DartSettings> t = dart_option_table();
  return t;
}

std::string dart_library() {
#ifdef LOCOTEST_DART_VERSION
  return std::string("DART ") + LOCOTEST_DART_VERSION;
#else
  return std::string("DART ") + DART_VERSION;
#endif
}

// DART keeps the contact error reduction and the joint-limit allowance as process-wide statics. A world steps
// holding a shared lock while they carry its values; one that needs other values takes the lock alone to set
// them. Worlds with the same options (the usual case) step in parallel; others take turns.
std::shared_mutex& dart_statics_mutex() {
  static std::shared_mutex m;
  return m;
}

bool dart_statics_match(const DartSettings& s) {
  return dc::ContactConstraint::getErrorReductionParameter() == s.contact_erp &&
         dc::ContactConstraint::getErrorAllowance() == s.contact_error_allowance &&
         dc::ContactConstraint::getMaxErrorReductionVelocity() == s.contact_max_erv &&
         dc::ContactConstraint::getConstraintForceMixing() == s.contact_cfm &&
         dc::JointConstraint::getErrorAllowance() == s.limit_error_allowance;
}

void set_dart_statics(const DartSettings& s) {
  dc::ContactConstraint::setErrorReductionParameter(s.contact_erp);
  dc::ContactConstraint::setErrorAllowance(s.contact_error_allowance);
  dc::ContactConstraint::setMaxErrorReductionVelocity(s.contact_max_erv);
  dc::ContactConstraint::setConstraintForceMixing(s.contact_cfm);
  dc::JointConstraint::setErrorAllowance(s.limit_error_allowance);
}

/// Runs fn() with DART's statics set to s and held there.
template <class F>
void with_dart_statics(const DartSettings& s, F&& fn) {
  for (;;) {
    {
      std::shared_lock<std::shared_mutex> shared(dart_statics_mutex());
      if (dart_statics_match(s)) {
        fn();
        return;
      }
    }
    std::unique_lock<std::shared_mutex> alone(dart_statics_mutex());
    if (!dart_statics_match(s)) set_dart_statics(s);
  }
}

std::mutex& cerr_mutex() {
  static std::mutex m;
  return m;
}

/// Pairs of shapes of two skeletons collide: a character with the ground and with the other characters of a
/// shared world, never with itself (each character is one skeleton).
class OtherSkeletonsFilter final : public dl::CollisionFilter {
 public:
  bool ignoresCollision(const dl::CollisionObject* a, const dl::CollisionObject* b) const override {
    return skeleton_of(a) == skeleton_of(b);
  }

 private:
  static const dd::Skeleton* skeleton_of(const dl::CollisionObject* o) {
    const dd::ShapeNode* sn = o->getShapeFrame()->asShapeNode();
    return sn ? sn->getSkeleton().get() : nullptr;
  }
};

// the original's soft Euler-motor stops of ball joints, applied as torques (core/soft_stops.h)
using SoftStops = SoftBallStops;

double wrap_angle(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a <= -M_PI) a += 2 * M_PI;
  return a;
}

struct DartCharacter {
  CharacterModel model;
  dd::SkeletonPtr skel;
  std::vector<dd::BodyNode*> body;  ///< per character body
  std::vector<dd::Joint*> joint;    ///< per character joint: the child's parent joint
  std::vector<SoftStops> stops;
  std::vector<Contact> contacts;
  mutable std::vector<Quat> last_q;  ///< per body: the orientation last read or set (its sign, see read_bodies)
  bool fixed = false;
  std::vector<JointDrive> drives;  ///< this step's implicit drives (set_joint_drives), while driven
  bool driven = false;
};

Eigen::Isometry3d translation(const Vec3& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = p;
  return t;
}

class DartEngine final : public Engine {
 public:
  explicit DartEngine(const OptionMap& o) {
    s_ = dart_options().parse("dart", o);
    info_.name = "dart";
    info_.library = dart_library();
    info_.solver = std::string(s_.lcp_solver == "dantzig" ? "Dantzig" : "PGS") + " boxed LCP" +
                   (s_.lcp_solver == "dantzig" && s_.secondary_pgs ? " (PGS fallback)" : "") + ", " +
                   (s_.collision == "fcl" ? "FCL" : "DART") + " collision";
    info_.precision = "double";

    world_ = dart::simulation::World::create("locotest");
    world_->setGravity(Eigen::Vector3d(0, s_.gravity, 0));
    world_->setTimeStep(dt_);
    auto* solver = dynamic_cast<dc::BoxedLcpConstraintSolver*>(world_->getConstraintSolver());
    if (!solver) throw std::runtime_error("dart: the world's constraint solver is not the boxed LCP solver");
    if (s_.lcp_solver == "dantzig") {
      solver->setBoxedLcpSolver(std::make_shared<dc::DantzigBoxedLcpSolver>());
      solver->setSecondaryBoxedLcpSolver(s_.secondary_pgs ? std::make_shared<dc::PgsBoxedLcpSolver>() : nullptr);
    } else {
      solver->setBoxedLcpSolver(std::make_shared<dc::PgsBoxedLcpSolver>());
      solver->setSecondaryBoxedLcpSolver(nullptr);
    }
    if (s_.collision == "fcl") {
      auto fcl = dl::FCLCollisionDetector::create();
      if (s_.fcl_primitives) {
        // DART warns on stderr, for every world, that FCL's primitives were incomplete before FCL 0.4; Debian's
        // is 0.7: keep that line out of every run's output
        std::lock_guard<std::mutex> lock(cerr_mutex());
        std::streambuf* old = std::cerr.rdbuf(nullptr);
        fcl->setPrimitiveShapeType(dl::FCLCollisionDetector::PRIMITIVE);
        std::cerr.rdbuf(old);
      } else {
        fcl->setPrimitiveShapeType(dl::FCLCollisionDetector::MESH);
      }
      solver->setCollisionDetector(fcl);
    } else {
      solver->setCollisionDetector(dl::DARTCollisionDetector::create());
    }
    ground_ = dd::Skeleton::create("ground");
    auto& opt = solver->getCollisionOption();
    opt.enableContact = true;
    opt.maxNumContacts = size_t(s_.max_contacts);
    opt.collisionFilter = std::make_shared<OtherSkeletonsFilter>();
  }

  const EngineInfo& info() const override { return info_; }
  OptionMap options() const override { return dart_options().values(s_); }

  int add_character(const CharacterModel& model, const std::vector<BodyState>& pose) override {
    check_usable();
    if (pose.size() != model.bodies.size()) throw std::invalid_argument("add_character: one pose state per body");
    if (chars_.empty()) build_ground(model.ground);
    DartCharacter ch;
    ch.model = model;
    build_skeleton(ch, int(chars_.size()));
    chars_.push_back(std::move(ch));
    const int id = int(chars_.size()) - 1;
    DartCharacter& c = chars_.back();
    for (size_t i = 0; i < c.body.size(); ++i) body_of_[c.body[i]] = {id, int(i)};
    world_->addSkeleton(c.skel);
    // at most four points per shape pair with the ground or a terrain piece
    size_t shapes = 0;
    for (const Body& b : model.bodies) shapes += 2 * b.shapes.size();
    c.contacts.reserve(4 * shapes * (1 + terrain_.boxes.size() + terrain_.planes.size()));
    set_bodies(id, pose.data());
    return id;
  }

  void fix_root(int c, bool fixed) override {
    check_usable();
    DartCharacter& ch = at(c);
    if (ch.fixed == fixed) return;
    std::vector<BodyState> states(ch.body.size());
    read_bodies(c, states.data());
    // a held root stands still
    states[ch.model.root].velocity.setZero();
    states[ch.model.root].angular_velocity.setZero();
    dd::BodyNode* root = ch.body[ch.model.root];
    if (fixed) {
      root->changeParentJointType<dd::WeldJoint>();
    } else {
      root->changeParentJointType<dd::FreeJoint>();
    }
    root->getParentJoint()->setTransformFromChildBodyNode(Eigen::Isometry3d::Identity());
    ch.fixed = fixed;
    set_bodies(c, states.data());
  }

  void set_bodies(int c, const BodyState* in) override {
    check_usable();
    DartCharacter& ch = at(c);
    const CharacterModel& cm = ch.model;
    for (size_t i = 0; i < ch.body.size(); ++i) ch.last_q[i] = in[i].orientation.normalized();
    const BodyState& r = in[cm.root];
    const Quat qr = r.orientation.normalized();
    Eigen::Isometry3d tr = Eigen::Isometry3d::Identity();
    tr.linear() = qr.toRotationMatrix();
    tr.translation() = r.position;
    dd::Joint* rj = ch.body[cm.root]->getParentJoint();
    if (ch.fixed) {
      rj->setTransformFromParentBodyNode(tr);
    } else {
      auto* fj = static_cast<dd::FreeJoint*>(rj);
      fj->setTransformFromParentBodyNode(Eigen::Isometry3d::Identity());
      fj->setTransform(tr);
      fj->setLinearVelocity(r.velocity);
      fj->setAngularVelocity(r.angular_velocity);
    }
    for (size_t j = 0; j < cm.joints.size(); ++j) {
      const Joint& jt = cm.joints[j];
      const Quat qp = in[jt.parent].orientation.normalized(), qc = in[jt.child].orientation.normalized();
      dd::Joint* dj = ch.joint[j];
      if (jt.type == JointType::kBall) {
        // a ball joint's coordinates are the rotation vector of the child in the parent; its velocity the
        // relative angular velocity in the child frame
        const Quat q_rel = (qp.conjugate() * qc).normalized();
        const Vec3 w_c = rotate_inv(qc, in[jt.child].angular_velocity - in[jt.parent].angular_velocity);
        const Eigen::Vector3d rv = dd::BallJoint::convertToPositions(q_rel.toRotationMatrix());
        for (size_t k = 0; k < 3; ++k) {
          dj->setPosition(k, rv[k]);
          dj->setVelocity(k, w_c[k]);
        }
        continue;
      }
      const Vec3 coords = joint_coordinates(cm, int(j), qp, qc);
      int n = 0, coord[3];
      Vec3 axes[3];
      hinge_chain_layout(jt, cm.quirks, &n, axes, coord);
      // relative angular velocity in the parent frame = sum of the hinge rates times their current axes
      const Vec3 w_rel = rotate_inv(qp, in[jt.child].angular_velocity - in[jt.parent].angular_velocity);
      Eigen::Matrix<double, 3, 2> J = Eigen::Matrix<double, 3, 2>::Zero();
      Quat acc = Quat::Identity();
      for (int k = 0; k < n; ++k) {
        // a hinge angle is read from q_p* q_c, whose sign can add 2 pi: DART's stops need (-pi, pi]
        const double angle = wrap_angle(coords[coord[k]]);
        dj->setPosition(size_t(k), angle);
        J.col(k) = rotate(acc, axes[k]);
        acc = acc * axis_angle(angle, axes[k]);
      }
      if (n == 1) {
        dj->setVelocity(0, J.col(0).dot(w_rel));
      } else {
        // least squares: a state off the joint's reachable velocities keeps its nearest part
        const Eigen::Vector2d rates = J.jacobiSvd(Eigen::ComputeThinU | Eigen::ComputeThinV).solve(w_rel);
        dj->setVelocity(0, rates[0]);
        dj->setVelocity(1, rates[1]);
      }
    }
    check_state(ch);
  }

  void read_bodies(int c, BodyState* out) const override {
    check_usable();
    const DartCharacter& ch = at(c);
    for (size_t i = 0; i < ch.body.size(); ++i) {
      const dd::BodyNode* b = ch.body[i];
      // the body frame is the CM frame: its origin is the CM, its velocity the CM's
      const Eigen::Isometry3d& tf = b->getWorldTransform();
      out[i].position = tf.translation();
      out[i].orientation = orientation(ch, i);
      out[i].velocity = b->getLinearVelocity();
      out[i].angular_velocity = b->getAngularVelocity();
    }
  }

  void add_joint_torques(int c, const Vec3* tau) override {
    check_usable();
    DartCharacter& ch = at(c);
    for (size_t j = 0; j < ch.model.joints.size(); ++j) {
      const Joint& jt = ch.model.joints[j];
      ch.body[jt.parent]->addExtTorque(tau[j], /*isLocal=*/false);
      ch.body[jt.child]->addExtTorque(-tau[j], /*isLocal=*/false);
    }
  }

  std::string joint_drive() const override {
    return "joint springs and dampers (setSpringStiffness, setRestPosition, setDampingCoefficient per dof, set "
           "each step), integrated implicitly: -K (q + h qdot - q_rest) - D qdot with h D + h^2 K in the "
           "articulated inertia";
  }

  void set_joint_drives(int c, const JointDrive* drives) override {
    check_usable();
    DartCharacter& ch = at(c);
    ch.drives.assign(drives, drives + ch.model.joints.size());
    ch.driven = true;
  }

  void add_body_wrench(int c, int body, const Vec3& f, const Vec3& t) override {
    check_usable();
    DartCharacter& ch = at(c);
    if (body < 0 || size_t(body) >= ch.body.size()) throw std::out_of_range("body index out of range");
    // at the body frame's origin, which is the CM
    ch.body[body]->addExtForce(f, Eigen::Vector3d::Zero(), /*isForceLocal=*/false, /*isOffsetLocal=*/true);
    ch.body[body]->addExtTorque(t, /*isLocal=*/false);
  }

  void step(double dt) override {
    check_usable();
    if (!(dt > 0) || !std::isfinite(dt)) throw std::invalid_argument("step: dt must be > 0");
    if (dt != dt_) {
      dt_ = dt;
      world_->setTimeStep(dt);
    }
    for (DartCharacter& ch : chars_) apply_soft_stops(ch, dt);
    for (DartCharacter& ch : chars_)
      if (ch.driven) apply_drives(ch);
    // the external forces and torques are cleared after the step (resetCommand), the joint forces too
    with_dart_statics(s_, [this] { world_->step(true); });
    for (DartCharacter& ch : chars_)
      if (ch.driven) drives_off(ch);
    read_contacts();
    for (DartCharacter& ch : chars_) check_state(ch);
  }

  const std::vector<Contact>& contacts(int c) const override { return at(c).contacts; }

  bool read_mass_properties(int c, double* mass, Vec3* inertia) const override {
    const DartCharacter& ch = at(c);
    for (size_t i = 0; i < ch.body.size(); ++i) {
      const dd::Inertia& in = ch.body[i]->getInertia();
      mass[i] = in.getMass();
      const Eigen::Matrix3d I = in.getMoment();
      inertia[i] = Vec3(I(0, 0), I(1, 1), I(2, 2));
    }
    return true;
  }

  int degrees_of_freedom(int c) const override { return int(at(c).skel->getNumDofs()); }

  void set_terrain(const Terrain& t) override {
    if (!chars_.empty()) throw std::logic_error("dart: set_terrain after the first character");
    terrain_ = t;
  }

 private:
  void build_ground(const Ground& g) {
    // a thin static box, its top face the plane y = 0
    auto pair = ground_->createJointAndBodyNodePair<dd::WeldJoint>();
    pair.first->setTransformFromParentBodyNode(translation(Vec3(0, terrain_.ground_height - 0.5 * kGroundThickness, 0)));
    auto shape = std::make_shared<dd::BoxShape>(Eigen::Vector3d(kGroundSize, kGroundThickness, kGroundSize));
    dd::ShapeNode* sn = pair.second->createShapeNodeWith<dd::CollisionAspect, dd::DynamicsAspect>(shape);
    // DART combines friction by the minimum and restitution by the product: the ground's restitution is 1
    // and each character shape carries min(body, ground), so that a contact gets the original's minimum
    sn->getDynamicsAspect()->setFrictionCoeff(s_.friction >= 0 ? s_.friction : g.friction);
    sn->getDynamicsAspect()->setRestitutionCoeff(1.0);
    // terrain: more welded bodies of the ground skeleton, with its surface; a plane is a box as wide as the
    // ground's, its top face the plane
    int piece = 0;
    auto add_static = [&](const Vec3& size, const Quat& q, const Vec3& center) {
      // names of their own: DART would rename each duplicate, and say so on stdout
      dd::WeldJoint::Properties jp;
      jp.mName = "terrain_joint_" + std::to_string(piece);
      dd::BodyNode::AspectProperties bp("terrain_" + std::to_string(piece));
      ++piece;
      auto tp = ground_->createJointAndBodyNodePair<dd::WeldJoint>(nullptr, jp, dd::BodyNode::Properties(bp));
      Eigen::Isometry3d tf = translation(center);
      tf.linear() = q.toRotationMatrix();
      tp.first->setTransformFromParentBodyNode(tf);
      dd::ShapeNode* tn = tp.second->createShapeNodeWith<dd::CollisionAspect, dd::DynamicsAspect>(
          std::make_shared<dd::BoxShape>(Eigen::Vector3d(size)));
      tn->getDynamicsAspect()->setFrictionCoeff(s_.friction >= 0 ? s_.friction : g.friction);
      tn->getDynamicsAspect()->setRestitutionCoeff(1.0);
    };
    for (const TerrainBox& b : terrain_.boxes) add_static(b.size, b.orientation, b.center);
    for (const TerrainPlane& p : terrain_.planes)
      add_static(Vec3(kGroundSize, kGroundThickness, kGroundSize), Quat::FromTwoVectors(Vec3::UnitY(), p.normal),
                 p.point - 0.5 * kGroundThickness * p.normal);
    ground_->setMobile(false);
    world_->addSkeleton(ground_);
  }

  void build_skeleton(DartCharacter& ch, int id) {
    const CharacterModel& cm = ch.model;
    ch.skel = dd::Skeleton::create("character" + std::to_string(id));
    ch.skel->setSelfCollisionCheck(false);
    ch.body.assign(cm.bodies.size(), nullptr);
    ch.last_q.assign(cm.bodies.size(), Quat::Identity());
    ch.joint.assign(cm.joints.size(), nullptr);
    auto props = [&](int i) {
      dd::BodyNode::Properties p;
      p.mName = cm.bodies[i].name;
      // the body frame is the CM frame with the principal axes: the CM at the origin, a diagonal inertia
      const Vec3& I = cm.bodies[i].inertia;
      p.mInertia = dd::Inertia(cm.bodies[i].mass, Eigen::Vector3d::Zero(), Vec3(I).asDiagonal().toDenseMatrix());
      return p;
    };
    {
      dd::FreeJoint::Properties jp;
      jp.mName = "root";
      auto pair = ch.skel->createJointAndBodyNodePair<dd::FreeJoint>(nullptr, jp, props(cm.root));
      ch.body[cm.root] = pair.second;
    }
    for (int j : cm.breadth_first_joints()) {
      const Joint& jt = cm.joints[j];
      dd::BodyNode* parent = ch.body[jt.parent];
      const Eigen::Isometry3d tp = translation(jt.anchor_parent), tc = translation(jt.anchor_child);
      std::pair<dd::Joint*, dd::BodyNode*> made;
      int n = 0, coord[3];
      Vec3 axes[3];
      if (jt.type == JointType::kBall) {
        dd::BallJoint::Properties jp;
        jp.mName = jt.name;
        jp.mT_ParentBodyToJoint = tp;
        jp.mT_ChildBodyToJoint = tc;
        made = ch.skel->createJointAndBodyNodePair<dd::BallJoint>(parent, jp, props(jt.child));
      } else if (jt.type == JointType::kHinge) {
        hinge_chain_layout(jt, cm.quirks, &n, axes, coord);
        dd::RevoluteJoint::Properties jp;
        jp.mName = jt.name;
        jp.mT_ParentBodyToJoint = tp;
        jp.mT_ChildBodyToJoint = tc;
        jp.mAxis = axes[0];
        made = ch.skel->createJointAndBodyNodePair<dd::RevoluteJoint>(parent, jp, props(jt.child));
      } else {
        hinge_chain_layout(jt, cm.quirks, &n, axes, coord);
        dd::UniversalJoint::Properties jp;
        jp.mName = jt.name;
        jp.mT_ParentBodyToJoint = tp;
        jp.mT_ChildBodyToJoint = tc;
        jp.mAxis[0] = axes[0];
        jp.mAxis[1] = axes[1];
        made = ch.skel->createJointAndBodyNodePair<dd::UniversalJoint>(parent, jp, props(jt.child));
      }
      ch.joint[j] = made.first;
      ch.body[jt.child] = made.second;
      const Eigen::Matrix<double, 3, 2> lim = joint_coordinate_limits(cm, j);
      if (jt.type == JointType::kBall) {
        // the original's stops of a ball joint are soft: spring-dampers on its Cardan angles (apply_soft_stops)
        ch.stops.push_back(soft_ball_stops(cm, int(j)));
        continue;
      }
      // hinge and universal stops are hard, as ODE's: DART's joint-limit constraint
      bool any = false;
      for (int k = 0; k < n; ++k) {
        const double lo = lim(coord[k], 0), hi = lim(coord[k], 1);
        if (lo <= -M_PI && hi >= M_PI) continue;  // never binds in ODE's angles: no limit
        made.first->setPositionLowerLimit(size_t(k), lo);
        made.first->setPositionUpperLimit(size_t(k), hi);
        any = true;
      }
      made.first->setLimitEnforcement(any);
    }
    const Ground& g = cm.ground;
    for (size_t i = 0; i < cm.bodies.size(); ++i) {
      const Body& bd = cm.bodies[i];
      const double mu = s_.friction >= 0 ? s_.friction : std::min(bd.friction, g.friction);
      const double e = s_.restitution >= 0 ? s_.restitution : std::min(bd.restitution, g.restitution);
      auto add_shape = [&](dd::ShapePtr shape, const Eigen::Isometry3d& tf) {
        dd::ShapeNode* sn = ch.body[i]->createShapeNodeWith<dd::CollisionAspect, dd::DynamicsAspect>(shape);
        sn->setRelativeTransform(tf);
        sn->getDynamicsAspect()->setFrictionCoeff(mu);
        sn->getDynamicsAspect()->setRestitutionCoeff(e);
      };
      for (const Shape& sh : bd.shapes) {
        Eigen::Isometry3d tf = Eigen::Isometry3d::Identity();
        switch (sh.type) {
          case ShapeType::kCapsule: {
            // DART's FCL detector has no capsule. Against the ground (a plane: only its top face is ever
            // reached) a capsule touches at the bottom of one or both of its end spheres, so the two spheres
            // give its contacts exactly; a cylinder between them would only add duplicate points where it
            // meets them, which make the contact LCP singular
            add_shape(std::make_shared<dd::SphereShape>(sh.radius), translation(sh.p1));
            add_shape(std::make_shared<dd::SphereShape>(sh.radius), translation(sh.p2));
            break;
          }
          case ShapeType::kBox:
            tf.translation() = sh.center;
            add_shape(std::make_shared<dd::BoxShape>(sh.size), tf);
            break;
          case ShapeType::kSphere:
            tf.translation() = sh.center;
            add_shape(std::make_shared<dd::SphereShape>(sh.radius), tf);
            break;
        }
      }
    }
    // the character's figures exactly
    for (size_t i = 0; i < cm.bodies.size(); ++i) {
      const dd::Inertia& in = ch.body[i]->getInertia();
      if (std::abs(in.getMass() - cm.bodies[i].mass) > 1e-12 || in.getLocalCOM().norm() != 0)
        throw std::runtime_error("dart: the skeleton differs from the character description: " + cm.bodies[i].name);
    }
  }

  /// The original's soft Euler-motor stops: per Cardan coordinate phi_k about its world axis u_k (swing1 in
  /// the parent, swing2 after phi0, twist in the child), beyond a stop a torque k (stop - phi_k) - c phi_k'
  /// with k = ERP/(dt CFM), c = (1 - ERP)/CFM along the coordinate's gradient, pushing back, never pulling;
  /// +tau on the child, -tau on the parent (the mujoco adapter's stops, the same formulas).
  void apply_soft_stops(DartCharacter& ch, double dt) {
    for (const SoftStops& st : ch.stops) {
      const Joint& jt = ch.model.joints[st.joint];
      dd::BodyNode* bp = ch.body[jt.parent];
      dd::BodyNode* bc = ch.body[jt.child];
      const Quat qp = orientation(ch, size_t(jt.parent)), qc = orientation(ch, size_t(jt.child));
      const Vec3 w_rel = bc->getAngularVelocity() - bp->getAngularVelocity();
      Vec3 tau;
      if (!soft_ball_stop_torque(ch.model, st, qp, qc, w_rel, dt, /*nearest_branch=*/true, /*gradient=*/true, &tau))
        continue;
      bc->addExtTorque(tau, false);
      bp->addExtTorque(-tau, false);
    }
  }

  /// The drive's law along each dof k (u_k: column k of the joint's relative Jacobian, angular part, child
  /// frame): the spring K_k = u_k.(kp u_k) with the rest position q_k + u_k.(kp e) / K_k, so DART's spring
  /// -K (q + h qdot - q_rest) = u_k.(kp e) - K h qdot at the step's start (e the law's rotation vector of
  /// q_r* target: DART's own error for a ball joint, q_rest - q in its rotation-vector coordinates, is not it),
  /// the damping D_k = u_k.(kd u_k); the joint force carries u_k.(kd v*) and the damping between dofs, explicitly.
  /// A dof whose whole torque at the step's start exceeds its limit gets that torque clamped, explicitly.
  void apply_drives(DartCharacter& ch) {
    for (size_t j = 0; j < ch.model.joints.size(); ++j) {
      const JointDrive& d = ch.drives[j];
      if (!d.active) continue;
      const Joint& jt = ch.model.joints[j];
      dd::Joint* dj = ch.joint[j];
      const Quat qp(ch.body[jt.parent]->getWorldTransform().linear());
      const Quat qc(ch.body[jt.child]->getWorldTransform().linear());
      const Vec3 e = joint_drive_error(qp, qc, d.target);
      const int n = int(dj->getNumDofs());
      const dart::math::Jacobian J = dj->getRelativeJacobian();
      for (int k = 0; k < n; ++k) {
        const Vec3 u = J.col(k).head<3>();
        double K = joint_drive_gain(d.kp, u), D = joint_drive_gain(d.kd, u);
        const double spring = u.dot(d.kp.cwiseProduct(e));
        double f = u.dot(d.kd.cwiseProduct(d.target_velocity));
        for (int l = 0; l < n; ++l)
          if (l != k) f -= u.dot(d.kd.cwiseProduct(Vec3(J.col(l).head<3>()))) * dj->getVelocity(size_t(l));
        const double whole = spring + f - D * dj->getVelocity(size_t(k));
        const double limit = joint_drive_limit(d.torque_limit, u);
        double rest = dj->getPosition(size_t(k));
        if (std::abs(whole) > limit) {
          f = std::clamp(whole, -limit, limit);
          K = D = 0;
        } else if (K > 0) {
          rest += spring / K;
        } else {
          f += spring;
        }
        dj->setSpringStiffness(size_t(k), K);
        dj->setRestPosition(size_t(k), rest);
        dj->setDampingCoefficient(size_t(k), D);
        dj->setForce(size_t(k), f);
      }
    }
  }

  void drives_off(DartCharacter& ch) {
    for (size_t j = 0; j < ch.model.joints.size(); ++j) {
      if (!ch.drives[j].active) continue;
      dd::Joint* dj = ch.joint[j];
      for (size_t k = 0; k < dj->getNumDofs(); ++k) {
        dj->setSpringStiffness(k, 0);
        dj->setRestPosition(k, 0);
        dj->setDampingCoefficient(k, 0);
      }
    }
    ch.driven = false;
  }

  /// DART keeps rotation matrices, and the quaternion of one has either sign. ODE integrates its quaternions
  /// continuously, and the joint angles read from q_p* q_c depend on the sign: each body's quaternion is kept
  /// in the hemisphere of the one last read or set.
  static Quat orientation(const DartCharacter& ch, size_t i) {
    Quat q(ch.body[i]->getWorldTransform().linear());
    if (q.coeffs().dot(ch.last_q[i].coeffs()) < 0) q.coeffs() = -q.coeffs();
    ch.last_q[i] = q;
    return q;
  }

  void read_contacts() {
    for (DartCharacter& ch : chars_) ch.contacts.clear();
    const dl::CollisionResult& res = world_->getLastCollisionResult();
    for (size_t i = 0; i < res.getNumContacts(); ++i) {
      const dl::Contact& con = res.getContact(i);
      const dd::BodyNode* b1 = con.collisionObject1->getShapeFrame()->asShapeNode()->getBodyNodePtr().get();
      const dd::BodyNode* b2 = con.collisionObject2->getShapeFrame()->asShapeNode()->getBodyNodePtr().get();
      // the solver's force acts on the first object's body, its opposite on the second's
      auto it = body_of_.find(b1);
      Vec3 f = con.force;
      // two characters of a shared world touching: not a ground contact
      if (it != body_of_.end() && body_of_.count(b2)) continue;
      if (it == body_of_.end()) {
        it = body_of_.find(b2);
        f = -f;
        if (it == body_of_.end()) continue;
      }
      chars_[it->second.first].contacts.push_back({it->second.second, con.point, f});
    }
  }

  void check_state(const DartCharacter& ch) {
    // dof by dof: Skeleton::getPositions() returns a new vector
    bool finite = true;
    for (size_t i = 0, n = ch.skel->getNumDofs(); i < n; ++i) {
      const dd::DegreeOfFreedom* d = ch.skel->getDof(i);
      finite = finite && std::isfinite(d->getPosition()) && std::isfinite(d->getVelocity());
    }
    if (!finite) {
      unusable_ = "DART state is not finite";
      throw SimulationDiverged(unusable_);
    }
  }

  void check_usable() const {
    if (!unusable_.empty()) throw std::runtime_error("the dart engine is unusable after an earlier failure: " + unusable_);
  }

  DartCharacter& at(int c) {
    return character_record(chars_, c);
  }
  const DartCharacter& at(int c) const {
    return character_record(chars_, c);
  }

  static constexpr double kGroundSize = 1000.0, kGroundThickness = 1.0;

  DartSettings s_;
  EngineInfo info_;
  double dt_ = 0.0005;
  dart::simulation::WorldPtr world_;
  dd::SkeletonPtr ground_;
  Terrain terrain_;
  std::vector<DartCharacter> chars_;
  std::unordered_map<const dd::BodyNode*, std::pair<int, int>> body_of_;
  std::string unusable_;
};

}  // namespace

EngineDescription describe_dart_engine() {
  EngineDescription d;
  d.name = "dart";
  d.library = dart_library();
  d.solver = "Dantzig boxed LCP (PGS fallback), FCL collision (by default)";
  d.options = dart_options().specs();
  d.profile_entry_points = {"dart::simulation::World::step"};
  d.create = [](const OptionMap& o) -> std::unique_ptr<Engine> { return std::make_unique<DartEngine>(o); };
  return d;
}

}  // namespace locotest
