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
// (docs/controller.md#series-or-asin)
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

Vec3 pd_error_vector(const Quat& q_e) {
  const Vec3 v_e = q_e.vec();
  const double len = v_e.norm();
  if (!(len >= 1e-10)) return Vec3::Zero();
  return ((q_e.w() < 0.0 ? -1.0 : 1.0) * angle_per_sine(std::min(len, 1.0))) * v_e;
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
inline Q2 load4(const double* w, const double* x, const double* y, const double* z) {
  return {load(w), load(x), load(y), load(z)};
}
inline V3x2 load3(const double* x, const double* y, const double* z) { return {load(x), load(y), load(z)}; }
inline void store4(const Q2& q, double* w, double* x, double* y, double* z) {
  store(w, q.w), store(x, q.x), store(y, q.y), store(z, q.z);
}
// the Hamilton product a b, and a* b written out (no negation: a* b has the signs of a's vector part flipped)
inline Q2 mul(const Q2& a, const Q2& b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
inline Q2 conj_mul(const Q2& a, const Q2& b) {
  return {a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z, a.w * b.x - a.x * b.w - a.y * b.z + a.z * b.y,
          a.w * b.y + a.x * b.z - a.y * b.w - a.z * b.x, a.w * b.z - a.x * b.y + a.y * b.x - a.z * b.w};
}
// q v q* as Eigen's _transformVector: u = 2 vec(q) x v, v + w u + vec(q) x u
inline V3x2 rotate(const Q2& q, const V3x2& v) {
  const V3x2 qv{q.x, q.y, q.z};
  const V3x2 u = splat(2.0) * cross(qv, v);
  return v + q.w * u + cross(qv, u);
}
// q* v q: the same with vec(q) negated, its cross products written with the operands swapped
inline V3x2 rotate_inv(const Q2& q, const V3x2& v) {
  const V3x2 qv{q.x, q.y, q.z};
  const V3x2 u = splat(2.0) * cross(v, qv);
  return v + q.w * u + cross(u, qv);
}

// The law for both lanes of a pair: q_r = q_p* q_c, q_e = q_r* q_d (Hamilton products written out), the
// proportional factor, then the child-frame torque kd (omega_r - omega_d) - factor vec(q_e), scaled, clamped
// and turned to the world
inline void pd_law(JointPair& p) {
  const Q2 parent = load4(p.pw, p.px, p.py, p.pz), child = load4(p.cw, p.cx, p.cy, p.cz);
  const Q2 r = conj_mul(parent, child);
  store4(r, p.rw, p.rx, p.ry, p.rz);
  const Q2 e = conj_mul(r, load4(p.dw, p.dx, p.dy, p.dz));
  store4(e, p.ew, p.ex, p.ey, p.ez);

  // kp, the short way round (sgn(0) = +1), 2 asin(l) / l of l = min(|vec(q_e)|, 1); zero below 1e-10
  const V3x2 ev{e.x, e.y, e.z};
  const V2 len = vsqrt(dot(ev, ev));
  const V2 l = min_one(len);
  V2 per_sine;
  if (any_at_least(l, kSeriesBelow)) {
    per_sine = make(angle_per_sine(lane(l, 0)), angle_per_sine(lane(l, 1)));
  } else {
    const V2 x = l * l;
    per_sine = splat(2.0) * (splat(1.0) + x * (splat(1.0 / 6) + x * (splat(3.0 / 40) + x * (splat(5.0 / 112) +
               x * (splat(35.0 / 1152) + x * (splat(63.0 / 2816) + x * splat(231.0 / 13312)))))));
  }
  const V2 f = keep_where_at_least(load(p.kp) * sign_of(e.w) * per_sine, len, 1e-10);

  const V3x2 w = rotate_inv(child, load3(p.ox, p.oy, p.oz));  // omega_r in the child frame
  const V3x2 wd = load3(p.odx, p.ody, p.odz);
  const V2 kd = load(p.kd), s = load(p.strength);
  const V2 lx = load(p.lx), ly = load(p.ly), lz = load(p.lz);
  const V3x2 t{clamp(load(p.sx) * (s * (kd * (w.x - wd.x) - f * e.x)), -lx, lx),
               clamp(load(p.sy) * (s * (kd * (w.y - wd.y) - f * e.y)), -ly, ly),
               clamp(load(p.sz) * (s * (kd * (w.z - wd.z) - f * e.z)), -lz, lz)};
  const V3x2 world = rotate(child, t);
  store(p.tx, world.x), store(p.ty, world.y), store(p.tz, world.z);
}

// joint = p_parent + q_parent a q_parent* (x and z only), then (M_x - m joint_x, ., M_z - m joint_z) gives
// -(r x (0, g, 0)) = (r_z g, 0, -r_x g)
inline void gravity_law(JointPair& p) {
  const V3x2 at = rotate(load4(p.pw, p.px, p.py, p.pz), load3(p.ax, p.ay, p.az));  // y is not needed
  const V2 jx = load(p.ppx) + at.x, jz = load(p.ppz) + at.z;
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
  for (JointPair& p : pairs_) gravity_law(p);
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
  const V3x2 hip_to_knee = knee - hip;
  const Q2 qh = mul(rotation_between2(rotate(q1, thigh), hip_to_knee), q1);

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
