// The fibre bonds' batched load (fibre_bond_batch.hpp) against the one-bond function it
// must reproduce bit for bit (bondForce, fibre_bond.hpp), lane by lane: fresh bonds (no
// shear or bending state to rescale), loaded ones, a state that lies along the bond (it
// projects to exactly zero and keeps no magnitude), stretched and compressed bonds. The
// one-bond function itself is tested against beam theory in dem_fibre_test.cpp.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "dem/fibre_bond.hpp"
#include "dem/fibre_bond_batch.hpp"

using namespace powderbed::dem;

namespace {

struct Bond {
  double d[3], l0, va[3], vb[3], wa[3], wb[3];
  BondStiffness k;
  BondState st;
};

bool sameBits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

class Maker {
 public:
  explicit Maker(unsigned seed) : rng_(seed) {}
  double uni(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }

  Bond bond(int kind) {
    Bond x{};
    const double l0 = uni(10e-6, 60e-6), r = uni(3e-6, 8e-6);
    x.l0 = l0;
    double len = 0.0;
    for (double& c : x.d)
      c = uni(-1.0, 1.0), len += c * c;
    len = std::sqrt(len);
    const double l = l0 * uni(0.98, 1.02);  // stretched or compressed
    for (double& c : x.d)
      c *= l / len;
    for (int c = 0; c < 3; ++c) {
      x.va[c] = uni(-0.2, 0.2), x.vb[c] = uni(-0.2, 0.2);
      x.wa[c] = uni(-3e3, 3e3), x.wb[c] = uni(-3e3, 3e3);
    }
    x.k = bondStiffness(72e9, 30e9, r, l0, uni(1e-12, 1e-11), uni(1e-22, 1e-21), 0.2);
    if (kind == 1) {  // loaded: shear force, twist and bending moment of some size
      for (int c = 0; c < 3; ++c)
        x.st.fs[c] = uni(-1e-4, 1e-4), x.st.mb[c] = uni(-1e-9, 1e-9);
      x.st.twist = uni(-1e-9, 1e-9);
    } else if (kind == 2) {  // the state along the bond: projects to exactly zero
      x.d[0] = l, x.d[1] = x.d[2] = 0.0;
      x.st.fs[0] = 3e-5, x.st.mb[0] = -2e-10;
    }
    return x;
  }

 private:
  std::mt19937_64 rng_;
};

void expectBondMatches(const Bond& x, const BondBatch& batch, int lane, double dt) {
  BondState st = x.st;
  const BondLoad want = bondForce(x.d, x.l0, x.va, x.vb, x.wa, x.wb, x.k, dt, st);
  BondState got_st;
  BondLoad got;
  batch.get(lane, got_st, got);
  for (int c = 0; c < 3; ++c) {
    EXPECT_TRUE(sameBits(got.f[c], want.f[c])) << "lane " << lane << " f" << c;
    EXPECT_TRUE(sameBits(got.ta[c], want.ta[c])) << "lane " << lane << " ta" << c;
    EXPECT_TRUE(sameBits(got.tb[c], want.tb[c])) << "lane " << lane << " tb" << c;
    EXPECT_TRUE(sameBits(got_st.fs[c], st.fs[c])) << "lane " << lane << " fs" << c;
    EXPECT_TRUE(sameBits(got_st.mb[c], st.mb[c])) << "lane " << lane << " mb" << c;
  }
  EXPECT_TRUE(sameBits(got_st.twist, st.twist)) << "lane " << lane;
}

}  // namespace

TEST(BondBatch, EveryLaneHasTheBitsOfTheOneBondLoad) {
  constexpr int L = BondBatch::kLanes;
  const double dt = 5.07e-9;
  Maker make(11);
  for (int round = 0; round < 300; ++round) {
    std::vector<Bond> bonds;
    for (int q = 0; q < L; ++q)
      bonds.push_back(make.bond((round + q) % 3));
    BondBatch batch;
    for (int q = 0; q < L; ++q) {
      const Bond& x = bonds[static_cast<std::size_t>(q)];
      batch.set(q, x.d, x.l0, x.va, x.vb, x.wa, x.wb, x.k, x.st);
    }
    bondForceBatch(batch, dt);
    for (int q = 0; q < L; ++q)
      expectBondMatches(bonds[static_cast<std::size_t>(q)], batch, q, dt);
  }
}

// A state along the bond keeps nothing, in the batch as in the one-bond load (the rescale
// is skipped where nothing is left, not divided by zero), whichever lane it is in.
TEST(BondBatch, AStateAlongTheBondIsDroppedOnEveryLane) {
  constexpr int L = BondBatch::kLanes;
  Maker make(5);
  const Bond along = make.bond(2);
  for (int lane = 0; lane < L; ++lane) {
    BondBatch batch;
    std::vector<Bond> bonds;
    for (int q = 0; q < L; ++q) {
      bonds.push_back(q == lane ? along : make.bond(1));
      const Bond& x = bonds.back();
      batch.set(q, x.d, x.l0, x.va, x.vb, x.wa, x.wb, x.k, x.st);
    }
    bondForceBatch(batch, 1e-8);
    for (int q = 0; q < L; ++q)
      expectBondMatches(bonds[static_cast<std::size_t>(q)], batch, q, 1e-8);
    // The step's own increment is all the state has: along the x axis nothing was kept.
    BondState st;
    BondLoad load;
    batch.get(lane, st, load);
    BondState fresh{};
    BondState fresh_after = fresh;
    Bond y = along;
    y.st = fresh;
    (void)bondForce(y.d, y.l0, y.va, y.vb, y.wa, y.wb, y.k, 1e-8, fresh_after);
    for (int c = 0; c < 3; ++c) {
      EXPECT_TRUE(sameBits(st.fs[c], fresh_after.fs[c])) << c;
      EXPECT_TRUE(sameBits(st.mb[c], fresh_after.mb[c])) << c;
    }
  }
}
