// The pair loop's contact law for several contacts at once: pointVelocity, momentOf,
// hertzMindlinForce and addRollingTorque of contact_frame.hpp and hertz_mindlin.hpp,
// operation for operation, on the lanes of a vector register (GCC vector extensions: two
// doubles in SSE2 on the baseline x86-64, four where the target has AVX). Every lane's result has
// the bits of the one-contact functions (tests/dem/hertz_mindlin_batch_test.cpp): only
// the number of contacts per instruction changes, so the long dependency chain of a
// contact (three square roots and a division in a row) overlaps with its neighbours'.
#pragma once

#include <cmath>

#include "powderbed/materials.hpp"
#include "simd_lanes.hpp"

namespace powderbed::dem {

/// The inputs and outputs of up to kLanes contacts, one array entry per contact (lane). The
/// inputs are the pair loop's: the offset d = centre of b minus centre of a and its square
/// d2 (known touching: d2 < (ra + rb)^2), the radii, each element's offset from its body's
/// centre of mass, the bodies' velocities and spins, the pair's effective radius and mass,
/// its material pair's coefficients, and the tangential history (zero for a new contact).
struct alignas(32) ContactBatch {
  // One vector register's worth (simd_lanes.hpp).
  static constexpr int kLanes = lanes::kLanes;
  double dx[kLanes], dy[kLanes], dz[kLanes], d2[kLanes];
  double ra[kLanes], rb[kLanes];
  double oax[kLanes], oay[kLanes], oaz[kLanes], obx[kLanes], oby[kLanes], obz[kLanes];
  double vax[kLanes], vay[kLanes], vaz[kLanes], wax[kLanes], way[kLanes], waz[kLanes];
  double vbx[kLanes], vby[kLanes], vbz[kLanes], wbx[kLanes], wby[kLanes], wbz[kLanes];
  double r_eff[kLanes], m_eff[kLanes];
  double modulus[kLanes], shear_modulus[kLanes], damping[kLanes], friction[kLanes];
  double surface_energy[kLanes], rolling[kLanes];
  double ux[kLanes], uy[kLanes], uz[kLanes];  // in: history; out: updated history
  // Out: the force on a, the torques on a's body and on b's; the unit normal from a to b
  // and the distance from a's centre to the contact point (ra - overlap / 2).
  double fx[kLanes], fy[kLanes], fz[kLanes];
  double tax[kLanes], tay[kLanes], taz[kLanes], tbx[kLanes], tby[kLanes], tbz[kLanes];
  double nx[kLanes], ny[kLanes], nz[kLanes], la[kLanes];

  /// Lane k's material pair coefficients.
  void setMaterial(int k, const MaterialPair& mp) {
    modulus[k] = mp.effective_modulus, shear_modulus[k] = mp.effective_shear;
    damping[k] = mp.damping_ratio, friction[k] = mp.friction;
    surface_energy[k] = mp.surface_energy, rolling[k] = mp.rolling_friction;
  }
  /// Lane k's tangential history: the contact's, or zero where it was not touching.
  void setHistory(int k, bool touching, double hx, double hy, double hz) {
    ux[k] = touching ? hx : 0.0, uy[k] = touching ? hy : 0.0, uz[k] = touching ? hz : 0.0;
  }
};

namespace batch_detail {

using lanes::load;
using lanes::splat;
using lanes::sqrtOf;
using lanes::store;
using lanes::Vec;

}  // namespace batch_detail

/// Fills the outputs of every lane of `c` (all kLanes of them: pad unused lanes with a
/// copy of a used one). `cohesion`: DMT on (hertzMindlinForce's flag); `dt` the step.
/// kDivide: the normal as d / |d| (the fibre contacts' arithmetic) instead of d times
/// 1 / |d| (the pair loop); the two differ in the last bit.
template <bool kDivide = false>
inline void hertzMindlinBatch(ContactBatch& c, double dt, bool cohesion) {
  using namespace batch_detail;
  const Vec dx = load(c.dx), dy = load(c.dy), dz = load(c.dz), d2 = load(c.d2);
  const Vec ra = load(c.ra), rb = load(c.rb);
  const Vec zero = splat(0.0);
  // Geometry (the pair loop).
  const Vec reach = ra + rb;
  const Vec dist = sqrtOf(d2);
  Vec nx, ny, nz;
  if constexpr (kDivide) {
    nx = dx / dist, ny = dy / dist, nz = dz / dist;
  } else {
    const Vec inv = splat(1.0) / dist;
    nx = dx * inv, ny = dy * inv, nz = dz * inv;
  }
  const Vec overlap = reach - dist;
  const Vec ca = ra - splat(0.5) * overlap, cb = rb - splat(0.5) * overlap;
  store(c.nx, nx), store(c.ny, ny), store(c.nz, nz), store(c.la, ca);
  const Vec aax = load(c.oax) + nx * ca, aay = load(c.oay) + ny * ca, aaz = load(c.oaz) + nz * ca;
  const Vec abx = load(c.obx) - nx * cb, aby = load(c.oby) - ny * cb, abz = load(c.obz) - nz * cb;
  const Vec wax = load(c.wax), way = load(c.way), waz = load(c.waz);
  const Vec wbx = load(c.wbx), wby = load(c.wby), wbz = load(c.wbz);
  // pointVelocity on both sides.
  const Vec pax = load(c.vax) + way * aaz - waz * aay;
  const Vec pay = load(c.vay) + waz * aax - wax * aaz;
  const Vec paz = load(c.vaz) + wax * aay - way * aax;
  const Vec pbx = load(c.vbx) + wby * abz - wbz * aby;
  const Vec pby = load(c.vby) + wbz * abx - wbx * abz;
  const Vec pbz = load(c.vbz) + wbx * aby - wby * abx;
  const Vec vrx = pbx - pax, vry = pby - pay, vrz = pbz - paz;
  // hertzMindlinForce.
  const Vec r_eff = load(c.r_eff), m_eff = load(c.m_eff);
  const Vec sqrt_ru = sqrtOf(r_eff * overlap);
  const Vec kn = splat(2.0) * load(c.modulus) * sqrt_ru;
  const Vec ks = splat(8.0) * load(c.shear_modulus) * sqrt_ru;
  const Vec eta = splat(2.0 * 0.9128709291752769) * load(c.damping) * sqrtOf(m_eff * kn);
  const Vec vn = vrx * nx + vry * ny + vrz * nz;
  const Vec elastic = splat(2.0 / 3.0) * kn * overlap;
  const Vec fn_rep = elastic - eta * vn;
  const Vec fn_cap = fn_rep > zero ? fn_rep : zero;
  const Vec fn =
      fn_rep - (cohesion ? splat(4.0 * M_PI) * r_eff * load(c.surface_energy) : splat(0.0));
  const Vec vtx = vrx - vn * nx, vty = vry - vn * ny, vtz = vrz - vn * nz;
  Vec ux = load(c.ux), uy = load(c.uy), uz = load(c.uz);
  const Vec un = ux * nx + uy * ny + uz * nz;
  ux -= un * nx;
  uy -= un * ny;
  uz -= un * nz;
  const Vec h = splat(dt);
  ux += vtx * h;
  uy += vty * h;
  uz += vtz * h;
  Vec ftx = ks * ux + eta * vtx, fty = ks * uy + eta * vty, ftz = ks * uz + eta * vtz;
  const Vec ft2 = ftx * ftx + fty * fty + ftz * ftz;
  const Vec limit = load(c.friction) * fn_cap;
  const auto slides = ft2 > limit * limit;
  bool any_slides = false;
  for (int k = 0; k < ContactBatch::kLanes; ++k)
    any_slides |= slides[k] != 0;
  if (any_slides) {
    // The Coulomb cap, where it applies; elsewhere the lanes keep their values.
    const Vec s = slides ? (ft2 > zero ? limit / sqrtOf(ft2) : zero) : splat(1.0);
    const auto ks_pos = ks > zero;
    const Vec cx = ftx * s, cy = fty * s, cz = ftz * s;
    ux = slides ? (ks_pos ? (cx - eta * vtx) / ks : zero) : ux;
    uy = slides ? (ks_pos ? (cy - eta * vty) / ks : zero) : uy;
    uz = slides ? (ks_pos ? (cz - eta * vtz) / ks : zero) : uz;
    ftx = slides ? cx : ftx;
    fty = slides ? cy : fty;
    ftz = slides ? cz : ftz;
  }
  store(c.ux, ux), store(c.uy, uy), store(c.uz, uz);
  const Vec fx = -fn * nx + ftx, fy = -fn * ny + fty, fz = -fn * nz + ftz;
  store(c.fx, fx), store(c.fy, fy), store(c.fz, fz);
  // momentOf (a) and reactionMomentOf (b).
  Vec tax = aay * fz - aaz * fy, tay = aaz * fx - aax * fz, taz = aax * fy - aay * fx;
  Vec tbx = -(aby * fz - abz * fy), tby = -(abz * fx - abx * fz), tbz = -(abx * fy - aby * fx);
  // addRollingTorque, in the lanes whose pair has rolling friction and a relative spin.
  const Vec mu_r = load(c.rolling);
  const Vec rwx = wax - wbx, rwy = way - wby, rwz = waz - wbz;
  const Vec w2 = rwx * rwx + rwy * rwy + rwz * rwz;
  const auto rolls = (mu_r > zero) & (w2 > zero);
  bool any_rolls = false;
  for (int k = 0; k < ContactBatch::kLanes; ++k)
    any_rolls |= rolls[k] != 0;
  if (any_rolls) {
    const Vec s = mu_r * r_eff * elastic / sqrtOf(rolls ? w2 : splat(1.0));
    const Vec wn = rwx * nx + rwy * ny + rwz * nz;
    const Vec mx = s * (rwx - wn * nx), my = s * (rwy - wn * ny), mz = s * (rwz - wn * nz);
    tax = rolls ? tax - mx : tax, tay = rolls ? tay - my : tay, taz = rolls ? taz - mz : taz;
    tbx = rolls ? tbx + mx : tbx, tby = rolls ? tby + my : tby, tbz = rolls ? tbz + mz : tbz;
  }
  store(c.tax, tax), store(c.tay, tay), store(c.taz, taz);
  store(c.tbx, tbx), store(c.tby, tby), store(c.tbz, tbz);
}

}  // namespace powderbed::dem
