// Powder generator: templates against analytic values and an independent fine grid,
// size distributions against their definitions, weight fraction at the spec's Figure 7
// case, overlap-free placement checked by brute force, seeding, bad input.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <fstream>

#include "lattice/lattice.hpp"
#include "powder_generator/placement.hpp"
#include "powder_generator/powder_generator.hpp"
#include "powder_generator/shape_library.hpp"
#include "powder_generator/size_distribution.hpp"
#include "powderbed/builtin_modules.hpp"
#include "powderbed/geometry.hpp"
#include "powderbed/interrupt.hpp"
#include "powderbed/mass_properties.hpp"
#include "powderbed/pipeline.hpp"
#include "run_node.hpp"
#include "test_util.hpp"

using namespace powderbed;
using powderbed::testing::TempDir;

namespace {

struct GenRun {
  BodyStore bodies;
  std::map<std::string, double> metrics;
};

GenRun generate(const std::string& params, std::uint64_t seed = 1, const BodyStore* base = nullptr,
                const TempDir* dir = nullptr) {
  ModuleRegistry reg;
  initialize(reg);
  std::string text = "nodes:\n  gen:\n    module: powder_generator\n    params:\n";
  std::stringstream ss(params);
  std::string line;
  while (std::getline(ss, line))
    text += "      " + line + "\n";
  TempDir own("gen");
  const TempDir& where = dir ? *dir : own;
  const std::string file = where.write("gen.yaml", text);
  const PipelineSpec spec = parsePipeline(loadConfigFile(file), file);
  std::map<std::string, std::shared_ptr<const Product>> inputs;
  if (base) {
    auto b = std::make_shared<ParticlesProduct>();
    b->bodies = *base;
    inputs["base"] = b;
  }
  MaterialTable mats;
  powderbed::testing::NodeRun run =
      powderbed::testing::runNodeByHand(reg, spec, "gen", mats, where.path(), seed, inputs);
  GenRun r;
  r.bodies =
      std::dynamic_pointer_cast<const ParticlesProduct>(run.io.outputs()["particles"])->bodies;
  r.metrics = run.metrics;
  return r;
}

// What generating with these parameters throws, or "no error".
std::string generateError(const std::string& params) {
  try {
    generate(params);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no error";
}

// The key a bad input is refused on ("" when it is not a parameter's error).
std::string generateErrorKey(const std::string& params) {
  try {
    generate(params);
  } catch (const ParamError& e) {
    return e.key();
  } catch (const std::exception&) {
  }
  return "";
}

// Independent check of a member set: a fine grid of its own (not clumpMassProperties),
// volume and principal moments about the centre of mass, unit density.
struct Fine {
  double volume;
  Eigen::Vector3d com, moments;
};
Fine fineGrid(const std::vector<ClumpMember>& m, int n) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (const auto& s : m)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], s.offset[k] - s.radius);
      hi[k] = std::max(hi[k], s.offset[k] + s.radius);
    }
  const double h = (hi - lo).maxCoeff() / n;
  double v = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  for (double z = lo[2] + h / 2; z < hi[2]; z += h)
    for (double y = lo[1] + h / 2; y < hi[1]; y += h)
      for (double x = lo[0] + h / 2; x < hi[0]; x += h) {
        bool in = false;
        for (const auto& s : m) {
          const double dx = x - s.offset[0], dy = y - s.offset[1], dz = z - s.offset[2];
          if (dx * dx + dy * dy + dz * dz < s.radius * s.radius) {
            in = true;
            break;
          }
        }
        if (!in) continue;
        const Eigen::Vector3d p(x, y, z);
        v += 1;
        first += p;
        second += p * p.transpose();
      }
  Fine f;
  const double dv = h * h * h;
  f.volume = v * dv;
  f.com = first / v;
  const Eigen::Matrix3d cov = second * dv - f.volume * f.com * f.com.transpose();
  const Eigen::Matrix3d inertia = cov.trace() * Eigen::Matrix3d::Identity() - cov;
  f.moments = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(inertia).eigenvalues();
  return f;
}

}  // namespace

TEST(Geometry, SegmentClosestPointsCrossingParallelAndEndCaps) {
  // Crossing at right angles, 2 apart in z.
  auto c = closestPointsOnSegments({-1, 0, 0}, {1, 0, 0}, {0.5, -1, 2}, {0.5, 1, 2});
  EXPECT_NEAR(c.s, 0.75, 1e-12);
  EXPECT_NEAR(c.t, 0.5, 1e-12);
  EXPECT_NEAR(c.distance_squared, 4.0, 1e-12);
  // Parallel, overlapping in [0.5, 1]: the middle of the shared range, distance 1.
  c = closestPointsOnSegments({0, 0, 0}, {1, 0, 0}, {0.5, 1, 0}, {1.5, 1, 0});
  EXPECT_NEAR(c.s, 0.75, 1e-12);
  EXPECT_NEAR(c.t, 0.25, 1e-12);
  EXPECT_NEAR(c.distance_squared, 1.0, 1e-12);
  // Parallel, end to end with a gap: ends meet.
  c = closestPointsOnSegments({0, 0, 0}, {1, 0, 0}, {3, 0, 0}, {2, 0, 0});
  EXPECT_NEAR(c.s, 1.0, 1e-12);
  EXPECT_NEAR(c.t, 1.0, 1e-12);
  EXPECT_NEAR(c.distance_squared, 1.0, 1e-12);
  // End cap: a T with the stem ending short of the bar.
  c = closestPointsOnSegments({-1, 0, 0}, {1, 0, 0}, {0.3, 0.5, 0}, {0.3, 3, 0});
  EXPECT_NEAR(c.s, 0.65, 1e-12);
  EXPECT_NEAR(c.t, 0.0, 1e-12);
  EXPECT_NEAR(c.distance_squared, 0.25, 1e-12);
  // Degenerate (a point) against a segment.
  c = closestPointsOnSegments({0, 2, 0}, {0, 2, 0}, {-1, 0, 0}, {1, 0, 0});
  EXPECT_NEAR(c.t, 0.5, 1e-12);
  EXPECT_NEAR(c.distance_squared, 4.0, 1e-12);
}

TEST(ShapeLibrary, EnclosingBallOfKnownSets) {
  // Two spheres on a line: from -1 to 5.
  Ball b = minimalEnclosingBall({{{0, 0, 0}, 1}, {{3, 0, 0}, 2}});
  EXPECT_NEAR(b.radius, 3.0, 1e-12);
  EXPECT_NEAR(b.centre[0], 2.0, 1e-12);
  // A small sphere inside a large one.
  b = minimalEnclosingBall({{{0, 0, 0}, 2}, {{0.5, 0, 0}, 1}});
  EXPECT_NEAR(b.radius, 2.0, 1e-12);
  // Equilateral triangle of unit spheres, circumradius 1: radius 2.
  b = minimalEnclosingBall(
      {{{1, 0, 0}, 1}, {{-0.5, std::sqrt(0.75), 0}, 1}, {{-0.5, -std::sqrt(0.75), 0}, 1}});
  EXPECT_NEAR(b.radius, 2.0, 1e-12);
  // Regular tetrahedron of unit spheres at distance 1 from the centre.
  const double a = 1 / std::sqrt(3.0);
  b = minimalEnclosingBall({{{a, a, a}, 1}, {{a, -a, -a}, 1}, {{-a, a, -a}, 1}, {{-a, -a, a}, 1}});
  EXPECT_NEAR(b.radius, 2.0, 1e-12);
  EXPECT_NEAR(std::hypot(b.centre[0], b.centre[1], b.centre[2]), 0.0, 1e-12);
}

TEST(ShapeLibrary, NineShippedTemplatesMatchAnalyticAndAnIndependentFineGrid) {
  const auto lib = loadShapeLibrary(dataDir() / "shapes" / "pa12");
  ASSERT_EQ(lib.size(), 9u);
  for (const auto& t : lib) {
    // Unit enclosing diameter: every member inside radius 0.5, one touching it.
    double reach = 0;
    for (const auto& m : t.members)
      reach = std::max(reach, std::hypot(m.offset[0], m.offset[1], m.offset[2]) + m.radius);
    EXPECT_NEAR(reach, 0.5, 1e-9) << t.name;
    const Fine f = fineGrid(t.members, 300);
    EXPECT_NEAR(t.volume / f.volume, 1.0, 3e-3) << t.name;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(t.centre_of_mass[k], f.com[k], 2e-3) << t.name;
      EXPECT_NEAR(t.principal_inertia[k] / f.moments[k], 1.0, 5e-3) << t.name << " axis " << k;
    }
  }
  // Shape 1, a sphere of diameter 1: V = pi/6, I = (2/5) m r^2 = pi/60.
  EXPECT_NEAR(lib[0].volume / (M_PI / 6), 1.0, 3e-3);
  EXPECT_NEAR(lib[0].principal_inertia[0] / (M_PI / 60), 1.0, 5e-3);
  // Shape 2, two unit spheres 0.9 apart: V = 2 (4/3 pi) - lens, lens = pi (4r + d)(2r - d)^2 / 12,
  // scaled by the enclosing diameter 2.9.
  const double lens = M_PI * (4 + 0.9) * (2 - 0.9) * (2 - 0.9) / 12;
  EXPECT_NEAR(lib[1].volume / ((8.0 / 3.0 * M_PI - lens) / std::pow(2.9, 3)), 1.0, 3e-3);
  // The spec's rule needs small members only in shapes 6-9.
  for (int k = 0; k < 5; ++k)
    EXPECT_GT(lib[k].min_member_radius, 0.25) << lib[k].name;
  for (int k = 5; k < 9; ++k)
    EXPECT_LT(lib[k].min_member_radius, 0.2) << lib[k].name;
}

TEST(ShapeLibrary, SphereFillingKeepsTheSolidsVolume) {
  SuperquadricSpec e;
  e.semi_axes = {1.0, 0.7, 0.5};
  e.spheres = 10;
  EXPECT_NEAR(superquadricVolume(e), 4.0 / 3.0 * M_PI * 0.35, 1e-12);
  const SphereFillResult r = sphereFill("ellipsoid", e);
  EXPECT_EQ(r.shape.members.size(), 10u);
  EXPECT_LT(std::abs(r.volume_error), 0.005) << r.volume_error;
  std::printf("ellipsoid, 10 spheres: volume error %.3g %%, shape error %.3g %%\n",
              100 * r.volume_error, 100 * r.shape_error);
  // More spheres follow the surface better.
  e.spheres = 20;
  const SphereFillResult r30 = sphereFill("ellipsoid", e);
  std::printf("ellipsoid, 20 spheres: volume error %.3g %%, shape error %.3g %%\n",
              100 * r30.volume_error, 100 * r30.shape_error);
  EXPECT_LT(std::abs(r30.volume_error), 0.005);
  EXPECT_LT(r30.shape_error, r.shape_error);
  // A blocky superquadric: n -> infinity tends to the box 8abc.
  SuperquadricSpec q;
  q.semi_axes = {1, 1, 1};
  q.exponent = 40;
  EXPECT_NEAR(superquadricVolume(q) / 8.0, 1.0, 0.05);
  q.exponent = 4;
  q.spheres = 12;
  const SphereFillResult s = sphereFill("cubeish", q);
  EXPECT_LT(std::abs(s.volume_error), 0.005) << s.volume_error;
}

TEST(SizeDistribution, LognormalByVolumeAndItsNumberCounterpart) {
  const double median = 56e-6, sigma = 0.36;
  const auto d = SizeDistribution::lognormal(median, sigma, SizeBasis::kVolume, 10e-6, 300e-6);
  for (double x : {30e-6, 56e-6, 90e-6})
    EXPECT_NEAR(d.cdfVolume(x), 0.5 * std::erfc(-std::log(x / median) / (sigma * std::sqrt(2.0))),
                2e-4);
  // Hatch-Choate: the number median is exp(-3 sigma^2) times the volume median.
  EXPECT_NEAR(d.quantile(0.5, 0) / (median * std::exp(-3 * sigma * sigma)), 1.0, 2e-3);
  EXPECT_NEAR(d.quantile(0.5, 3) / median, 1.0, 1e-3);
}

TEST(SizeDistribution, SamplesPassTheKolmogorovSmirnovTestAt5000) {
  const auto d =
      SizeDistribution::fromCsv(dataDir() / "psd" / "pa12_default.csv", SizeBasis::kVolume);
  std::mt19937_64 rng(42);
  std::vector<double> s(5000);
  for (double& x : s)
    x = d.sample(rng);
  const double ks = ksStatistic(s, [&](double x) { return d.cdfNumber(x); });
  EXPECT_LT(ks, ksCritical1Percent(5000)) << ks;
  // And the test has teeth: the same samples against the volume CDF fail it.
  EXPECT_GT(ksStatistic(s, [&](double x) { return d.cdfVolume(x); }), ksCritical1Percent(5000));
  // The shipped table's D50 by volume is the 56 um it says.
  EXPECT_NEAR(d.quantile(0.5, 3) * 1e6, 56.0, 0.5);
}

// A table cut above a size (size_max): the same shape below the cut, renormalised, no
// size above it; a cut at or above the largest size is the table itself.
TEST(SizeDistribution, ATableCutAboveASizeKeepsItsShapeBelow) {
  const auto d =
      SizeDistribution::fromCsv(dataDir() / "psd" / "pa12_default.csv", SizeBasis::kVolume);
  const double hi = 105e-6;
  const auto c = d.truncatedAbove(hi);
  EXPECT_DOUBLE_EQ(c.maxSize(), hi);
  EXPECT_DOUBLE_EQ(c.minSize(), d.minSize());
  for (double x : {20e-6, 40e-6, 56e-6, 80e-6, 100e-6}) {
    EXPECT_NEAR(c.cdfVolume(x), d.cdfVolume(x) / d.cdfVolume(hi), 1e-12) << x;
    EXPECT_NEAR(c.cdfNumber(x), d.cdfNumber(x) / d.cdfNumber(hi), 1e-12) << x;
  }
  std::mt19937_64 rng(7);
  std::vector<double> s(5000);
  for (double& x : s) {
    x = c.sample(rng);
    ASSERT_LE(x, hi);
  }
  EXPECT_LT(ksStatistic(s, [&](double x) { return c.cdfNumber(x); }), ksCritical1Percent(5000));
  EXPECT_DOUBLE_EQ(d.truncatedAbove(1e-3).maxSize(), d.maxSize());
  EXPECT_THROW(d.truncatedAbove(0.5 * d.minSize()), std::invalid_argument);
}

TEST(SizeDistribution, AScaledTableKeepsItsShapeAtTheNewScale) {
  const auto d =
      SizeDistribution::fromCsv(dataDir() / "psd" / "pa12_default.csv", SizeBasis::kVolume);
  const double k = 1.27;
  const auto c = d.scaled(k);
  EXPECT_NEAR(c.minSize(), k * d.minSize(), 1e-18);
  EXPECT_NEAR(c.maxSize(), k * d.maxSize(), 1e-18);
  for (double x : {20e-6, 40e-6, 56e-6, 80e-6, 100e-6}) {
    EXPECT_NEAR(c.cdfVolume(k * x), d.cdfVolume(x), 1e-12) << x;
    EXPECT_NEAR(c.cdfNumber(k * x), d.cdfNumber(x), 1e-12) << x;
  }
  for (double q : {0.1, 0.5, 0.9})
    EXPECT_NEAR(c.quantile(q, 3) / d.quantile(q, 3), k, 1e-9) << q;
  EXPECT_THROW(d.scaled(0.0), std::invalid_argument);
}

TEST(SizeDistribution, BadTablesAreRefusedWithTheirLine) {
  TempDir t("psd");
  auto err = [&](const std::string& body) {
    try {
      SizeDistribution::fromCsv(t.write("p.csv", body), SizeBasis::kVolume);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(err("# nothing\n").find("the table is empty"), std::string::npos);
  EXPECT_NE(err("size [um], cumulative [%]\n").find("no rows"), std::string::npos);
  EXPECT_NE(
      err("size [um], cumulative [%]\n10, 0\n-20, 50\n").find("p.csv:3: size -20 is not positive"),
      std::string::npos);
  EXPECT_NE(err("size [um], cumulative [%]\n10, 0\n20, 120\n")
                .find("p.csv:3: cumulative fraction 120 lies outside 0..100 %"),
            std::string::npos);
  EXPECT_NE(err("size [um], cumulative [%]\n10, 0\n20, 60\n30, 40\n").find("decreases"),
            std::string::npos);
  EXPECT_NE(err("size [kg], cumulative [%]\n10, 0\n").find("needs a length unit"),
            std::string::npos);
  EXPECT_NE(err("size, cumulative\n").find("no unit in brackets"), std::string::npos);
  EXPECT_NE(
      err("size [um], cumulative [%]\n10, 0\n20, abc\n").find("p.csv:3: 'abc' is not a number"),
      std::string::npos);
}

TEST(PowderGenerator, Figure7CaseHitsTheWeightFractionAndTheSpecsShapeRule) {
  // 4,500 PA12 particles with w = 20 % glass fibres (spec Section 3.2). A loose cloud, so
  // the test spends its time on counting, not on packing.
  const GenRun r = generate(
      "polymer_count: 4500\nfibre_weight_fraction: 20 %\nsolid_fraction: 10 %\n"
      "region_x: [0 um, 2000 um]\nregion_y: [0 um, 650 um]\n");
  EXPECT_EQ(r.metrics.at("polymer_count"), 4500);
  EXPECT_NEAR(r.metrics.at("fibre_weight_fraction"), 0.20, 0.002);
  EXPECT_LT(r.metrics.at("size_ks_statistic"), r.metrics.at("size_ks_critical_1pct"));
  // Recount from the bodies themselves: fibre mass over total mass.
  double mf = 0, mp = 0;
  long long fibres = 0;
  for (std::size_t i = 0; i < r.bodies.size(); ++i)
    (r.bodies.kind[i] == BodyKind::kFibreNode ? mf : mp) += r.bodies.mass[i];
  fibres = static_cast<long long>(r.bodies.fibreCount());
  EXPECT_NEAR(mf / (mf + mp), 0.20, 0.002);
  EXPECT_EQ(fibres, static_cast<long long>(r.metrics.at("fibre_count")));
  // Fibres: d = 8 um, tip-to-tip 80..120 um, two nodes of half the mass each.
  for (std::size_t f = 0; f < r.bodies.fibreCount(); ++f) {
    EXPECT_DOUBLE_EQ(r.bodies.fibre_radius[f], 4e-6);
    const double l = r.bodies.bond_rest_length[r.bodies.fibre_first_bond[f]] + 8e-6;
    EXPECT_GE(l, 80e-6 - 1e-12);
    EXPECT_LE(l, 120e-6 + 1e-12);
  }
  // Below 35 um only shapes 1-5 (spheres and clumps of at most 4 members); above, all
  // nine, equally.
  long long small_big_clumps = 0, big = 0, big_many = 0;
  for (std::size_t i = 0; i < r.bodies.size(); ++i) {
    if (r.bodies.kind[i] != BodyKind::kClump) continue;
    std::vector<ClumpMember> m;
    for (int k = r.bodies.member_first[i]; k < r.bodies.member_first[i] + r.bodies.member_count[i];
         ++k)
      m.push_back({{r.bodies.member_ox[k], r.bodies.member_oy[k], r.bodies.member_oz[k]},
                   r.bodies.member_r[k]});
    const double size = 2 * minimalEnclosingBall(m).radius;
    if (size < 35e-6 - 1e-12 && m.size() > 4) ++small_big_clumps;
    if (size >= 35e-6) {
      ++big;
      big_many += m.size() > 4;
    }
  }
  EXPECT_EQ(small_big_clumps, 0);
  // Shapes 6-9 have 5, 5, 7 and 6 members: 4 of the 8 clump shapes used at these sizes.
  EXPECT_NEAR(static_cast<double>(big_many) / big, 0.5, 0.02);
}

namespace {
// Brute force over every pair of contact primitives: the smallest gap found.
double smallestGap(const BodyStore& b, double* rmin, std::size_t skip_below = 0) {
  std::vector<Primitive> p;
  std::vector<std::int32_t> owner;
  storePrimitives(b, p, owner);
  double worst = 1e9;
  *rmin = 1e9;
  for (std::size_t i = 0; i < p.size(); ++i) {
    *rmin = std::min(*rmin, p[i].r);
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      if (owner[i] == owner[j]) continue;
      // Pairs of base bodies (a lattice whose spheres touch) are not the generator's.
      if (static_cast<std::size_t>(owner[i]) < skip_below &&
          static_cast<std::size_t>(owner[j]) < skip_below)
        continue;
      if (b.kind[owner[i]] == BodyKind::kFibreNode && b.kind[owner[j]] == BodyKind::kFibreNode &&
          b.fibre[owner[i]] == b.fibre[owner[j]])
        continue;
      const auto c = closestPointsOnSegments(p[i].a, p[i].b, p[j].a, p[j].b);
      worst = std::min(worst, std::sqrt(c.distance_squared) - p[i].r - p[j].r);
    }
  }
  return worst;
}
}  // namespace

TEST(PowderGenerator, CloudAtTheSpecsSolidFractionHasNoOverlaps) {
  const GenRun r = generate(
      "polymer_count: 400\nfibre_weight_fraction: 20 %\nsolid_fraction: 45 %\n"
      "region_x: [0 um, 400 um]\nregion_y: [0 um, 400 um]\n");
  EXPECT_NEAR(r.metrics.at("solid_fraction"), 0.45, 1e-9);
  // 0.45 is beyond random insertion with fibres: it had to compress, and says so.
  EXPECT_EQ(r.metrics.at("placement_compressed"), 1.0);
  double rmin = 0;
  const double gap = smallestGap(r.bodies, &rmin);
  EXPECT_GT(gap, -1e-6 * rmin) << rmin;
  // Everything inside the region.
  const double top = r.metrics.at("region_height");
  std::vector<Primitive> p;
  std::vector<std::int32_t> owner;
  storePrimitives(r.bodies, p, owner);
  for (const auto& q : p)
    for (const auto& e : {q.a, q.b}) {
      EXPECT_GE(e[0] - q.r, -1e-12);
      EXPECT_LE(e[0] + q.r, 400e-6 + 1e-12);
      EXPECT_GE(e[2] - q.r, -1e-12);
      EXPECT_LE(e[2] + q.r, top + 1e-12);
    }
}

TEST(PowderGenerator, LooseCloudIsPlacedByInsertionAloneAndSeedsRepeat) {
  const std::string cfg =
      "polymer_count: 300\nfibre_weight_fraction: 10 %\nsolid_fraction: 15 %\n"
      "region_x: [0 um, 600 um]\nregion_y: [0 um, 600 um]\n";
  const GenRun a = generate(cfg, 3), b = generate(cfg, 3), c = generate(cfg, 4);
  EXPECT_EQ(a.metrics.at("placement_compressed"), 0.0);
  double rmin = 0;
  EXPECT_GT(smallestGap(a.bodies, &rmin), 0.0);
  EXPECT_EQ(a.bodies.px, b.bodies.px);
  EXPECT_EQ(a.bodies.qx, b.bodies.qx);
  EXPECT_EQ(a.bodies.radius, b.bodies.radius);
  EXPECT_NE(a.bodies.px, c.bodies.px);
}

TEST(PowderGenerator, DoseLandsOnTopOfAnExistingBedWithoutTouchingIt) {
  LatticeSpec s;
  s.type = LatticeType::kSimpleCubic;
  s.radius = 25e-6;
  s.cells = {16, 8, 2};
  BodyStore bed;
  buildLattice(s, 0, 1020, bed);
  const GenRun r = generate(
      "powder_volume: 0.06 mm^3\nregion_shape: heap\nheap_angle: 45 deg\n"
      "region_x: [0 um, 800 um]\nregion_y: [0 um, 400 um]\n",
      1, &bed);
  EXPECT_EQ(r.bodies.size(), bed.size() + static_cast<std::size_t>(r.metrics.at("body_count")));
  EXPECT_NEAR(r.metrics.at("region_z_min"), 100e-6, 1e-12);  // the lattice's top
  double rmin = 0;
  const double gap = smallestGap(r.bodies, &rmin, bed.size());
  EXPECT_GT(gap, -1e-6 * rmin) << rmin;
  // The solid is 45 % of the dose's bulk volume.
  EXPECT_NEAR(r.metrics.at("solid_fraction"), 0.45, 0.01);
  // All new bodies inside the heap: under both slopes.
  const double t = std::tan(45 * M_PI / 180);
  std::vector<Primitive> p;
  std::vector<std::int32_t> owner;
  storePrimitives(r.bodies, p, owner);
  for (std::size_t k = 0; k < p.size(); ++k) {
    if (owner[k] < static_cast<int>(bed.size())) continue;
    for (const auto& e : {p[k].a, p[k].b}) {
      const double zrel = e[2] - 100e-6;
      EXPECT_LE(zrel, t * std::min(e[0], 800e-6 - e[0]) + 1e-9);
    }
  }
}

// Issue 19: Ctrl-C was not heard while the sizes and shapes of millions of particles were
// drawn, only later in the placement.
TEST(PowderGenerator, AStopRequestIsHeardWhileSampling) {
  requestStop();
  try {
    generate("polymer_count: 200000\nregion_x: [0 um, 5 mm]\nregion_y: [0 um, 5 mm]\n");
    ADD_FAILURE() << "the generator did not stop";
  } catch (const Interrupted& i) {
    EXPECT_STREQ(i.where, "while sampling particle sizes and shapes");
  }
  clearStopRequest();
}

// The default table cut at 105 um (as the reduced spreading studies were until 2026-12-17;
// they now cut at 150 um): no particle wider, the sizes still pass
// the KS test against the cut table; a cut that leaves nothing, or a fixed size above
// the bound, is refused by key.
TEST(PowderGenerator, SizeMaxCutsTheTable) {
  const std::string region = "region_x: [0 um, 2000 um]\nregion_y: [0 um, 650 um]\n";
  const GenRun r =
      generate("polymer_count: 3000\nsize_max: 105 um\nsolid_fraction: 10 %\n" + region);
  EXPECT_EQ(r.metrics.at("polymer_count"), 3000);
  double largest = 0.0;
  for (std::size_t i = 0; i < r.bodies.size(); ++i)
    largest = std::max(largest, r.bodies.radius[i]);
  EXPECT_LE(largest, 52.5e-6 * (1 + 1e-12));
  EXPECT_GT(largest, 45e-6);  // the top of the cut table is sampled
  EXPECT_LT(r.metrics.at("size_ks_statistic"), r.metrics.at("size_ks_critical_1pct"));
  EXPECT_NE(generateError("polymer_count: 10\nsize_max: 1 um\n" + region)
                .find("a cut at 1 um leaves nothing: its smallest size is 15.14 um"),
            std::string::npos)
      << generateError("polymer_count: 10\nsize_max: 1 um\n" + region);
  EXPECT_NE(
      generateError("polymer_count: 10\nsize_distribution: fixed\nsize: 50 um\nsize_max: 40 um\n" +
                    region)
          .find("the fixed size 50 um is above size_max 40 um"),
      std::string::npos);
  EXPECT_EQ(
      generateError("polymer_count: 200\nsolid_fraction: 10 %\nsize_distribution: fixed\nsize: 50 "
                    "um\nsize_max: 60 um\nregion_x: [0 um, 300 um]\nregion_y: [0 um, 300 um]\n"),
      "no error");
}

// size_scale: the table's sizes times k, so the same count of particles has k^3 the mass
// (the spec's 4,500 PA12 particles and 4,561 fibres at w = 20 % imply particles 1.27
// times our table's: docs/paper-reproduction.md). size_max cuts the scaled sizes.
TEST(PowderGenerator, SizeScaleGrowsTheParticlesAndTheirMassByItsCube) {
  const std::string region = "region_x: [0 um, 2000 um]\nregion_y: [0 um, 650 um]\n";
  const std::string base = "polymer_count: 800\nsolid_fraction: 10 %\n" + region;
  const GenRun one = generate(base);
  const GenRun big = generate(base + "size_scale: 1.27\n");
  EXPECT_EQ(big.metrics.at("polymer_count"), 800);
  EXPECT_NEAR(big.metrics.at("polymer_mass") / one.metrics.at("polymer_mass"), 1.27 * 1.27 * 1.27,
              0.1);
  EXPECT_NEAR(big.metrics.at("size_d50_volume") / one.metrics.at("size_d50_volume"), 1.27, 0.05);
  EXPECT_LT(big.metrics.at("size_ks_statistic"), big.metrics.at("size_ks_critical_1pct"));
  const GenRun cut = generate(base + "size_scale: 1.27\nsize_max: 105 um\n");
  // A clump's bounding radius is taken about its centre of mass, which lies off its
  // enclosing sphere's centre: up to a few tenths of a per cent more than half its size.
  double largest = 0.0;
  for (std::size_t i = 0; i < cut.bodies.size(); ++i)
    largest = std::max(largest, cut.bodies.radius[i]);
  EXPECT_LE(largest, 52.5e-6 * 1.01);
  EXPECT_GT(largest, 50e-6);  // the scaled table holds much of its volume near the cut
  EXPECT_LE(cut.metrics.at("size_d90_volume"), 105e-6);
  EXPECT_NE(generateError("polymer_count: 10\nsize_distribution: fixed\nsize: 50 um\n"
                          "size_scale: 2\n" +
                          region)
                .find("size_scale applies only to size_distribution: table"),
            std::string::npos);
}

// size_measure: equivalent reads a drawn size as the diameter of the sphere of the
// particle's volume (what laser diffraction reports): every shape then has the volume of
// that sphere, so every polymer body of a fixed size has the mass of the library's sphere
// of that size, and each clump is wider than the size across its enclosing sphere. Read
// as the enclosing diameter (the default, the spec's size), a clump has less volume than
// its enclosing sphere.
TEST(PowderGenerator, EquivalentSizesGiveEveryShapeTheVolumeOfItsSphere) {
  const std::string base =
      "polymer_count: 90\nsize_distribution: fixed\nsize: 60 um\nsolid_fraction: 5 %\n"
      "region_x: [0 um, 1500 um]\nregion_y: [0 um, 650 um]\n";
  const GenRun enclosing = generate(base);
  const GenRun equivalent = generate(base + "size_measure: equivalent\n");
  ASSERT_EQ(equivalent.bodies.size(), 90u);
  double sphere_mass = 0.0;
  int spheres = 0;
  for (std::size_t i = 0; i < enclosing.bodies.size(); ++i)
    if (enclosing.bodies.kind[i] == BodyKind::kSphere) {
      sphere_mass = enclosing.bodies.mass[i];
      ++spheres;
    }
  ASSERT_EQ(spheres, 10);  // one of the nine shapes, in turn
  for (std::size_t i = 0; i < enclosing.bodies.size(); ++i) {
    if (enclosing.bodies.kind[i] != BodyKind::kSphere) {
      EXPECT_LT(enclosing.bodies.mass[i], 0.9 * sphere_mass) << "body " << i;
    }
  }
  // The same shapes in the same order (the draws are the same): each clump is the
  // enclosing one grown until it has the sphere's mass, so its size grows by the cube root
  // of the mass ratio.
  ASSERT_EQ(enclosing.bodies.size(), equivalent.bodies.size());
  int clumps = 0;
  for (std::size_t i = 0; i < equivalent.bodies.size(); ++i) {
    EXPECT_NEAR(equivalent.bodies.mass[i], sphere_mass, 1e-12 * sphere_mass) << "body " << i;
    ASSERT_EQ(equivalent.bodies.kind[i], enclosing.bodies.kind[i]);
    if (equivalent.bodies.kind[i] == BodyKind::kSphere) continue;
    EXPECT_NEAR(equivalent.bodies.radius[i] / enclosing.bodies.radius[i],
                std::cbrt(sphere_mass / enclosing.bodies.mass[i]), 1e-9)
        << "body " << i;
    ++clumps;
  }
  EXPECT_EQ(clumps, 80);
  EXPECT_NEAR(equivalent.metrics.at("polymer_mass"), 90 * sphere_mass, 1e-10 * sphere_mass);
  // Drawn sizes are reported, and tested against the table, in the table's measure.
  const GenRun table = generate(
      "polymer_count: 400\nsolid_fraction: 10 %\nsize_measure: equivalent\n"
      "region_x: [0 um, 2000 um]\nregion_y: [0 um, 650 um]\n");
  EXPECT_LT(table.metrics.at("size_ks_statistic"), table.metrics.at("size_ks_critical_1pct"));
  EXPECT_NEAR(table.metrics.at("size_d50_volume"), 56e-6, 8e-6);
  EXPECT_NE(generateError(base + "size_measure: projected\n").find("size_measure"),
            std::string::npos);
  // A region that holds a 60 um enclosing size but not the library's longest shape drawn
  // with a 60 um sphere's volume (its banana, 1.84 times across).
  const std::string narrow =
      "polymer_count: 5\nsize_distribution: fixed\nsize: 60 um\nsolid_fraction: 1 %\n"
      "region_x: [0 um, 100 um]\nregion_y: [0 um, 100 um]\n";
  EXPECT_EQ(generateError(narrow), "no error");
  const std::string refused = generateError(narrow + "size_measure: equivalent\n");
  EXPECT_NE(refused.find("a particle (its longest shape, 1.84 times its volume-equivalent size)"
                         " of 110.6"),
            std::string::npos)
      << refused;
}

// A shape template file is read when the node is built, so that `validate` names a bad
// row by file and line before anything runs (it used to pass validate and fail at run
// time, naming no key).
TEST(PowderGenerator, ValidateReadsShapeFilesAndNamesTheBadRow) {
  ModuleRegistry reg;
  initialize(reg);
  TempDir t("shapes");
  t.write("bad.csv", "x, y, z, r\n0, 0, 0, 1\n1, 0, abc, 1\n");
  t.write("empty.csv", "# no header, no members\n");
  t.write("good.csv", "x, y, z, r\n0, 0, 0, 1\n1, 0, 0, 0.8\n");
  auto problems = [&](const std::string& shape_file) {
    const std::string file = t.write("p.yaml",
                                     "nodes:\n  gen:\n    module: powder_generator\n    params:\n"
                                     "      polymer_count: 10\n      region_x: [0 um, 300 um]\n"
                                     "      region_y: [0 um, 300 um]\n      shapes: [{file: " +
                                         shape_file + "}]\n");
    std::string all;
    for (const Diagnostic& d : validatePipeline(parsePipeline(loadConfigFile(file), file), reg))
      all += d.str() + "\n";
    return all;
  };
  const std::string bad = problems("bad.csv");
  EXPECT_NE(bad.find("key 'shapes'"), std::string::npos) << bad;
  EXPECT_NE(bad.find("bad.csv:3: 'abc' is not a number"), std::string::npos) << bad;
  EXPECT_NE(problems("empty.csv").find("empty.csv: the header 'x, y, z, r' is missing"),
            std::string::npos);
  EXPECT_EQ(problems("good.csv"), "");
}

TEST(PowderGenerator, BadInputsGetOneClearSentence) {
  const std::string region = "region_x: [0 um, 300 um]\nregion_y: [0 um, 300 um]\n";
  EXPECT_NE(generateError("polymer_count: 10\nsize_distribution: fixed\nsize: -5 um\n" + region)
                .find("size"),
            std::string::npos);
  EXPECT_NE(generateError("polymer_count: 10\nfibre_weight_fraction: 120 %\n" + region)
                .find("fibre_weight_fraction"),
            std::string::npos);
  EXPECT_NE(generateError("polymer_count: 10\nsize_file: nowhere.csv\n" + region).find("not found"),
            std::string::npos);
  EXPECT_NE(generateError(region).find("say how much powder"), std::string::npos);
  EXPECT_NE(
      generateError("polymer_count: 10\nregion_height: 100 um\n" + region).find("only one of"),
      std::string::npos);
  EXPECT_NE(generateError("polymer_count: 10\nsize_distribution: lognormal\nd50: 50 um\n" + region)
                .find("needs sigma, or d10 and d90"),
            std::string::npos);
  EXPECT_NE(
      generateError("polymer_count: 10\nsolid_fraction: 90 %\n" + region).find("solid_fraction"),
      std::string::npos);
  // Unreachable: 70 % of monodisperse spheres is beyond random close packing.
  EXPECT_NE(
      generateError("polymer_count: 150\nsize_distribution: fixed\nsize: 40 um\nsolid_fraction: "
                    "70 %\nregion_x: [0 um, 200 um]\nregion_y: [0 um, 200 um]\n")
          .find("jammed"),
      std::string::npos);
  // A count no machine here could hold is refused when the node is built, so `validate`
  // names it by file, line and key (it used to run for minutes, deaf to Ctrl-C, and end
  // in bad_alloc).
  const std::string huge = generateError("polymer_count: 1e12\n" + region);
  EXPECT_NE(huge.find("1e+12 bodies need about 3e+06 GB"), std::string::npos) << huge;
  // A particle or fibre wider than the region (radius 1e300 m used to run with status ok
  // and solid fraction null).
  const std::string giant =
      generateError("polymer_count: 10\nsize_distribution: fixed\nsize: 1e300 m\n" + region);
  EXPECT_NE(giant.find("does not fit in the region's 300 um x 300 um footprint"), std::string::npos)
      << giant;
  const std::string broad = generateError(
      "polymer_count: 10\nsize_distribution: lognormal\nd50: 50 um\nsigma: 0.2\nsize_max: "
      "400 um\n" +
      region);
  EXPECT_NE(broad.find("the largest particle (size_max"), std::string::npos) << broad;
  // The default table's last class ends at 190.55 um: wider than a 150 um region, though a
  // few draws from it may all be small. Capped by size_max it fits.
  const std::string narrow = "region_x: [0 um, 150 um]\nregion_y: [0 um, 150 um]\n";
  const std::string table = generateError("polymer_count: 10\n" + narrow);
  EXPECT_EQ(generateErrorKey("polymer_count: 10\n" + narrow), "size_file");
  EXPECT_NE(table.find("the table's largest particle"), std::string::npos) << table;
  EXPECT_NE(table.find("does not fit in the region's 150 um x 150 um footprint"), std::string::npos)
      << table;
  const std::string scaled =
      generateError("polymer_count: 10\nsize_scale: 1.27\nsize_max: 200 um\n" + region);
  EXPECT_EQ(scaled.find("largest particle"), std::string::npos) << scaled;
  EXPECT_EQ(generateErrorKey("polymer_count: 10\nsize_max: 160 um\n" + narrow), "size_max");
  const std::string pole =
      generateError("polymer_count: 10\nfibre_count: 3\nfibre_length_max: 1 mm\n" + region);
  EXPECT_NE(pole.find("a fibre of 1000 um does not fit"), std::string::npos) << pole;
  // No powder at all, refused when the node is built (it used to fail the run, exit 1);
  // fibres alone are powder.
  EXPECT_EQ(generateErrorKey("polymer_count: 0\n" + region), "polymer_count");
  EXPECT_EQ(generateErrorKey("polymer_count: 0\nfibre_weight_fraction: 20 %\n" + region),
            "polymer_count");
  EXPECT_NE(generateError("polymer_count: 0\n" + region).find("there is no powder to place"),
            std::string::npos);
  EXPECT_EQ(generateErrorKey("polymer_count: 0\nfibre_count: 3\n" + region), "");
}
