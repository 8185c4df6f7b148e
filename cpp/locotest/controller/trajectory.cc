#include "locotest/controller/trajectory.h"

namespace locotest {
namespace {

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

}  // namespace

double catmull_rom(const Knot* k, int n, double t) {
  if (n <= 0) return 0.0;
  if (t <= k[0].t) return k[0].value;
  if (t >= k[n - 1].t) return k[n - 1].value;
  const int i = first_knot_after(n, t, [k](int j) { return k[j].t; });
  const double p1 = k[i - 1].value, p2 = k[i].value;
  const double p0 = i - 2 >= 0 ? k[i - 2].value : p1;
  const double p3 = i + 1 < n ? k[i + 1].value : p2;
  const double u = (t - k[i - 1].t) / (k[i].t - k[i - 1].t);
  return hermite(p0, p1, p2, p3, u);
}

double linear_interp(const Knot* k, int n, double t) {
  if (n <= 0) return 0.0;
  if (t <= k[0].t) return k[0].value;
  if (t >= k[n - 1].t) return k[n - 1].value;
  const int i = first_knot_after(n, t, [k](int j) { return k[j].t; });
  const double u = (t - k[i - 1].t) / (k[i].t - k[i - 1].t);
  return k[i - 1].value + (k[i].value - k[i - 1].value) * u;
}

Vec3 catmull_rom3(const double* ts, const Vec3* vs, int n, double t) {
  if (n <= 0) return Vec3::Zero();
  if (t <= ts[0]) return vs[0];
  if (t >= ts[n - 1]) return vs[n - 1];
  const int i = first_knot_after(n, t, [ts](int j) { return ts[j]; });
  const Vec3& p1 = vs[i - 1];
  const Vec3& p2 = vs[i];
  const Vec3& p0 = i - 2 >= 0 ? vs[i - 2] : p1;
  const Vec3& p3 = i + 1 < n ? vs[i + 1] : p2;
  const double u = (t - ts[i - 1]) / (ts[i] - ts[i - 1]);
  return hermite<Vec3>(p0, p1, p2, p3, u);
}

double fuzzy_range(double x, double a, double b, double c, double e) {
  if (x <= a || x >= e) return 1.0;
  if (x < b) return (b - x) / (b - a);
  if (x <= c) return 0.0;
  return (x - c) / (e - c);
}

}  // namespace locotest
