// Exact geometry shared by generators and analysers.
#pragma once

#include <array>

#include "powderbed/segment_closest.hpp"

namespace powderbed {

/// Axis-aligned box [lo, hi].
struct Box {
  std::array<double, 3> lo{}, hi{};
  double volume() const { return (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]); }
};

/// Area of the disc of radius `rho` centred at (cx, cy) inside the rectangle
/// [x0, x1] x [y0, y1]. Exact (closed form).
double discRectangleArea(double cx, double cy, double rho, double x0, double x1, double y0,
                         double y1);

/// Volume of the sphere (centre c, radius r) inside the box. The disc area is exact at
/// every height; the integral over height is adaptive Gauss-Legendre to ~1e-12 relative.
double sphereBoxVolume(const std::array<double, 3>& c, double r, const Box& box);

}  // namespace powderbed
