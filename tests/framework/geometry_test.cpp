#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "powderbed/geometry.hpp"

using namespace powderbed;

namespace {
const Box kBig{{-10, -10, -10}, {10, 10, 10}};
double sphereVolume(double r) {
  return 4.0 / 3.0 * M_PI * r * r * r;
}
// Spherical cap of height h: pi h^2 (3r - h) / 3.
double capVolume(double r, double h) {
  return M_PI * h * h * (3 * r - h) / 3.0;
}
}  // namespace

TEST(Geometry, WholeHalfQuarterAndEighthSpheres) {
  EXPECT_NEAR(sphereBoxVolume({0, 0, 0}, 1.0, kBig), sphereVolume(1), 1e-14);
  EXPECT_NEAR(sphereBoxVolume({0, 0, 0}, 1.0, {{0, -10, -10}, {10, 10, 10}}), sphereVolume(1) / 2,
              1e-12);
  EXPECT_NEAR(sphereBoxVolume({0, 0, 0}, 1.0, {{0, 0, -10}, {10, 10, 10}}), sphereVolume(1) / 4,
              1e-12);
  EXPECT_NEAR(sphereBoxVolume({0, 0, 0}, 1.0, {{0, 0, 0}, {10, 10, 10}}), sphereVolume(1) / 8,
              1e-12);
  EXPECT_DOUBLE_EQ(sphereBoxVolume({0, 0, 20}, 1.0, kBig), 0.0);
}

// A sphere whose centre lies within round-off of a face of the box (in a settled bed, a
// sphere 1e-10 m from the periodic boundary, 5e-6 of its radius): the side holding the
// centre is half the sphere and a slab, V / 2 + pi (r^2 d - d^3 / 3). The quadrature used
// to split every interval down to its depth limit there (2^30 evaluations: the analyser
// ran for hours on one such sphere of a dt-study bed); each of these must end, exact.
TEST(Geometry, ASphereCentredWithinRoundOffOfAFaceIsHalfASphereAndASlab) {
  const double r = 18.104237734246528;  // the bed's sphere, um
  for (double rel : {1e-10, 1e-8, 1e-7, 4.72e-6, 1e-5, 1e-4}) {
    const double d = rel * r;
    const double expect = sphereVolume(r) / 2 + M_PI * (r * r * d - d * d * d / 3);
    for (int axis = 0; axis < 3; ++axis) {
      Box box{{-100, -100, -100}, {100, 100, 100}};
      std::array<double, 3> c{0, 0, 0};
      box.lo[axis] = 0.0, c[axis] = d;  // the centre on the box's side of its face
      EXPECT_NEAR(sphereBoxVolume(c, r, box), expect, 1e-12 * expect) << rel << " " << axis;
      box.lo[axis] = -100, box.hi[axis] = 0.0, c[axis] = -d;
      EXPECT_NEAR(sphereBoxVolume(c, r, box), expect, 1e-12 * expect) << rel << " " << axis;
    }
  }
}

TEST(Geometry, CapsCutByEachFaceMatchTheCapFormula) {
  const double r = 2.0;
  for (double h : {0.1, 0.7, 1.9, 2.0, 3.3}) {
    const double expect = capVolume(r, h);
    // The cap above the plane at height r - h, cut by a z, an x and a y face.
    EXPECT_NEAR(sphereBoxVolume({0, 0, 0}, r, {{-10, -10, r - h}, {10, 10, 10}}), expect, 1e-11)
        << h;
    EXPECT_NEAR(sphereBoxVolume({0, 0, 0}, r, {{r - h, -10, -10}, {10, 10, 10}}), expect, 1e-11)
        << h;
    EXPECT_NEAR(sphereBoxVolume({0, 0, 0}, r, {{-10, -10, -10}, {10, h - r, 10}}), expect, 1e-11)
        << h;
  }
}

TEST(Geometry, DiscRectangleAgreesWithMonteCarlo) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double x0 = -0.3, x1 = 0.8, y0 = -0.9, y1 = 0.25;
  const double exact = discRectangleArea(0.1, -0.2, 0.7, x0, x1, y0, y1);
  long inside = 0;
  const long n = 4'000'000;
  for (long i = 0; i < n; ++i) {
    const double x = u(rng), y = u(rng);
    if (x >= x0 && x <= x1 && y >= y0 && y <= y1 &&
        (x - 0.1) * (x - 0.1) + (y + 0.2) * (y + 0.2) <= 0.49)
      ++inside;
  }
  const double mc = 4.0 * static_cast<double>(inside) / static_cast<double>(n);
  EXPECT_NEAR(exact, mc, 4e-3);  // ~5 sigma of the Monte Carlo estimate
  EXPECT_NEAR(discRectangleArea(0, 0, 1, -5, 5, -5, 5), M_PI, 1e-14);
}

TEST(Geometry, SpheresCuttingAnEdgeAndACornerAgreeWithMonteCarlo) {
  const Box box{{0, 0, 0}, {1, 1, 1}};
  std::mt19937_64 rng(11);
  for (auto c : {std::array<double, 3>{0.05, 0.1, 0.5}, std::array<double, 3>{0.95, 0.97, 0.02}}) {
    const double r = 0.3;
    std::uniform_real_distribution<double> u(-r, r);
    long inside = 0, in_ball = 0;
    for (long i = 0; i < 2'000'000; ++i) {
      const double x = u(rng), y = u(rng), z = u(rng);
      if (x * x + y * y + z * z > r * r) continue;
      ++in_ball;
      const double px = c[0] + x, py = c[1] + y, pz = c[2] + z;
      if (px >= 0 && px <= 1 && py >= 0 && py <= 1 && pz >= 0 && pz <= 1) ++inside;
    }
    const double mc = sphereVolume(r) * static_cast<double>(inside) / static_cast<double>(in_ball);
    EXPECT_NEAR(sphereBoxVolume(c, r, box), mc, 2e-3 * sphereVolume(r));
  }
}
