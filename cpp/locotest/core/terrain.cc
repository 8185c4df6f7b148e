#include "locotest/core/terrain.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace locotest {
namespace {

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

std::string fmt(const Vec3& v) { return "(" + fmt(v.x()) + ", " + fmt(v.y()) + ", " + fmt(v.z()) + ")"; }

// a plane may lean at most this far from level: cos 60 deg
constexpr double kMinNormalY = 0.5;
constexpr double kMaxBoxSize = 1000.0;

// signed distance of a point to a box centred at the origin, half-lengths h (negative inside)
double box_distance(const Vec3& p, const Vec3& h) {
  const Vec3 q = p.cwiseAbs() - h;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

// smallest signed distance of the segment a..b to the box: the distance to a convex set is convex along a
// segment, so a golden-section search finds its minimum
double segment_box_distance(const Vec3& a, const Vec3& b, const Vec3& h) {
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double lo = 0, hi = 1;
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double f1 = box_distance(a + x1 * (b - a), h), f2 = box_distance(a + x2 * (b - a), h);
  for (int it = 0; it < 80; ++it) {
    if (f1 < f2) {
      hi = x2, x2 = x1, f2 = f1;
      x1 = hi - g * (hi - lo);
      f1 = box_distance(a + x1 * (b - a), h);
    } else {
      lo = x1, x1 = x2, f1 = f2;
      x2 = lo + g * (hi - lo);
      f2 = box_distance(a + x2 * (b - a), h);
    }
  }
  return std::min({f1, f2, box_distance(a, h), box_distance(b, h)});
}

// how deep two boxes overlap along the axis that separates them best (separating-axis test; < 0: apart)
double box_box_depth(const Vec3& ca, const Mat3& ra, const Vec3& ha, const Vec3& cb, const Mat3& rb, const Vec3& hb) {
  std::vector<Vec3> axes;
  for (int i = 0; i < 3; ++i) axes.push_back(ra.col(i));
  for (int i = 0; i < 3; ++i) axes.push_back(rb.col(i));
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const Vec3 c = ra.col(i).cross(rb.col(j));
      if (c.norm() > 1e-9) axes.push_back(c.normalized());
    }
  const Vec3 d = cb - ca;
  double depth = std::numeric_limits<double>::infinity();
  for (const Vec3& l : axes) {
    double r = 0;
    for (int i = 0; i < 3; ++i) r += ha[i] * std::abs(ra.col(i).dot(l)) + hb[i] * std::abs(rb.col(i).dot(l));
    depth = std::min(depth, r - std::abs(d.dot(l)));
  }
  return depth;
}

struct WorldShape {
  ShapeType type;
  Vec3 a, b;  // capsule end points, or box and sphere centre in a
  Mat3 r;     // box orientation
  Vec3 half;
  double radius;
};

WorldShape world_shape(const Shape& s, const BodyState& st) {
  WorldShape w;
  w.type = s.type;
  const Mat3 r = st.orientation.normalized().toRotationMatrix();
  w.a = st.position + r * (s.type == ShapeType::kCapsule ? s.p1 : s.center);
  w.b = st.position + r * s.p2;
  w.r = r;
  w.half = 0.5 * s.size;
  w.radius = s.radius;
  return w;
}

std::vector<Vec3> box_corners(const WorldShape& w) {
  std::vector<Vec3> out;
  for (int i = 0; i < 8; ++i) {
    const Vec3 sgn((i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1);
    out.push_back(w.a + w.r * sgn.cwiseProduct(w.half));
  }
  return out;
}

// depth of a shape below a half-space (n . (x - p) <= 0 is solid); < 0: above it
double plane_depth(const WorldShape& w, const Vec3& n, const Vec3& p) {
  switch (w.type) {
    case ShapeType::kSphere: return w.radius - n.dot(w.a - p);
    case ShapeType::kCapsule: return w.radius - std::min(n.dot(w.a - p), n.dot(w.b - p));
    case ShapeType::kBox: {
      double d = -std::numeric_limits<double>::infinity();
      for (const Vec3& c : box_corners(w)) d = std::max(d, -n.dot(c - p));
      return d;
    }
  }
  return 0;
}

double box_depth(const WorldShape& w, const TerrainBox& t) {
  const Mat3 rt = t.orientation.toRotationMatrix();
  const Vec3 h = 0.5 * t.size;
  auto local = [&](const Vec3& x) -> Vec3 { return rt.transpose() * (x - t.center); };
  switch (w.type) {
    case ShapeType::kSphere: return w.radius - box_distance(local(w.a), h);
    case ShapeType::kCapsule: return w.radius - segment_box_distance(local(w.a), local(w.b), h);
    case ShapeType::kBox: return box_box_depth(t.center, rt, h, w.a, w.r, w.half);
  }
  return 0;
}

void require_finite(const Vec3& v, const std::string& what) {
  if (!v.allFinite()) throw std::invalid_argument("terrain: " + what + " must be finite, got " + fmt(v));
}

}  // namespace

void Terrain::validate() const {
  if (!std::isfinite(ground_height) || std::abs(ground_height) > kMaxBoxSize)
    throw std::invalid_argument("terrain: ground_height must be a finite height within [-1000, 1000] m, got " +
                                fmt(ground_height));
  for (size_t i = 0; i < boxes.size(); ++i) {
    const TerrainBox& b = boxes[i];
    const std::string name = "box " + std::to_string(i);
    require_finite(b.center, name + " centre");
    require_finite(b.size, name + " size");
    if (!b.orientation.coeffs().allFinite() || b.orientation.norm() < 1e-9)
      throw std::invalid_argument("terrain: " + name + " orientation must be a finite non-zero quaternion");
    if (!(b.size.minCoeff() > 0) || b.size.maxCoeff() > kMaxBoxSize)
      throw std::invalid_argument("terrain: " + name + " size must lie in (0, 1000] m on every axis, got " +
                                  fmt(b.size));
    if (b.center.cwiseAbs().maxCoeff() > 1e4)
      throw std::invalid_argument("terrain: " + name + " centre must lie within 10 km of the origin, got " +
                                  fmt(b.center));
  }
  for (size_t i = 0; i < planes.size(); ++i) {
    const TerrainPlane& p = planes[i];
    const std::string name = "plane " + std::to_string(i);
    require_finite(p.normal, name + " normal");
    require_finite(p.point, name + " point");
    const double n = p.normal.norm();
    if (!(n > 1e-9)) throw std::invalid_argument("terrain: " + name + " normal must not be zero");
    if (p.normal.y() / n < kMinNormalY - 1e-12)
      throw std::invalid_argument("terrain: " + name + " leans " +
                                  fmt(std::acos(std::clamp(p.normal.y() / n, -1.0, 1.0)) * 180.0 / M_PI) +
                                  " degrees from level; a plane may lean at most 60 degrees");
  }
}

double Terrain::height_at(double x, double z) const {
  double top = ground_height;
  for (const TerrainPlane& p : planes) {
    const Vec3 n = p.normal.normalized();
    top = std::max(top, p.point.y() - (n.x() * (x - p.point.x()) + n.z() * (z - p.point.z())) / n.y());
  }
  for (const TerrainBox& b : boxes) {
    // the vertical line (x, t, z) in the box frame: o + t d, clipped by each pair of faces
    const Mat3 r = b.orientation.normalized().toRotationMatrix();
    const Vec3 o = r.transpose() * (Vec3(x, 0, z) - b.center);
    const Vec3 d = r.transpose() * Vec3::UnitY();
    const Vec3 h = 0.5 * b.size;
    double t0 = -std::numeric_limits<double>::infinity(), t1 = std::numeric_limits<double>::infinity();
    bool hit = true;
    for (int k = 0; k < 3 && hit; ++k) {
      if (std::abs(d[k]) < 1e-12) {
        hit = std::abs(o[k]) <= h[k];
      } else {
        const double a = (-h[k] - o[k]) / d[k], c = (h[k] - o[k]) / d[k];
        t0 = std::max(t0, std::min(a, c));
        t1 = std::min(t1, std::max(a, c));
        hit = t0 <= t1;
      }
    }
    if (hit) top = std::max(top, t1);
  }
  return top;
}

std::string Terrain::overlap(const CharacterModel& model, const std::vector<BodyState>& pose, double tolerance) const {
  double worst = tolerance;
  std::string what;
  for (size_t i = 0; i < model.bodies.size() && i < pose.size(); ++i) {
    for (const Shape& s : model.bodies[i].shapes) {
      const WorldShape w = world_shape(s, pose[i]);
      auto note = [&](double depth, const std::string& piece) {
        if (depth > worst) {
          worst = depth;
          what = "body '" + model.bodies[i].name + "' reaches " + fmt(depth) + " m into " + piece;
        }
      };
      note(plane_depth(w, Vec3::UnitY(), Vec3(0, ground_height, 0)), "the ground plane (y = " + fmt(ground_height) + ")");
      for (size_t k = 0; k < planes.size(); ++k)
        note(plane_depth(w, planes[k].normal.normalized(), planes[k].point), "terrain plane " + std::to_string(k));
      for (size_t k = 0; k < boxes.size(); ++k)
        note(box_depth(w, boxes[k]), "terrain box " + std::to_string(k) + " (centre " + fmt(boxes[k].center) +
                                         ", size " + fmt(boxes[k].size) + ")");
    }
  }
  return what;
}

}  // namespace locotest
