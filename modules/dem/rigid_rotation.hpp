// Free rotation of an asymmetric rigid body over one step, by the symplectic splitting
// of Dullweber, Leimkuhler and McLachlan (1997, "NO_SQUISH"): exact rotations about the
// principal axes in the sequence x(h/2) y(h/2) z(h) y(h/2) x(h/2). Each sub-rotation
// turns the body and counter-turns its body-frame angular momentum, so the world
// angular momentum is conserved exactly (to round-off) when no torque acts, and the
// energy error stays bounded.
#pragma once

#include <cmath>

#include "simd_lanes.hpp"

namespace powderbed::dem {

namespace rotation_detail {
// The series of sinCos: sin to x^7, cos to x^8, below kSeriesLimit rad.
inline constexpr double kSeriesLimit = 0.01;
inline constexpr double s3 = -1.0 / 6.0, s5 = 1.0 / 120.0, s7 = -1.0 / 5040.0;
inline constexpr double c2 = -0.5, c4 = 1.0 / 24.0, c6 = -1.0 / 720.0, c8 = 1.0 / 40320.0;
}  // namespace rotation_detail

/// sin and cos of x. A clump turns by |w| dt / 2, about 1e-5 rad a step, where libm's
/// sincos is most of the integrator's time; below 0.01 rad the Taylor series to x^7 and
/// x^8 is exact to well below an ulp (the next terms are under 1e-22 of the result).
inline void sinCos(double x, double& s, double& c) {
  using namespace rotation_detail;
  if (std::abs(x) < kSeriesLimit) {
    const double x2 = x * x;
    s = x + x * x2 * (s3 + x2 * (s5 + x2 * s7));
    c = 1.0 + x2 * (c2 + x2 * (c4 + x2 * (c6 + x2 * c8)));
  } else {
    s = std::sin(x);
    c = std::cos(x);
  }
}

/// q: body -> world unit quaternion (w, x, y, z); pi: body-frame angular momentum;
/// inv_i: inverse principal moments. Advances both by `dt`.
inline void freeRotation(double q[4], double pi[3], const double inv_i[3], double dt) {
  auto sub = [&](int axis, double h) {
    const double phi = h * pi[axis] * inv_i[axis];
    double c, s, ch, sh;
    sinCos(phi, s, c);
    sinCos(0.5 * phi, sh, ch);
    // pi <- R_axis(-phi) pi (the other two components rotate).
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;
    const double pa = pi[a], pb = pi[b];
    pi[a] = c * pa + s * pb;
    pi[b] = -s * pa + c * pb;
    // q <- q * (cos(phi/2), sin(phi/2) e_axis)
    double r[4] = {ch, 0, 0, 0};
    r[1 + axis] = sh;
    const double w = q[0] * r[0] - q[1] * r[1] - q[2] * r[2] - q[3] * r[3];
    const double x = q[0] * r[1] + q[1] * r[0] + q[2] * r[3] - q[3] * r[2];
    const double y = q[0] * r[2] - q[1] * r[3] + q[2] * r[0] + q[3] * r[1];
    const double z = q[0] * r[3] + q[1] * r[2] - q[2] * r[1] + q[3] * r[0];
    q[0] = w, q[1] = x, q[2] = y, q[3] = z;
  };
  sub(0, 0.5 * dt);
  sub(1, 0.5 * dt);
  sub(2, dt);
  sub(1, 0.5 * dt);
  sub(0, 0.5 * dt);
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (int k = 0; k < 4; ++k)
    q[k] /= norm;
}

/// sinCos on every lane: the series where |x| < 0.01, libm's sin and cos on the lanes
/// where it is not (the same bits as sinCos lane by lane).
inline void sinCosLanes(lanes::Vec x, lanes::Vec& s, lanes::Vec& c) {
  using lanes::splat;
  using namespace rotation_detail;
  const lanes::Vec x2 = x * x;
  s = x + x * x2 * (splat(s3) + x2 * (splat(s5) + x2 * splat(s7)));
  c = splat(1.0) + x2 * (splat(c2) + x2 * (splat(c4) + x2 * (splat(c6) + x2 * splat(c8))));
  for (int k = 0; k < lanes::kLanes; ++k)
    if (!(std::abs(x[k]) < kSeriesLimit)) s[k] = std::sin(x[k]), c[k] = std::cos(x[k]);
}

/// The number of entries of a block of m bodies that the lane functions below compute:
/// m rounded up to whole vector registers.
inline int laneEntries(int m) {
  return (m + lanes::kLanes - 1) / lanes::kLanes * lanes::kLanes;
}

/// The rotation of freeRotation for `m` bodies at once (m <= B; B a multiple of
/// lanes::kLanes), a vector register of bodies at a time and stage by stage: every body's
/// sub-rotation about x, then every body's about y, and so on. Each body's arithmetic is
/// freeRotation's, operation for operation (the same bits); the dependency chains of the
/// bodies (each sub-rotation needs the one before) overlap in the core. q[k][j], pi[k][j]
/// and inv_i[k][j] hold component k of body j; the entries from m to laneEntries(m) are
/// computed too, and must hold numbers (a body at rest).
template <int B>
inline void freeRotations(double (&q)[4][B], double (&pi)[3][B], const double (&inv_i)[3][B], int m,
                          double dt) {
  using lanes::kLanes;
  using lanes::load;
  using lanes::splat;
  using lanes::store;
  using lanes::Vec;
  static_assert(B % kLanes == 0, "a block is whole vector registers");
  const int n = laneEntries(m);
  auto stage = [&](int axis, double h) {
    const int a = (axis + 1) % 3, bb = (axis + 2) % 3;
    for (int j = 0; j < n; j += kLanes) {
      const Vec phi = splat(h) * load(&pi[axis][j]) * load(&inv_i[axis][j]);
      Vec c, s, ch, sh;
      sinCosLanes(phi, s, c);
      sinCosLanes(splat(0.5) * phi, sh, ch);
      const Vec pa = load(&pi[a][j]), pb = load(&pi[bb][j]);
      store(&pi[a][j], c * pa + s * pb);
      store(&pi[bb][j], -s * pa + c * pb);
      // q <- q * r with r = (ch, sh e_axis), zero terms and all, as freeRotation.
      Vec r[4] = {ch, splat(0.0), splat(0.0), splat(0.0)};
      r[1 + axis] = sh;
      const Vec q0 = load(&q[0][j]), q1 = load(&q[1][j]), q2 = load(&q[2][j]), q3 = load(&q[3][j]);
      store(&q[0][j], q0 * r[0] - q1 * r[1] - q2 * r[2] - q3 * r[3]);
      store(&q[1][j], q0 * r[1] + q1 * r[0] + q2 * r[3] - q3 * r[2]);
      store(&q[2][j], q0 * r[2] - q1 * r[3] + q2 * r[0] + q3 * r[1]);
      store(&q[3][j], q0 * r[3] + q1 * r[2] - q2 * r[1] + q3 * r[0]);
    }
  };
  stage(0, 0.5 * dt);
  stage(1, 0.5 * dt);
  stage(2, dt);
  stage(1, 0.5 * dt);
  stage(0, 0.5 * dt);
  for (int j = 0; j < n; j += kLanes) {
    const Vec q0 = load(&q[0][j]), q1 = load(&q[1][j]), q2 = load(&q[2][j]), q3 = load(&q[3][j]);
    const Vec norm = lanes::sqrtOf(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3);
    store(&q[0][j], q0 / norm), store(&q[1][j], q1 / norm);
    store(&q[2][j], q2 / norm), store(&q[3][j], q3 / norm);
  }
}

/// toWorld, or toBody where `to_body` (its conjugate is exact), for bodies j < m of a
/// block, a register at a time: toWorld's operations on each lane, the entries up to
/// laneEntries(m) too. out may not be v.
template <int B>
inline void rotateLanes(const double (&q)[4][B], const double (&v)[3][B], double (&out)[3][B],
                        int m, bool to_body) {
  using lanes::kLanes;
  using lanes::load;
  using lanes::store;
  using lanes::Vec;
  static_assert(B % kLanes == 0, "a block is whole vector registers");
  const Vec two = lanes::splat(2.0);
  for (int j = 0; j < m; j += kLanes) {
    const Vec w = load(&q[0][j]);
    Vec x = load(&q[1][j]), y = load(&q[2][j]), z = load(&q[3][j]);
    if (to_body) x = -x, y = -y, z = -z;
    const Vec v0 = load(&v[0][j]), v1 = load(&v[1][j]), v2 = load(&v[2][j]);
    const Vec tx = two * (y * v2 - z * v1), ty = two * (z * v0 - x * v2),
              tz = two * (x * v1 - y * v0);
    store(&out[0][j], v0 + w * tx + (y * tz - z * ty));
    store(&out[1][j], v1 + w * ty + (z * tx - x * tz));
    store(&out[2][j], v2 + w * tz + (x * ty - y * tx));
  }
}

/// A clump's spin from its world angular momentum L (the integrator's updateClumpSpin),
/// w = R (I^-1 (R^T L)) with I the principal moments, for bodies j < m of a block (the
/// entries up to laneEntries(m) too).
template <int B>
inline void clumpSpins(const double (&q)[4][B], const double (&L)[3][B], const double (&I)[3][B],
                       double (&w)[3][B], int m) {
  double pb[3][B];
  rotateLanes(q, L, pb, m, true);
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < m; j += lanes::kLanes)
      lanes::store(&pb[k][j], lanes::load(&pb[k][j]) / lanes::load(&I[k][j]));
  rotateLanes(q, pb, w, m, false);
}

/// v_world = R(q) v_body.
inline void toWorld(const double q[4], const double v[3], double out[3]) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double tx = 2 * (y * v[2] - z * v[1]), ty = 2 * (z * v[0] - x * v[2]),
               tz = 2 * (x * v[1] - y * v[0]);
  out[0] = v[0] + w * tx + (y * tz - z * ty);
  out[1] = v[1] + w * ty + (z * tx - x * tz);
  out[2] = v[2] + w * tz + (x * ty - y * tx);
}

/// v_body = R(q)^T v_world.
inline void toBody(const double q[4], const double v[3], double out[3]) {
  const double qc[4] = {q[0], -q[1], -q[2], -q[3]};
  toWorld(qc, v, out);
}

}  // namespace powderbed::dem
