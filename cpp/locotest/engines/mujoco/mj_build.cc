#include "locotest/engines/mujoco/mj_build.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "locotest/core/joint_coordinates.h"
#include "locotest/engines/mujoco/mj_stops.h"

namespace locotest::mj {
namespace {

double body_friction(const MjSettings& s, const Body& b, const Ground& g) {
  return s.friction >= 0 ? s.friction : std::min(b.friction, g.friction);
}

}  // namespace

mjtSize arena_bytes(const std::vector<MjCharacter>& chars, const MjSettings& s) {
  // the arena holds one step's contacts, constraint rows and solver stack. Measured peaks (Newton): 37 KB
  // for a walk, 53 KB for a ragdoll on the ground (13 contacts, 55 rows); in one shared world 1.0 MB for 30
  // characters, 10 MB for 100 and 41 MB for 200, about 0.75 byte per dof squared; PGS adds its row matrix
  // (85 KB for one fallen character). Every geom of one character on the ground at 4 contacts is about
  // 250 KB. So: 512 KB for one character (a crowd of worlds stays under 1 MB per character, `locotest bench
  // --memory`), a term in the dofs squared for shared worlds, 256 KB more per character for PGS. Running out
  // throws; it never changes a step.
  mjtSize dofs = 0;
  for (const MjCharacter& c : chars) dofs += 6 + 3 * mjtSize(c.model.joints.size());  // ball joints at most
  const mjtSize n = mjtSize(chars.size());
  return mjtSize(128 << 10) + n * mjtSize(384 << 10) + dofs * dofs + (s.solver == "pgs" ? n * mjtSize(256 << 10) : 0);
}

void build_spec(mjSpec* spec, const std::vector<MjCharacter>& chars, const Terrain& terrain, const MjSettings& s,
                double dt, const std::vector<std::vector<BodyState>>& states, std::vector<Built>* built) {
  mjsCompiler& cc = spec->compiler;
  cc.degree = 0;  // radians
  cc.autolimits = 0;
  cc.inertiafromgeom = mjINERTIAFROMGEOM_FALSE;  // inertia exactly as the character gives it
  cc.boundmass = 0;
  cc.boundinertia = 0;
  // settotalmass (deprecated in MuJoCo 4) keeps its default, off: verify_model() checks every mass
  cc.balanceinertia = 0;
  cc.fusestatic = 0;
  cc.alignfree = 0;
  mjOption& op = spec->option;
  op.timestep = dt;
  op.gravity[0] = 0;
  op.gravity[1] = s.gravity;  // y is up
  op.gravity[2] = 0;
  op.integrator = s.integrator == "euler"      ? mjINT_EULER
                  : s.integrator == "implicit" ? mjINT_IMPLICIT
                  : s.integrator == "rk4"      ? mjINT_RK4
                                                : mjINT_IMPLICITFAST;
  op.solver = s.solver == "newton" ? mjSOL_NEWTON : s.solver == "cg" ? mjSOL_CG : mjSOL_PGS;
  op.cone = s.cone == "pyramidal" ? mjCONE_PYRAMIDAL : mjCONE_ELLIPTIC;
  op.iterations = int(s.iterations);
  op.ls_iterations = int(s.ls_iterations);
  op.tolerance = s.tolerance;
  // a blow-up must be seen, not silently reset
  op.disableflags |= mjDSBL_AUTORESET;
  spec->memory = arena_bytes(chars, s);

  mjsBody* world = mjs_findBody(spec, "world");
  const Ground& ground = chars.front().model.ground;
  mjsGeom* plane = mjs_addGeom(world, nullptr);
  plane->type = mjGEOM_PLANE;
  plane->size[0] = plane->size[1] = 0;  // infinite
  plane->size[2] = 1;
  // MuJoCo planes face +z: turn +z onto +y
  plane->quat[0] = std::sqrt(0.5);
  plane->quat[1] = -std::sqrt(0.5);
  plane->quat[2] = plane->quat[3] = 0;
  // ground: contype 2, affinity 1; character geoms: contype 1, affinity 2 -> only character-ground pairs; with
  // several characters their geoms take affinity 3 as well (character-character pairs), and every pair of
  // bodies of one character is excluded (no self-collision)
  const bool crowd = chars.size() > 1;
  plane->contype = 2;
  plane->conaffinity = 1;
  plane->condim = 3;
  plane->priority = 0;
  plane->friction[0] = ground.friction;
  mjs_setName(plane->element, "ground");
  if (terrain.ground_height != 0.0) plane->pos[1] = terrain.ground_height;
  // terrain pieces: static geoms of the world body with the ground's collision classes and friction
  auto add_static = [&](mjtGeom type, const Vec3& pos, const Quat& q, const Vec3& half) {
    mjsGeom* t = mjs_addGeom(world, nullptr);
    t->type = type;
    for (int k = 0; k < 3; ++k) {
      t->pos[k] = pos[k];
      t->size[k] = half[k];
    }
    t->quat[0] = q.w();
    t->quat[1] = q.x();
    t->quat[2] = q.y();
    t->quat[3] = q.z();
    t->contype = plane->contype;
    t->conaffinity = plane->conaffinity;
    t->condim = plane->condim;
    t->priority = plane->priority;
    t->friction[0] = ground.friction;
  };
  for (const TerrainBox& b : terrain.boxes) add_static(mjGEOM_BOX, b.center, b.orientation, 0.5 * b.size);
  // a MuJoCo plane faces +z: turn +z onto the normal
  for (const TerrainPlane& p : terrain.planes)
    add_static(mjGEOM_PLANE, p.point, Quat::FromTwoVectors(Vec3::UnitZ(), p.normal), Vec3(0, 0, 1));

  std::vector<Built>& out = *built;
  out.assign(chars.size(), Built{});
  for (size_t c = 0; c < chars.size(); ++c) {
    const MjCharacter& ch = chars[c];
    const CharacterModel& cm = ch.model;
    Built& b = out[c];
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
      const double mu = body_friction(s, bd, cm.ground);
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
        g->conaffinity = crowd ? 3 : 2;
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
      hinge_chain_layout(jt, cm.quirks, &n, axes, coord);
      Eigen::Matrix<double, 3, 2> lim = joint_coordinate_limits(cm, j);
      if (jt.type == JointType::kBall && s.ball_joint == "ball") {
        // the stops act as ODE's Euler-motor stops do, as torques (apply_soft_stops)
        mjsJoint* h = mjs_addJoint(mb, nullptr);
        h->type = mjJNT_BALL;
        mjs_setName(h->element, (prefix + jt.name).c_str());
        for (int a = 0; a < 3; ++a) h->pos[a] = jt.anchor_child[a];
        h->armature = s.armature;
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
        h->armature = s.armature;
        const double lo = lim(coord[k], 0), hi = lim(coord[k], 1);
        // a stop beyond +-pi on both sides never binds in ODE's Euler angles: no limit
        const bool unlimited = lo <= -M_PI && hi >= M_PI;
        const bool soft = jt.type == JointType::kBall;
        if (!unlimited && !soft) {
          h->limited = mjLIMITED_TRUE;
          h->range[0] = lo;
          h->range[1] = hi;
          h->solref_limit[0] = s.limit_timeconst;
          h->solref_limit[1] = s.limit_dampratio;
          h->solimp_limit[0] = s.limit_dmin;
          h->solimp_limit[1] = s.limit_dmax;
          h->solimp_limit[2] = s.limit_width;
        } else {
          h->limited = mjLIMITED_FALSE;
        }
        b.joints[j][k] = h;
      }
    }
    if (crowd) {
      for (size_t i = 0; i < cm.bodies.size(); ++i)
        for (size_t k = i + 1; k < cm.bodies.size(); ++k) {
          mjsExclude* ex = mjs_addExclude(spec);
          mjs_setString(ex->bodyname1, (prefix + cm.bodies[i].name).c_str());
          mjs_setString(ex->bodyname2, (prefix + cm.bodies[k].name).c_str());
        }
    }
  }
}

void assign_ids(const mjModel* m, const std::vector<Built>& built, const MjSettings& s,
                std::vector<MjCharacter>& chars, std::vector<int>* geom_char, std::vector<int>* geom_body) {
  // ids of the compiled objects
  geom_char->assign(size_t(m->ngeom), -1);
  geom_body->assign(size_t(m->ngeom), -1);
  for (size_t c = 0; c < chars.size(); ++c) {
    MjCharacter& ch = chars[c];
    const CharacterModel& cm = ch.model;
    const Built& b = built[c];
    ch.body.assign(cm.bodies.size(), -1);
    for (size_t i = 0; i < cm.bodies.size(); ++i) ch.body[i] = mjs_getId(b.bodies[i]->element);
    ch.root_qpos = ch.root_dof = -1;
    if (b.root_joint) {
      const int jid = mjs_getId(b.root_joint->element);
      ch.root_qpos = m->jnt_qposadr[jid];
      ch.root_dof = m->jnt_dofadr[jid];
    }
    ch.joints.assign(cm.joints.size(), HingeChain{});
    ch.stops.clear();
    for (size_t j = 0; j < cm.joints.size(); ++j) {
      const Joint& jt = cm.joints[j];
      HingeChain& hc = ch.joints[j];
      int coord[3];
      hinge_chain_layout(jt, cm.quirks, &hc.n, hc.axis, coord);
      if (jt.type == JointType::kBall) ch.stops.push_back(soft_ball_stops(cm, int(j)));
      if (jt.type == JointType::kBall && s.ball_joint == "ball") {
        const int jid = mjs_getId(b.joints[j][0]->element);
        hc.n = 0;
        hc.ball_qpos = m->jnt_qposadr[jid];
        hc.ball_dof = m->jnt_dofadr[jid];
        continue;
      }
      for (int k = 0; k < hc.n; ++k) {
        const int jid = mjs_getId(b.joints[j][k]->element);
        hc.qpos[k] = m->jnt_qposadr[jid];
        hc.dof[k] = m->jnt_dofadr[jid];
      }
    }
    for (const auto& g : b.geoms) {
      const int gid = mjs_getId(g.first->element);
      (*geom_char)[gid] = int(c);
      (*geom_body)[gid] = g.second;
    }
    ch.contacts.reserve(b.geoms.size() * 8);
  }
}

void verify_model(const mjModel* m, const std::vector<MjCharacter>& chars) {
  auto fail_check = [](const std::string& what) {
    throw std::runtime_error("mujoco: the compiled model differs from the character description: " + what);
  };
  for (const MjCharacter& ch : chars) {
    const CharacterModel& cm = ch.model;
    for (size_t i = 0; i < cm.bodies.size(); ++i) {
      const Body& bd = cm.bodies[i];
      const int b = ch.body[i];
      if (std::abs(m->body_mass[b] - bd.mass) > 1e-9) fail_check("mass of " + bd.name);
      for (int k = 0; k < 3; ++k) {
        if (std::abs(m->body_inertia[3 * b + k] - bd.inertia[k]) > 1e-9) fail_check("inertia of " + bd.name);
        if (m->body_ipos[3 * b + k] != 0) fail_check("CM offset of " + bd.name);
      }
      if (m->body_iquat[4 * b] != 1) fail_check("inertia frame of " + bd.name);
    }
    for (size_t j = 0; j < cm.joints.size(); ++j) {
      const Joint& jt = cm.joints[j];
      const HingeChain& hc = ch.joints[j];
      if (hc.ball_dof >= 0) {
        int jid = -1;
        for (int q = 0; q < m->njnt; ++q)
          if (m->jnt_dofadr[q] == hc.ball_dof) jid = q;
        if (jid < 0 || m->jnt_type[jid] != mjJNT_BALL || m->jnt_bodyid[jid] != ch.body[jt.child])
          fail_check("joint layout of " + jt.name);
        for (int a = 0; a < 3; ++a)
          if (std::abs(m->jnt_pos[3 * jid + a] - jt.anchor_child[a]) > 1e-9) fail_check("anchor of " + jt.name);
        continue;
      }
      const int expect = jt.type == JointType::kHinge ? 1 : jt.type == JointType::kUniversal ? 2 : 3;
      if (hc.n != expect) fail_check("hinge count of " + jt.name);
      for (int k = 0; k < hc.n; ++k) {
        // the joint's hinges sit in the child body, in chain order
        int jid = -1;
        for (int q = 0; q < m->njnt; ++q)
          if (m->jnt_dofadr[q] == hc.dof[k]) jid = q;
        if (jid < 0 || m->jnt_type[jid] != mjJNT_HINGE || m->jnt_bodyid[jid] != ch.body[jt.child])
          fail_check("joint layout of " + jt.name);
        for (int a = 0; a < 3; ++a) {
          if (std::abs(m->jnt_axis[3 * jid + a] - hc.axis[k][a]) > 1e-9) fail_check("axis of " + jt.name);
          if (std::abs(m->jnt_pos[3 * jid + a] - jt.anchor_child[a]) > 1e-9) fail_check("anchor of " + jt.name);
        }
      }
    }
  }
}

}  // namespace locotest::mj
