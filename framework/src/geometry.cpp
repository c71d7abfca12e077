#include "powderbed/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace powderbed {
namespace {

// Antiderivative of sqrt(rho^2 - x^2), given s = sqrt(rho^2 - x^2): as atan2, which keeps
// its digits where x / rho is near 1 (asin(x / rho) there has only half of them).
double circleIntegral(double x, double s, double rho) {
  return 0.5 * (x * s + rho * rho * std::atan2(x, s));
}
// The same at any x in [-rho, rho]; (rho - x)(rho + x) rather than rho^2 - x^2, which
// cancels where |x| is near rho.
double circleIntegral(double x, double rho) {
  x = std::clamp(x, -rho, rho);
  return circleIntegral(x, std::sqrt(std::max(0.0, (rho - x) * (rho + x))), rho);
}

// Area of the disc (centre origin, radius rho) with x <= a and y <= b.
double quadrantArea(double a, double b, double rho) {
  a = std::min(a, rho);
  if (a <= -rho || b <= -rho) return 0.0;
  // S at +-xb, where the chord y = b meets the circle: sqrt(rho^2 - xb^2) is |b| itself. (A
  // disc cut near its middle, |b| << rho, has xb / rho within round-off of 1; taking the
  // root of rho^2 - xb^2 there kept half the digits, and the quadrature of a sphere centred
  // 1e-10 m from a face ran for hours on the noise.)
  const double xb = std::sqrt(std::max(0.0, (rho - std::abs(b)) * (rho + std::abs(b))));
  auto S = [rho, xb, b](double x) {
    if (x == xb || x == -xb) return circleIntegral(x, std::abs(b), rho);
    return circleIntegral(x, rho);
  };
  if (b >= rho) return 2.0 * (S(a) - S(-rho));
  // Integral of the column length L(x) from -rho to a, piecewise:
  //   b >= 0: L = 2 s on |x| > xb, b + s on |x| <= xb;
  //   b <  0: L = b + s on |x| <= xb, 0 elsewhere.
  double area = 0.0;
  auto twoS = [&](double lo, double hi) {
    if (hi > lo) area += 2.0 * (S(hi) - S(lo));
  };
  auto bPlusS = [&](double lo, double hi) {
    if (hi > lo) area += b * (hi - lo) + (S(hi) - S(lo));
  };
  if (b >= 0.0) {
    twoS(-rho, std::min(a, -xb));
    bPlusS(-xb, std::min(a, xb));
    twoS(xb, a);
  } else {
    bPlusS(-xb, std::min(a, xb));
  }
  return area;
}

// 8-point Gauss-Legendre nodes and weights on [-1, 1].
constexpr double kGx[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                           0.9602898564975363};
constexpr double kGw[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                           0.1012285362903763};

template <class F>
double gauss8(const F& f, double a, double b) {
  const double m = 0.5 * (a + b), h = 0.5 * (b - a);
  double s = 0.0;
  for (int i = 0; i < 4; ++i)
    s += kGw[i] * (f(m - h * kGx[i]) + f(m + h * kGx[i]));
  return s * h;
}

// Bisects until the two halves agree with the whole to within tol (halved with each
// split). On an integrand that is smooth inside [a, b], with at worst a square-root kink at
// an end (the cuts below), the difference falls by 2^1.5 or more with each split; where it
// stops falling (by less than half, twice in a row), what is left is the integrand's round-off,
// which no split removes, and the halves are taken as they are. Without that stop, a sphere whose
// centre lies within round-off of a face (a bed's sphere 1e-10 m from a periodic boundary)
// split every interval down to `depth`: 2^30 evaluations, a hang of the analyser.
template <class F>
double adaptive(const F& f, double a, double b, double whole, double tol, double last_err,
                int stalls, int depth) {
  const double m = 0.5 * (a + b);
  const double left = gauss8(f, a, m), right = gauss8(f, m, b);
  const double err = std::abs(left + right - whole);
  if (depth <= 0 || err <= tol) return left + right;
  // Two splits in a row that did not halve the difference: round-off.
  stalls = err > 0.5 * last_err ? stalls + 1 : 0;
  if (stalls >= 2) return left + right;
  return adaptive(f, a, m, left, 0.5 * tol, err, stalls, depth - 1) +
         adaptive(f, m, b, right, 0.5 * tol, err, stalls, depth - 1);
}

}  // namespace

double discRectangleArea(double cx, double cy, double rho, double x0, double x1, double y0,
                         double y1) {
  if (rho <= 0.0 || x1 <= x0 || y1 <= y0) return 0.0;
  const double ax0 = x0 - cx, ax1 = x1 - cx, by0 = y0 - cy, by1 = y1 - cy;
  const double a = quadrantArea(ax1, by1, rho) - quadrantArea(ax0, by1, rho) -
                   quadrantArea(ax1, by0, rho) + quadrantArea(ax0, by0, rho);
  return std::max(0.0, a);
}

double sphereBoxVolume(const std::array<double, 3>& c, double r, const Box& box) {
  const double z0 = std::max(box.lo[2], c[2] - r), z1 = std::min(box.hi[2], c[2] + r);
  if (z1 <= z0 || r <= 0.0) return 0.0;
  // Entirely inside: skip the integral.
  if (c[0] - r >= box.lo[0] && c[0] + r <= box.hi[0] && c[1] - r >= box.lo[1] &&
      c[1] + r <= box.hi[1] && z0 == c[2] - r && z1 == c[2] + r)
    return 4.0 / 3.0 * M_PI * r * r * r;
  auto area = [&](double z) {
    const double dz = z - c[2];
    const double rho = std::sqrt(std::max(0.0, r * r - dz * dz));
    return discRectangleArea(c[0], c[1], rho, box.lo[0], box.hi[0], box.lo[1], box.hi[1]);
  };
  // Split where the disc starts touching an edge or corner: the area has kinks there.
  double cuts[24];
  int n = 0;
  cuts[n++] = z0;
  cuts[n++] = z1;
  const double dx[2] = {box.lo[0] - c[0], box.hi[0] - c[0]};
  const double dy[2] = {box.lo[1] - c[1], box.hi[1] - c[1]};
  auto addCut = [&](double d2) {
    if (d2 >= r * r) return;
    const double h = std::sqrt(r * r - d2);
    for (double z : {c[2] - h, c[2] + h})
      if (z > z0 && z < z1) cuts[n++] = z;
  };
  for (double x : dx)
    addCut(x * x);
  for (double y : dy)
    addCut(y * y);
  for (double x : dx)
    for (double y : dy)
      addCut(x * x + y * y);
  std::sort(cuts, cuts + n);
  const double tol = 1e-13 * r * r * r;
  double v = 0.0;
  for (int i = 0; i + 1 < n; ++i) {
    if (cuts[i + 1] <= cuts[i]) continue;
    v += adaptive(area, cuts[i], cuts[i + 1], gauss8(area, cuts[i], cuts[i + 1]), tol,
                  std::numeric_limits<double>::infinity(), 0, 30);
  }
  return v;
}

}  // namespace powderbed
