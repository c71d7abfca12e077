// The clump integrator's free rotation (rigid_rotation.hpp) against closed forms: the
// small-angle sine and cosine against libm, and the torque-free symmetric top, whose
// body-frame angular momentum precesses at Omega = pi_3 (1 / I_1 - 1 / I_3).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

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

// The integrator turns the clumps of a block together (freeRotations, a vector register
// of bodies at a time), and takes their spins and their turns between frames a register at
// a time (clumpSpins, rotateLanes); each body must come out bit for bit as freeRotation,
// toBody, toWorld and the integrator's one-body spin (w = R (I^-1 (R^T L))) give it, for
// small angles (the series) and large ones (libm), for a full block and partial ones.
TEST(FreeRotation, ABlockOfBodiesTurnsExactlyAsEachAlone) {
  constexpr int B = 8;
  std::uint64_t state = 0x9e3779b97f4a7c15ULL;
  auto uniform = [&] {  // splitmix64 in [-1, 1)
    state += 0x9e3779b97f4a7c15ULL;
    std::uint64_t z = state;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * 0x1.0p-52 - 1.0;
  };
  for (int trial = 0; trial < 200; ++trial) {
    const int m = trial % 4 == 0 ? 1 + trial % 7 : B;
    // Spins give 1e-6 rad a step, 0-0.02 rad (either side of the series' limit) or ~1 rad.
    const double dt = trial % 3 == 1 ? 5e-9 : trial % 3 == 2 ? 2e-5 : 2e-3;
    double q[4][B], pi[3][B], inv[3][B], L[3][B], I[3][B];
    double ref_q[B][4], ref_pi[B][3], ref_body[B][3], ref_world[B][3], ref_w[B][3];
    for (int j = 0; j < B; ++j) {  // the entries past m: a body at rest
      q[0][j] = 1.0, q[1][j] = q[2][j] = q[3][j] = 0.0;
      for (int k = 0; k < 3; ++k)
        pi[k][j] = L[k][j] = 0.0, inv[k][j] = I[k][j] = 1.0;
    }
    for (int j = 0; j < m; ++j) {
      double qq[4] = {1.0 + 0.1 * uniform(), uniform(), uniform(), uniform()};
      const double n = std::sqrt(qq[0] * qq[0] + qq[1] * qq[1] + qq[2] * qq[2] + qq[3] * qq[3]);
      double ii[3], moment[3], Lw[3];
      for (int k = 0; k < 3; ++k) {
        moment[k] = 1e-15 * (1.5 + uniform());
        ii[k] = 1.0 / moment[k];
        Lw[k] = 1e-12 * uniform();
      }
      for (int k = 0; k < 4; ++k)
        q[k][j] = ref_q[j][k] = qq[k] / n;
      for (int k = 0; k < 3; ++k) {
        pi[k][j] = ref_pi[j][k] = 1e-12 * uniform();
        inv[k][j] = ii[k];
        L[k][j] = Lw[k];
        I[k][j] = moment[k];
      }
      toBody(ref_q[j], Lw, ref_body[j]);
      toWorld(ref_q[j], Lw, ref_world[j]);
      double wb[3];
      for (int k = 0; k < 3; ++k)
        wb[k] = ref_body[j][k] / moment[k];
      toWorld(ref_q[j], wb, ref_w[j]);
      freeRotation(ref_q[j], ref_pi[j], ii, dt);
    }
    double body[3][B], world[3][B], w[3][B];
    rotateLanes(q, L, body, m, true);
    rotateLanes(q, L, world, m, false);
    clumpSpins(q, L, I, w, m);
    for (int j = 0; j < m; ++j)
      for (int k = 0; k < 3; ++k) {
        ASSERT_EQ(body[k][j], ref_body[j][k]) << "trial " << trial << " body " << j << " toBody";
        ASSERT_EQ(world[k][j], ref_world[j][k]) << "trial " << trial << " body " << j;
        ASSERT_EQ(w[k][j], ref_w[j][k]) << "trial " << trial << " body " << j << " spin " << k;
      }
    freeRotations(q, pi, inv, m, dt);
    for (int j = 0; j < m; ++j) {
      for (int k = 0; k < 4; ++k)
        ASSERT_EQ(q[k][j], ref_q[j][k]) << "trial " << trial << " body " << j << " q" << k;
      for (int k = 0; k < 3; ++k)
        ASSERT_EQ(pi[k][j], ref_pi[j][k]) << "trial " << trial << " body " << j << " pi" << k;
    }
  }
}
