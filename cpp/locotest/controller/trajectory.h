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

/// Uniform Catmull-Rom interpolation through knots sorted by t (CONTROLLER.md 1.6).
/// No knot gives 0; outside [t_0, t_last] the end value is held, so one knot is a constant.
/// Tangents are (p_{i+1} - p_{i-1}) / 2 per segment, ignoring knot spacing, as in the original.
/// @pre knots sorted by non-decreasing t
double catmull_rom(const Knot* knots, int n, double t);
inline double catmull_rom(const std::vector<Knot>& k, double t) { return catmull_rom(k.data(), int(k.size()), t); }

/// Piecewise-linear interpolation with the same end clamping as catmull_rom (0 for no knot).
double linear_interp(const Knot* knots, int n, double t);
inline double linear_interp(const std::vector<Knot>& k, double t) { return linear_interp(k.data(), int(k.size()), t); }

/// The 3-D Catmull-Rom of the leg-crossing via-point path: n knots (ts[i], vs[i]), same rules per component.
Vec3 catmull_rom3(const double* ts, const Vec3* vs, int n, double t);

/// Fuzzy band F(x; a, b, c, e), a <= b <= c <= e (CONTROLLER.md 1.7): 1 outside [a, e], 0 on [b, c],
/// linear ramps in between. Used for the panic levels.
double fuzzy_range(double x, double a, double b, double c, double e);

}  // namespace locotest
