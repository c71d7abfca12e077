// The clump integrator's free rotation (rigid_rotation.hpp) against closed forms: the
// small-angle sine and cosine against libm, and the torque-free symmetric top, whose
// body-frame angular momentum precesses at Omega = pi_3 (1 / I_1 - 1 / I_3).
#include <gtest/gtest.h>

#include <cmath>

#include "dem/rigid_rotation.hpp"

using namespace powderbed::dem;

namespace {

double ulpsApart(double a, double b) {
  if (a == b) return 0.0;
  return std::abs(a - b) / std::abs(std::nextafter(b, 2.0 * b + 1.0) - b);
}

}  // namespace

TEST(FreeRotation, SmallAngleSineAndCosineAreWithinAnUlpOfLibm) {
  double worst_s = 0.0, worst_c = 0.0;
  for (double x = 1e-12; x < 0.02; x *= 1.0137) {
    for (double sign : {1.0, -1.0}) {
      double s, c;
      sinCos(sign * x, s, c);
      worst_s = std::max(worst_s, ulpsApart(s, std::sin(sign * x)));
      worst_c = std::max(worst_c, ulpsApart(c, std::cos(sign * x)));
    }
  }
  EXPECT_LE(worst_s, 1.0);
  EXPECT_LE(worst_c, 1.0);
  double s, c;
  sinCos(0.0, s, c);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(c, 1.0);
}

TEST(FreeRotation, SymmetricTopPrecessesAtTheEulerRate) {
  const double I1 = 2.0e-15, I3 = 3.5e-15;  // kg m^2, a flat clump
  const double inv[3] = {1.0 / I1, 1.0 / I1, 1.0 / I3};
  double q[4] = {1.0, 0.0, 0.0, 0.0};
  const double p0[3] = {3.0e-12, 0.0, 5.0e-12};  // body-frame angular momentum
  double pi[3] = {p0[0], p0[1], p0[2]};
  const double dt = 5e-9;
  const int steps = 200000;  // |w| dt ~ 1e-5 rad a step; the top precesses by 1.07 rad
  for (int n = 0; n < steps; ++n)
    freeRotation(q, pi, inv, dt);
  const double omega = p0[2] * (1.0 / I1 - 1.0 / I3);
  const double angle = omega * dt * steps;
  // pi_1 + i pi_2 turns by the angle (sense from dpi/dt = pi x w).
  EXPECT_NEAR(pi[0], p0[0] * std::cos(angle), 1e-9 * p0[0]);
  EXPECT_NEAR(pi[1], p0[0] * std::sin(angle), 1e-9 * p0[0]);
  // pi_3 is constant in the exact flow; the splitting keeps it to O((|w| dt)^2) = 1e-10.
  EXPECT_NEAR(pi[2], p0[2], 1e-9 * p0[2]);
  // Each sub-step is an exact rotation: |pi| is kept to round-off, at most an ulp of
  // c^2 + s^2 - 1 in each of the 1e6 sub-rotations (libm's sin and cos give the same).
  const double p0n = std::sqrt(p0[0] * p0[0] + p0[2] * p0[2]);
  EXPECT_NEAR(std::sqrt(pi[0] * pi[0] + pi[1] * pi[1] + pi[2] * pi[2]), p0n, 1e-10 * p0n);
  // The world angular momentum stays put.
  double Lw[3];
  toWorld(q, pi, Lw);
  EXPECT_NEAR(Lw[0], p0[0], 1e-9 * p0[0]);
  EXPECT_NEAR(Lw[1], 0.0, 1e-9 * p0[0]);
  EXPECT_NEAR(Lw[2], p0[2], 1e-9 * p0[2]);
  EXPECT_NEAR(std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]), 1.0, 1e-14);
}
