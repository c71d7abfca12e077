// Contact geometry between a contact sphere and a wall (plane, solid box, cylinder).
#pragma once

#include <array>
#include <cmath>
#include <stdexcept>

#include "dem/engine.hpp"
#include "rigid_rotation.hpp"

namespace powderbed::dem {

struct WallContact {
  double overlap = 0.0;
  double normal[3] = {0, 0, 0};  // unit, from the sphere centre towards the wall
};

/// Unit direction, positive sizes; throws std::invalid_argument naming the wall.
inline void normaliseWall(WallSpec& w) {
  double n = std::sqrt(w.direction[0] * w.direction[0] + w.direction[1] * w.direction[1] +
                       w.direction[2] * w.direction[2]);
  // A direction of 1e-300 or 1e300 is a direction too: its squares under- or overflow, so
  // its length comes from hypot (only then, so other lengths keep their bits).
  if (!(n > 0) || !std::isfinite(n)) n = std::hypot(w.direction[0], w.direction[1], w.direction[2]);
  if (w.shape != WallSpec::Shape::kBox) {
    if (!(n > 0)) throw std::invalid_argument("wall '" + w.name + "' needs a non-zero direction");
    for (auto& d : w.direction)
      d /= n;
  }
  if (w.shape == WallSpec::Shape::kBox &&
      !(w.half_extent[0] > 0 && w.half_extent[1] > 0 && w.half_extent[2] > 0))
    throw std::invalid_argument("box wall '" + w.name + "' needs positive half extents");
  if (w.shape == WallSpec::Shape::kCylinder && !(w.radius > 0))
    throw std::invalid_argument("cylinder wall '" + w.name + "' needs a positive radius");
}

/// A wall's geometry in the world frame at the current step (computed once per step,
/// not once per contact sphere).
struct WallFrame {
  WallSpec::Shape shape = WallSpec::Shape::kPlane;
  double position[3] = {0, 0, 0};
  double direction[3] = {0, 0, 1};  // plane normal or cylinder axis, world frame
  double q[4] = {1, 0, 0, 0};       // box frame
  double half_extent[3] = {0, 0, 0};
  double radius = 0.0, half_length = 0.0;
  bool inside = false;
  // q is exactly (1, 0, 0, 0) (a box that never turned, as the spread module's
  // substrate): its frame is the world's, and wallContact() skips the two rotations. The
  // identity rotation returns every non-zero component as it is, so the numbers are the
  // same; only an exact zero may come out with the other sign (-0.0 for +0.0), and at
  // most the sign of a zero downstream with it (the Figure 7 benchmark keeps its bits).
  bool unturned = false;
};

inline WallFrame wallFrame(const WallSpec& w, const std::array<double, 4>& q) {
  WallFrame f;
  f.shape = w.shape;
  for (int k = 0; k < 3; ++k) {
    f.position[k] = w.position[k];
    f.half_extent[k] = w.half_extent[k];
  }
  for (int k = 0; k < 4; ++k)
    f.q[k] = q[k];
  toWorld(f.q, w.direction.data(), f.direction);
  f.radius = w.radius;
  f.half_length = w.half_length;
  f.inside = w.inside;
  f.unturned = q[0] == 1.0 && q[1] == 0.0 && q[2] == 0.0 && q[3] == 0.0;
  return f;
}

/// Sphere (centre p, radius r) against a wall. Returns false if they do not touch.
inline bool wallContact(const WallFrame& w, const double p[3], double r, WallContact& c) {
  const double rel[3] = {p[0] - w.position[0], p[1] - w.position[1], p[2] - w.position[2]};
  switch (w.shape) {
    case WallSpec::Shape::kPlane: {
      const double* n = w.direction;
      const double d = rel[0] * n[0] + rel[1] * n[1] + rel[2] * n[2];
      if (d >= r || d <= -r) return false;
      c.overlap = r - d;
      for (int k = 0; k < 3; ++k)
        c.normal[k] = -n[k];
      return true;
    }
    case WallSpec::Shape::kBox: {
      double local[3] = {rel[0], rel[1], rel[2]};
      if (!w.unturned) toBody(w.q, rel, local);
      const double* h = w.half_extent;
      double closest[3];
      bool inside = true;
      for (int k = 0; k < 3; ++k) {
        closest[k] = std::fmax(-h[k], std::fmin(h[k], local[k]));
        inside = inside && std::abs(local[k]) <= h[k];
      }
      double nl[3] = {0, 0, 0};
      if (inside) {
        int face = 0;
        double depth = h[0] - std::abs(local[0]);
        for (int k = 1; k < 3; ++k)
          if (h[k] - std::abs(local[k]) < depth) depth = h[k] - std::abs(local[k]), face = k;
        c.overlap = r + depth;
        nl[face] = local[face] >= 0 ? -1.0 : 1.0;
      } else {
        const double d[3] = {local[0] - closest[0], local[1] - closest[1], local[2] - closest[2]};
        const double dist2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if (dist2 >= r * r) return false;
        const double dist = std::sqrt(dist2);
        c.overlap = r - dist;
        for (int k = 0; k < 3; ++k)
          nl[k] = -d[k] / dist;
      }
      if (w.unturned) {
        for (int k = 0; k < 3; ++k)
          c.normal[k] = nl[k];
      } else {
        toWorld(w.q, nl, c.normal);
      }
      return true;
    }
    case WallSpec::Shape::kCylinder: {
      const double* a = w.direction;
      const double axial = rel[0] * a[0] + rel[1] * a[1] + rel[2] * a[2];
      const double rad[3] = {rel[0] - axial * a[0], rel[1] - axial * a[1], rel[2] - axial * a[2]};
      const double rho2 = rad[0] * rad[0] + rad[1] * rad[1] + rad[2] * rad[2];
      const bool finite = w.half_length > 0;
      if (w.inside) {
        if ((finite && std::abs(axial) > w.half_length) || rho2 == 0.0) return false;
        if (w.radius - r > 0 && rho2 <= (w.radius - r) * (w.radius - r)) return false;
        const double rho = std::sqrt(rho2);
        const double gap = w.radius - rho;
        if (gap >= r) return false;
        c.overlap = r - gap;
        for (int k = 0; k < 3; ++k)
          c.normal[k] = rad[k] / rho;
        return true;
      }
      if (rho2 >= (w.radius + r) * (w.radius + r)) return false;  // the cheap common case
      const double rho = std::sqrt(rho2);
      if (finite && std::abs(axial) > w.half_length) {
        // Beyond an end: closest point on the solid cylinder's end disc.
        const double ax = axial > 0 ? w.half_length : -w.half_length;
        const double s = rho > w.radius ? w.radius / rho : 1.0;
        const double cp[3] = {ax * a[0] + s * rad[0], ax * a[1] + s * rad[1],
                              ax * a[2] + s * rad[2]};
        const double d[3] = {rel[0] - cp[0], rel[1] - cp[1], rel[2] - cp[2]};
        const double dist = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if (dist >= r || dist == 0.0) return false;
        c.overlap = r - dist;
        for (int k = 0; k < 3; ++k)
          c.normal[k] = -d[k] / dist;
        return true;
      }
      if (rho == 0.0) return false;
      const double dist = rho - w.radius;
      if (dist >= r) return false;
      c.overlap = r - dist;
      for (int k = 0; k < 3; ++k)
        c.normal[k] = -rad[k] / rho;
      return true;
    }
  }
  return false;
}

}  // namespace powderbed::dem
