// Curves over the phase (or over d and v) and the fuzzy band helper of the walking controller.
// Everything here is pure arithmetic on caller-owned knots: no allocation, no state.
#pragma once

#include <vector>

#include "locotest/core/math.h"

namespace locotest {

/// One knot of a scalar curve: value `value` at parameter `t`.
struct Knot {
  double t = 0.0;
  double value = 0.0;
};

namespace detail {

// index of the first knot with t < t_i; the caller has already handled t <= t_0 and t >= t_last
template <typename TimeAt>
int first_knot_after(int n, double t, TimeAt time_at) {
  int i = 1;
  while (i < n - 1 && !(t < time_at(i))) ++i;
  return i;
}

// cubic Hermite basis on the local parameter u of one segment
template <typename V>
V hermite(const V& p0, const V& p1, const V& p2, const V& p3, double u) {
  const double u2 = u * u, u3 = u2 * u;
  const V m1 = (p2 - p0) * 0.5;
  const V m2 = (p3 - p1) * 0.5;
  return p1 * (2 * u3 - 3 * u2 + 1) + m1 * (u3 - 2 * u2 + u) + p2 * (-2 * u3 + 3 * u2) + m2 * (u3 - u2);
}

}  // namespace detail

/// Uniform Catmull-Rom interpolation through knots sorted by t (docs/controller.md#curves).
/// No knot gives 0; outside [t_0, t_last] the end value is held, so one knot is a constant.
/// Tangents are (p_{i+1} - p_{i-1}) / 2 per segment, ignoring knot spacing, as in the original.
/// @pre knots sorted by non-decreasing t
inline double catmull_rom(const Knot* k, int n, double t) {
  if (n <= 0) return 0.0;
  if (t <= k[0].t) return k[0].value;
  if (t >= k[n - 1].t) return k[n - 1].value;
  const int i = detail::first_knot_after(n, t, [k](int j) { return k[j].t; });
  const double p1 = k[i - 1].value, p2 = k[i].value;
  const double p0 = i - 2 >= 0 ? k[i - 2].value : p1;
  const double p3 = i + 1 < n ? k[i + 1].value : p2;
  const double u = (t - k[i - 1].t) / (k[i].t - k[i - 1].t);
  return detail::hermite(p0, p1, p2, p3, u);
}
inline double catmull_rom(const std::vector<Knot>& k, double t) { return catmull_rom(k.data(), int(k.size()), t); }

/// Piecewise-linear interpolation with the same end clamping as catmull_rom (0 for no knot).
inline double linear_interp(const Knot* k, int n, double t) {
  if (n <= 0) return 0.0;
  if (t <= k[0].t) return k[0].value;
  if (t >= k[n - 1].t) return k[n - 1].value;
  const int i = detail::first_knot_after(n, t, [k](int j) { return k[j].t; });
  const double u = (t - k[i - 1].t) / (k[i].t - k[i - 1].t);
  return k[i - 1].value + (k[i].value - k[i - 1].value) * u;
}
inline double linear_interp(const std::vector<Knot>& k, double t) { return linear_interp(k.data(), int(k.size()), t); }

/// The 3-D Catmull-Rom of the leg-crossing via-point path: n knots (ts[i], vs[i]), same rules per component.
Vec3 catmull_rom3(const double* ts, const Vec3* vs, int n, double t);

/// Fuzzy band F(x; a, b, c, e), a <= b <= c <= e (docs/controller.md#the-fuzzy-band): 1 outside [a, e], 0 on [b, c],
/// linear ramps in between. Used for the panic levels.
inline double fuzzy_range(double x, double a, double b, double c, double e) {
  if (x <= a || x >= e) return 1.0;
  if (x < b) return (b - x) / (b - a);
  if (x <= c) return 0.0;
  return (x - c) / (e - c);
}

}  // namespace locotest
