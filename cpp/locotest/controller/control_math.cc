#include "locotest/controller/control_math.h"

#include <algorithm>
#include <cmath>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace locotest {
namespace {

constexpr double kIkReach = 0.993;  // the leg never stretches beyond 99.3 % of its length
constexpr double kIpGainCoronal = 1.3, kIpGainSagittal = 1.1;

double angle_between(const Vec3& a, const Vec3& b) {
  const double n = a.norm() * b.norm();
  if (!(n > 0.0)) return 0.0;
  return std::acos(clampd(a.dot(b) / n, -1.0, 1.0));
}

// 2 asin(l) / l, the rotation angle per unit of |vec(q)|: the Maclaurin series of asin(l) / l for small l
// (every joint that tracks its target; through l^12 the error is below one ulp for l < 0.05), asin beyond
constexpr double kSeriesBelow = 0.05;
double angle_per_sine(double l) {
  if (l < kSeriesBelow) {
    const double x = l * l;
    return 2.0 * (1.0 + x * (1.0 / 6 + x * (3.0 / 40 + x * (5.0 / 112 + x * (35.0 / 1152 + x * (63.0 / 2816 +
                                                                                               x * (231.0 / 13312)))))));
  }
  return 2.0 * std::asin(l) / l;
}

}  // namespace

Vec3 pd_torque_child(const Quat& q_r, const Quat& q_d, const Vec3& omega_r, const Vec3& omega_d, const PdGains& g,
                     double strength, Quat* q_err_out) {
  const Quat q_e = q_r.conjugate() * q_d;
  if (q_err_out) *q_err_out = q_e;
  const Vec3 v_e = q_e.vec();
  const double len = v_e.norm();
  Vec3 tc = g.kd * (omega_r - omega_d);
  if (len >= 1e-10) {
    // the short way round: flip with the sign of the scalar part (sgn(0) = +1); the rotation vector of
    // q_e is already in the child frame
    const double lambda = std::min(len, 1.0);
    tc -= (g.kp * (q_e.w() < 0.0 ? -1.0 : 1.0) * angle_per_sine(lambda)) * v_e;
  }
  for (int i = 0; i < 3; ++i) {
    const double lim = g.scale[i] * g.torque_limit;
    tc[i] = clampd(g.scale[i] * (strength * tc[i]), -lim, lim);
  }
  return tc;
}

JointBatch::JointBatch(const std::vector<PdGains>& gains, const std::vector<Vec3>& anchors)
    : n_(int(gains.size())), pairs_((gains.size() + 1) / 2) {
  for (JointPair& p : pairs_) p = JointPair{};  // an unused lane holds zeros: zero torques, never read
  for (int j = 0; j < n_; ++j) {
    const PdGains& g = gains[size_t(j)];
    JointPair& p = pair(j);
    const int l = j & 1;
    p.kp[l] = g.kp;
    p.kd[l] = g.kd;
    p.sx[l] = g.scale.x(), p.sy[l] = g.scale.y(), p.sz[l] = g.scale.z();
    p.lx[l] = g.scale.x() * g.torque_limit;
    p.ly[l] = g.scale.y() * g.torque_limit;
    p.lz[l] = g.scale.z() * g.torque_limit;
    const Vec3& a = anchors[size_t(j)];
    p.ax[l] = a.x(), p.ay[l] = a.y(), p.az[l] = a.z();
  }
}

namespace {

// Two doubles, one per lane of a JointPair: SSE2 where the compiler targets it (every x86-64), else two scalars.
// Each lane sees the same IEEE operations either way, so both give the same bits.
#if defined(__SSE2__)
struct V2 {
  __m128d v;
};
inline V2 load(const double* p) { return {_mm_loadu_pd(p)}; }
inline void store(double* p, V2 a) { _mm_storeu_pd(p, a.v); }
inline V2 splat(double x) { return {_mm_set1_pd(x)}; }
inline V2 operator+(V2 a, V2 b) { return {_mm_add_pd(a.v, b.v)}; }
inline V2 operator-(V2 a, V2 b) { return {_mm_sub_pd(a.v, b.v)}; }
inline V2 operator*(V2 a, V2 b) { return {_mm_mul_pd(a.v, b.v)}; }
inline V2 operator/(V2 a, V2 b) { return {_mm_div_pd(a.v, b.v)}; }
inline V2 operator-(V2 a) { return {_mm_xor_pd(a.v, _mm_set1_pd(-0.0))}; }
// std::min(a, b) is b < a ? b : a, as minpd(b, a); std::max(a, b) is a < b ? b : a, as maxpd(b, a)
inline V2 vmin(V2 a, V2 b) { return {_mm_min_pd(b.v, a.v)}; }
inline V2 vmax(V2 a, V2 b) { return {_mm_max_pd(b.v, a.v)}; }
// x where c > 0 (a NaN c is not), else +0
inline V2 keep_where_positive(V2 x, V2 c) { return {_mm_and_pd(_mm_cmpgt_pd(c.v, _mm_setzero_pd()), x.v)}; }
// clampd(x, lo, hi) = min(max(x, lo), hi): maxpd(lo, x) is x < lo ? lo : x, minpd(hi, y) is hi < y ? hi : y
inline V2 clamp(V2 x, V2 lo, V2 hi) { return {_mm_min_pd(hi.v, _mm_max_pd(lo.v, x.v))}; }
inline V2 make(double a, double b) { return {_mm_set_pd(b, a)}; }
inline double lane(V2 a, int i) {
  double d[2];
  _mm_storeu_pd(d, a.v);
  return d[i];
}
inline V2 vsqrt(V2 a) { return {_mm_sqrt_pd(a.v)}; }
// std::min(x, 1.0) is 1.0 < x ? 1.0 : x, as minpd(1, x)
inline V2 min_one(V2 x) { return {_mm_min_pd(_mm_set1_pd(1.0), x.v)}; }
inline bool any_at_least(V2 x, double t) { return _mm_movemask_pd(_mm_cmpge_pd(x.v, _mm_set1_pd(t))) != 0; }
// x < 0 ? -1 : 1 per lane
inline V2 sign_of(V2 x) {
  const __m128d neg = _mm_cmplt_pd(x.v, _mm_setzero_pd());
  return {_mm_or_pd(_mm_and_pd(neg, _mm_set1_pd(-0.0)), _mm_set1_pd(1.0))};
}
// x where c >= t, else +0
inline V2 keep_where_at_least(V2 x, V2 c, double t) { return {_mm_and_pd(_mm_cmpge_pd(c.v, _mm_set1_pd(t)), x.v)}; }
#else
struct V2 {
  double a, b;
};
inline V2 load(const double* p) { return {p[0], p[1]}; }
inline void store(double* p, V2 x) { p[0] = x.a, p[1] = x.b; }
inline V2 splat(double x) { return {x, x}; }
inline V2 operator+(V2 x, V2 y) { return {x.a + y.a, x.b + y.b}; }
inline V2 operator-(V2 x, V2 y) { return {x.a - y.a, x.b - y.b}; }
inline V2 operator*(V2 x, V2 y) { return {x.a * y.a, x.b * y.b}; }
inline V2 operator/(V2 x, V2 y) { return {x.a / y.a, x.b / y.b}; }
inline V2 operator-(V2 x) { return {-x.a, -x.b}; }
inline V2 vmin(V2 x, V2 y) { return {std::min(x.a, y.a), std::min(x.b, y.b)}; }
inline V2 vmax(V2 x, V2 y) { return {std::max(x.a, y.a), std::max(x.b, y.b)}; }
inline V2 keep_where_positive(V2 x, V2 c) { return {c.a > 0.0 ? x.a : 0.0, c.b > 0.0 ? x.b : 0.0}; }
inline V2 clamp(V2 x, V2 lo, V2 hi) { return {clampd(x.a, lo.a, hi.a), clampd(x.b, lo.b, hi.b)}; }
inline V2 make(double a, double b) { return {a, b}; }
inline double lane(V2 x, int i) { return i == 0 ? x.a : x.b; }
inline V2 vsqrt(V2 x) { return {std::sqrt(x.a), std::sqrt(x.b)}; }
inline V2 min_one(V2 x) { return {std::min(x.a, 1.0), std::min(x.b, 1.0)}; }
inline bool any_at_least(V2 x, double t) { return x.a >= t || x.b >= t; }
inline V2 sign_of(V2 x) { return {x.a < 0.0 ? -1.0 : 1.0, x.b < 0.0 ? -1.0 : 1.0}; }
inline V2 keep_where_at_least(V2 x, V2 c, double t) { return {c.a >= t ? x.a : 0.0, c.b >= t ? x.b : 0.0}; }
#endif
inline V2 with_lane(V2 x, int i, double value) { return i == 0 ? make(value, lane(x, 1)) : make(lane(x, 0), value); }

// three-vectors of two lanes
struct V3x2 {
  V2 x, y, z;
};
inline V3x2 splat3(const Vec3& v) { return {splat(v.x()), splat(v.y()), splat(v.z())}; }
inline V3x2 operator+(const V3x2& a, const V3x2& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3x2 operator-(const V3x2& a, const V3x2& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3x2 operator*(V2 s, const V3x2& a) { return {s * a.x, s * a.y, s * a.z}; }
inline V2 dot(const V3x2& a, const V3x2& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3x2 cross(const V3x2& a, const V3x2& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline Vec3 lane3(const V3x2& a, int i) { return Vec3(lane(a.x, i), lane(a.y, i), lane(a.z, i)); }
// v / |v|, or zero where |v| is zero
inline V3x2 unit_or_zero2(const V3x2& v) {
  const V2 n = vsqrt(dot(v, v));
  return {keep_where_positive(v.x / n, n), keep_where_positive(v.y / n, n), keep_where_positive(v.z / n, n)};
}
struct Q2 {
  V2 w, x, y, z;
};
inline void set_lane(Q2* q, int i, const Quat& v) {
  q->w = with_lane(q->w, i, v.w()), q->x = with_lane(q->x, i, v.x());
  q->y = with_lane(q->y, i, v.y()), q->z = with_lane(q->z, i, v.z());
}
inline Quat lane4(const Q2& q, int i) { return Quat(lane(q.w, i), lane(q.x, i), lane(q.y, i), lane(q.z, i)); }

// The law for both lanes of a pair: q_r = q_p* q_c, q_e = q_r* q_d (Hamilton products written out), the
// proportional factor, then the child-frame torque kd (omega_r - omega_d) - factor vec(q_e), scaled, clamped
// and turned to the world
inline void pd_law(JointPair& p) {
  const V2 aw = load(p.pw), ax = -load(p.px), ay = -load(p.py), az = -load(p.pz);
  const V2 qw = load(p.cw), qx = load(p.cx), qy = load(p.cy), qz = load(p.cz);
  const V2 rw = aw * qw - ax * qx - ay * qy - az * qz;
  const V2 rx = aw * qx + ax * qw + ay * qz - az * qy;
  const V2 ry = aw * qy - ax * qz + ay * qw + az * qx;
  const V2 rz = aw * qz + ax * qy - ay * qx + az * qw;
  store(p.rw, rw), store(p.rx, rx), store(p.ry, ry), store(p.rz, rz);
  const V2 uw = load(p.dw), ux = load(p.dx), uy = load(p.dy), uz = load(p.dz);
  const V2 ew = rw * uw + rx * ux + ry * uy + rz * uz;
  const V2 ex = rw * ux - rx * uw - ry * uz + rz * uy;
  const V2 ey = rw * uy + rx * uz - ry * uw - rz * ux;
  const V2 ez = rw * uz - rx * uy + ry * ux - rz * uw;
  store(p.ew, ew), store(p.ex, ex), store(p.ey, ey), store(p.ez, ez);

  // kp, the short way round (sgn(0) = +1), 2 asin(l) / l of l = min(|vec(q_e)|, 1); zero below 1e-10
  const V2 len = vsqrt(ex * ex + ey * ey + ez * ez);
  const V2 l = min_one(len);
  V2 per_sine;
  if (any_at_least(l, kSeriesBelow)) {
    per_sine = make(angle_per_sine(lane(l, 0)), angle_per_sine(lane(l, 1)));
  } else {
    const V2 x = l * l;
    per_sine = splat(2.0) * (splat(1.0) + x * (splat(1.0 / 6) + x * (splat(3.0 / 40) + x * (splat(5.0 / 112) +
               x * (splat(35.0 / 1152) + x * (splat(63.0 / 2816) + x * splat(231.0 / 13312)))))));
  }
  const V2 f = keep_where_at_least(load(p.kp) * sign_of(ew) * per_sine, len, 1e-10);

  const V2 two = splat(2.0);
  // omega_r = q_c* omega q_c
  const V2 vx = load(p.ox), vy = load(p.oy), vz = load(p.oz);
  V2 tx = two * (qz * vy - qy * vz), ty = two * (qx * vz - qz * vx), tz = two * (qy * vx - qx * vy);
  const V2 wx = vx + qw * tx + (qz * ty - qy * tz);
  const V2 wy = vy + qw * ty + (qx * tz - qz * tx);
  const V2 wz = vz + qw * tz + (qy * tx - qx * ty);
  const V2 kd = load(p.kd), s = load(p.strength);
  const V2 lx = load(p.lx), ly = load(p.ly), lz = load(p.lz);
  const V2 t0 = clamp(load(p.sx) * (s * (kd * (wx - load(p.odx)) - f * ex)), -lx, lx);
  const V2 t1 = clamp(load(p.sy) * (s * (kd * (wy - load(p.ody)) - f * ey)), -ly, ly);
  const V2 t2 = clamp(load(p.sz) * (s * (kd * (wz - load(p.odz)) - f * ez)), -lz, lz);
  // q_c t q_c*
  tx = two * (qy * t2 - qz * t1), ty = two * (qz * t0 - qx * t2), tz = two * (qx * t1 - qy * t0);
  store(p.tx, t0 + qw * tx + (qy * tz - qz * ty));
  store(p.ty, t1 + qw * ty + (qz * tx - qx * tz));
  store(p.tz, t2 + qw * tz + (qx * ty - qy * tx));
}

// joint = p_parent + q_parent a q_parent* (x and z only), then (M_x - m joint_x, ., M_z - m joint_z) gives
// -(r x (0, g, 0)) = (r_z g, 0, -r_x g)
inline void gravity_torque(JointPair& p) {
  const V2 qw = load(p.pw), qx = load(p.px), qy = load(p.py), qz = load(p.pz);
  const V2 ax = load(p.ax), ay = load(p.ay), az = load(p.az);
  const V2 two = splat(2.0);
  const V2 ux = two * (qy * az - qz * ay), uy = two * (qz * ax - qx * az), uz = two * (qx * ay - qy * ax);
  const V2 jx = load(p.ppx) + (ax + qw * ux + (qy * uz - qz * uy));
  const V2 jz = load(p.ppz) + (az + qw * uz + (qx * uy - qy * ux));
  const V2 m = load(p.m), g = splat(kGravity);
  store(p.gx, (load(p.mz) - m * jz) * g);
  store(p.gz, -((load(p.mx) - m * jx) * g));
}

}  // namespace

void rate_limit_toward(double* applied, const double* target, int n, double limit) {
  const V2 hi = splat(limit), lo = splat(-limit);
  int k = 0;
  for (; k + 2 <= n; k += 2) {
    const V2 a = load(applied + k);
    store(applied + k, a + clamp(load(target + k) - a, lo, hi));
  }
  for (; k < n; ++k) applied[k] += clampd(target[k] - applied[k], -limit, limit);
}

void JointBatch::pd() {
  for (JointPair& p : pairs_) pd_law(p);
}

void JointBatch::gravity() {
  for (JointPair& p : pairs_) gravity_torque(p);
}

Vec3 pd_torque(const Quat& q_r, const Quat& q_d, const Vec3& omega_r, const Vec3& omega_d, const PdGains& g,
               double strength, Quat* q_err_out) {
  return rotate(q_r, pd_torque_child(q_r, q_d, rotate_inv(q_r, omega_r), rotate_inv(q_r, omega_d), g, strength,
                                     q_err_out));
}

namespace {

// rotation_between on two lanes: (|a||b| + a.b, a x b) normalised is the half-angle rotation, with no acos and
// no sine or cosine; a lane whose vectors are parallel, antiparallel or zero takes the angle-axis form, whose
// axis is then zero
Q2 rotation_between2(const V3x2& a, const V3x2& b) {
  const V3x2 axis = cross(a, b);
  const V2 axis2 = dot(axis, axis);
  const V2 w = vsqrt(dot(a, a) * dot(b, b)) + dot(a, b);
  const V2 n = vsqrt(w * w + axis2);
  Q2 q{w / n, axis.x / n, axis.y / n, axis.z / n};
  for (int i = 0; i < 2; ++i)
    if (!(lane(n, i) > 0.0) || lane(axis2, i) == 0.0)
      set_lane(&q, i, axis_angle(angle_between(lane3(a, i), lane3(b, i)), Vec3::Zero()));
  return q;
}

}  // namespace

Quat rotation_between(const Vec3& a, const Vec3& b) { return lane4(rotation_between2(splat3(a), splat3(b)), 0); }

void two_link_ik2(const Vec3& hip_, const Vec3 target_[2], const Vec3& normal_, const Vec3& thigh_, const Vec3& shin_,
                  const Vec3& knee_axis_, Quat q_hip[2], Quat q_knee[2], Vec3 knee_out[2]) {
  const V3x2 hip = splat3(hip_), normal = splat3(normal_), thigh = splat3(thigh_), knee_axis = splat3(knee_axis_);
  const V3x2 target{make(target_[0].x(), target_[1].x()), make(target_[0].y(), target_[1].y()),
                    make(target_[0].z(), target_[1].z())};
  const V3x2 l = target - hip;
  const V3x2 n = unit_or_zero2(cross(l, cross(normal, l)));
  const double r1 = thigh_.norm(), r2 = shin_.norm();
  const V2 r = vmin(vsqrt(dot(l, l)), splat(kIkReach * (r1 + r2)));
  const V2 alpha = (splat(r1 * r1 - r2 * r2) + r * r) / (splat(2.0) * r);
  const V2 beta = vsqrt(vmax(splat(0.0), splat(r1 * r1) - alpha * alpha));
  const V3x2 e1 = unit_or_zero2(l);
  const V3x2 e2 = unit_or_zero2(cross(e1, n));
  const V3x2 knee = hip + alpha * e1 - beta * e2;

  // thigh: first turn the knee axis onto the plane normal, then swing the thigh onto hip->knee
  const Q2 q1 = rotation_between2(knee_axis, n);
  // thigh_now = q1 thigh q1*
  const V3x2 qv{q1.x, q1.y, q1.z};
  const V3x2 uv = splat(2.0) * cross(qv, thigh);
  const V3x2 thigh_now = thigh + q1.w * uv + cross(qv, uv);
  const V3x2 hip_to_knee = knee - hip;
  const Q2 q2 = rotation_between2(thigh_now, hip_to_knee);
  const Q2 qh{q2.w * q1.w - q2.x * q1.x - q2.y * q1.y - q2.z * q1.z, q2.w * q1.x + q2.x * q1.w + q2.y * q1.z - q2.z * q1.y,
              q2.w * q1.y - q2.x * q1.z + q2.y * q1.w + q2.z * q1.x, q2.w * q1.z + q2.x * q1.y - q2.y * q1.x + q2.z * q1.w};

  // knee: the angle between the two links, signed by the plane normal, about the knee axis
  const V3x2 knee_to_target = target - knee;
  const V3x2 bend = cross(hip_to_knee, knee_to_target);
  const V2 sine = vsqrt(dot(bend, bend));
  const V2 w = vsqrt(dot(hip_to_knee, hip_to_knee) * dot(knee_to_target, knee_to_target)) +
               dot(hip_to_knee, knee_to_target);
  const V2 len = vsqrt(w * w + sine * sine);
  const V2 bend_n = dot(bend, n);
  for (int i = 0; i < 2; ++i) {
    q_hip[i] = lane4(qh, i);
    if (knee_out) knee_out[i] = lane3(knee, i);
    const double li = lane(len, i), si = lane(sine, i);
    if (!(li > 0.0) || si == 0.0) {
      q_knee[i] = axis_angle(angle_between(lane3(hip_to_knee, i), lane3(knee_to_target, i)), knee_axis_);
    } else {
      const double s = (lane(bend_n, i) < 0.0 ? -si : si) / li;
      q_knee[i] = Quat(lane(w, i) / li, s * knee_axis_.x(), s * knee_axis_.y(), s * knee_axis_.z());
    }
  }
}

void two_link_ik(const Vec3& hip, const Vec3& target, const Vec3& normal, const Vec3& thigh, const Vec3& shin,
                 const Vec3& knee_axis, Quat* q_hip, Quat* q_knee, Vec3* knee_out) {
  const Vec3 targets[2] = {target, target};
  Quat qh[2], qk[2];
  Vec3 knees[2];
  two_link_ik2(hip, targets, normal, thigh, shin, knee_axis, qh, qk, knees);
  *q_hip = qh[0];
  *q_knee = qk[0];
  if (knee_out) *knee_out = knees[0];
}

Vec3 ip_step(const Vec3& v, double h) {
  const double g2 = 4 * kGravity * kGravity;
  return Vec3(v.x() * std::sqrt(h / kGravity + v.x() * v.x() / g2) * kIpGainCoronal, 0.0,
              v.z() * std::sqrt(h / kGravity + v.z() * v.z() / g2) * kIpGainSagittal);
}

}  // namespace locotest
