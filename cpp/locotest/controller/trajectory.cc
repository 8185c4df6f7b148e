#include "locotest/controller/trajectory.h"

namespace locotest {

Vec3 catmull_rom3(const double* ts, const Vec3* vs, int n, double t) {
  if (n <= 0) return Vec3::Zero();
  if (t <= ts[0]) return vs[0];
  if (t >= ts[n - 1]) return vs[n - 1];
  const int i = detail::first_knot_after(n, t, [ts](int j) { return ts[j]; });
  const Vec3& p1 = vs[i - 1];
  const Vec3& p2 = vs[i];
  const Vec3& p0 = i - 2 >= 0 ? vs[i - 2] : p1;
  const Vec3& p3 = i + 1 < n ? vs[i + 1] : p2;
  const double u = (t - ts[i - 1]) / (ts[i] - ts[i - 1]);
  return detail::hermite<Vec3>(p0, p1, p2, p3, u);
}

}  // namespace locotest
