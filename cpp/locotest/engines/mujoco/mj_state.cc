#include "locotest/engines/mujoco/mj_state.h"

#include <Eigen/SVD>

#include "locotest/core/joint_coordinates.h"

namespace locotest::mj {

void write_state(mjModel* m, mjData* d, const MjCharacter& ch, const BodyState* in) {
  const CharacterModel& cm = ch.model;
  const BodyState& r = in[cm.root];
  const Quat qr = r.orientation.normalized();
  if (ch.fixed) {
    const int b = ch.body[cm.root];
    for (int k = 0; k < 3; ++k) m->body_pos[3 * b + k] = r.position[k];
    m->body_quat[4 * b] = qr.w();
    m->body_quat[4 * b + 1] = qr.x();
    m->body_quat[4 * b + 2] = qr.y();
    m->body_quat[4 * b + 3] = qr.z();
  } else {
    mjtNum* q = d->qpos + ch.root_qpos;
    mjtNum* v = d->qvel + ch.root_dof;
    const Vec3 w_local = rotate_inv(qr, r.angular_velocity);
    for (int k = 0; k < 3; ++k) {
      q[k] = r.position[k];
      v[k] = r.velocity[k];        // free joint: linear velocity of the body origin (= CM), world frame
      v[3 + k] = w_local[k];       // angular velocity in the body frame
    }
    q[3] = qr.w();
    q[4] = qr.x();
    q[5] = qr.y();
    q[6] = qr.z();
  }
  for (size_t j = 0; j < cm.joints.size(); ++j) {
    const Joint& jt = cm.joints[j];
    const HingeChain& hc = ch.joints[j];
    const Quat qp = in[jt.parent].orientation.normalized(), qc = in[jt.child].orientation.normalized();
    if (hc.ball_qpos >= 0) {
      // ball joint: qpos is the child's rotation in the parent, qvel its angular velocity in the child frame
      const Quat q_rel = (qp.conjugate() * qc).normalized();
      const Vec3 w_c = rotate_inv(qc, in[jt.child].angular_velocity - in[jt.parent].angular_velocity);
      mjtNum* q = d->qpos + hc.ball_qpos;
      q[0] = q_rel.w();
      q[1] = q_rel.x();
      q[2] = q_rel.y();
      q[3] = q_rel.z();
      for (int k = 0; k < 3; ++k) d->qvel[hc.ball_dof + k] = w_c[k];
      continue;
    }
    const Vec3 coords = joint_coordinates(cm, int(j), qp, qc);
    int n = 0, coord[3];
    Vec3 axes[3];
    hinge_chain_layout(jt, cm.quirks, &n, axes, coord);
    // relative angular velocity in the parent frame = sum of hinge rates times their current axes
    const Vec3 w_rel = rotate_inv(qp, in[jt.child].angular_velocity - in[jt.parent].angular_velocity);
    Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
    Quat acc = Quat::Identity();
    for (int k = 0; k < n; ++k) {
      const double angle = coords[coord[k]];
      d->qpos[hc.qpos[k]] = angle;
      J.col(k) = rotate(acc, axes[k]);
      acc = acc * axis_angle(angle, axes[k]);
    }
    if (n == 1) {
      d->qvel[hc.dof[0]] = J.col(0).dot(w_rel);
    } else {
      // least squares: a state off the joint's reachable velocities keeps its nearest part
      // unused columns are zero and get zero rates
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
      const Vec3 rates = svd.solve(w_rel);
      for (int k = 0; k < n; ++k) d->qvel[hc.dof[k]] = rates[k];
    }
  }
}

void read_bodies(const mjModel* m, const mjData* d, const MjCharacter& ch, BodyState* out) {
  for (size_t i = 0; i < ch.body.size(); ++i) {
    const int b = ch.body[i];
    const mjtNum* p = d->xipos + 3 * b;
    const mjtNum* q = d->xquat + 4 * b;
    mjtNum v[6];
    // world-oriented 6D velocity at the body's CM (rot:lin)
    mj_objectVelocity(m, d, mjOBJ_BODY, b, v, 0);
    out[i].position = Vec3(p[0], p[1], p[2]);
    out[i].orientation = Quat(q[0], q[1], q[2], q[3]);
    out[i].velocity = Vec3(v[3], v[4], v[5]);
    out[i].angular_velocity = Vec3(v[0], v[1], v[2]);
  }
}

void read_contacts(const mjModel* m, const mjData* d, const std::vector<int>& geom_char,
                   const std::vector<int>& geom_body, std::vector<MjCharacter>& chars) {
  for (MjCharacter& ch : chars) ch.contacts.clear();
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& con = d->contact[i];
    if (con.exclude != 0 || con.efc_address < 0) continue;
    const int g0 = con.geom[0], g1 = con.geom[1];
    const int c0 = g0 >= 0 ? geom_char[g0] : -1, c1 = g1 >= 0 ? geom_char[g1] : -1;
    if ((c0 >= 0) == (c1 >= 0)) continue;
    mjtNum f[6];
    mj_contactForce(m, d, i, f);
    // the contact-frame force acts on geom[1]; frame rows are the normal and the two tangents
    Vec3 fw = Vec3::Zero();
    for (int r = 0; r < 3; ++r)
      for (int a = 0; a < 3; ++a) fw[a] += f[r] * con.frame[3 * r + a];
    int ch = c1, body = geom_body[g1 >= 0 ? g1 : 0];
    if (c0 >= 0) {
      fw = -fw;
      ch = c0;
      body = geom_body[g0];
    }
    chars[ch].contacts.push_back({body, Vec3(con.pos[0], con.pos[1], con.pos[2]), fw});
  }
}

}  // namespace locotest::mj
