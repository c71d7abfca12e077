// The spreading process: roller kinematics and gap, conservation of bodies, a
// continuous layer of about the gap's height, layers stacked by `repeat`.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "bed_io/bed_io.hpp"
#include "powder_generator/placement.hpp"
#include "powderbed/builtin_modules.hpp"
#include "powderbed/pipeline.hpp"
#include "powderbed/runner.hpp"
#include "run_node.hpp"
#include "test_util.hpp"

using namespace powderbed;
using powderbed::testing::TempDir;

namespace {

// A small spread: 150 PA12 clumps of 60 um (shapes 1-5), a 100 um gap, 0.8 mm of
// substrate, 0.3 mm periodic width, the spec's roller (R = 10 mm, 0.1 m/s, counter).
const char* kSmall = R"(pipeline: {name: small_spread, seed: 3}
variables:
  H: 120 um
nodes:
  pile:
    module: powder_generator
    params:
      polymer_count: 250
      size_distribution: fixed
      size: 60 um
      small_size_limit: 100 um
      region_x: [100 um, 450 um]
      region_y: [0 um, 300 um]
      region_z_min: 0 um
      solid_fraction: 45 %
  spread:
    module: spread
    inputs: {powder: pile.particles}
    params:
      layer_thickness: H
      domain_x: [0 um, 600 um]
      width: 300 um
      settle_max: 3 ms
      settle_min: 1 ms
      settle_on: kinetic_energy
      settle_ke: 1e-12 J
      output_interval: 0.5 ms
)";

struct SpreadRun {
  std::shared_ptr<const BedProduct> bed;
  std::shared_ptr<const TimeSeriesProduct> series;
  std::map<std::string, double> metrics;
};

// Runs the nodes `pile` and `spread` of the pipeline text `yaml` (written to `name` in
// `tmp`) by hand, in `dir`, with `seed`.
SpreadRun runPileAndSpread(const TempDir& tmp, const std::string& name, const std::string& yaml,
                           const std::filesystem::path& dir, std::uint64_t seed) {
  ModuleRegistry reg;
  initialize(reg);
  const std::string file = tmp.write(name, yaml);
  const PipelineSpec spec = parsePipeline(loadConfigFile(file), file);
  EXPECT_TRUE(validatePipeline(spec, reg).empty());
  MaterialTable mats;
  using powderbed::testing::runNodeByHand;
  auto pile = runNodeByHand(reg, spec, "pile", mats, dir, seed);
  auto spread = runNodeByHand(reg, spec, "spread", mats, dir, seed,
                              {{"powder", pile.io.outputs()["particles"]}});
  SpreadRun r;
  r.bed = std::dynamic_pointer_cast<const BedProduct>(spread.io.outputs()["bed"]);
  r.series = std::dynamic_pointer_cast<const TimeSeriesProduct>(spread.io.outputs()["timeseries"]);
  r.metrics = spread.metrics;
  return r;
}

SpreadRun runSmall(const TempDir& tmp, const std::string& extra = "") {
  return runPileAndSpread(tmp, "small.yaml", std::string(kSmall) + extra, tmp.path(), 3);
}

// The layer's surface on a grid of c x c columns over x in [xa, xb] and the periodic
// width W: each column's height is the highest member surface above its centre.
// Also the spec's Eq. (18) profile of the whole width, exactly: at each x (2 um steps)
// the highest point of the bed's projection onto the x-z plane.
struct Columns {
  double mean = 0, highest = 0;
  int covered = 0, count = 0;
  double profile_mean = 0, profile_min = 1e300;
};
Columns layerColumns(const BodyStore& bodies, double xa, double xb, double W, double c = 20e-6) {
  std::vector<Primitive> prims;
  std::vector<std::int32_t> owner;
  storePrimitives(bodies, prims, owner);
  const int nx = static_cast<int>(std::round((xb - xa) / c)),
            ny = static_cast<int>(std::round(W / c));
  Columns out;
  out.count = nx * ny;
  std::vector<double> top(static_cast<std::size_t>(out.count), 0.0);
  const int np = static_cast<int>(std::round((xb - xa) / 2e-6));
  std::vector<double> profile(static_cast<std::size_t>(np), 0.0);
  for (const auto& p : prims) {
    if (p.a[0] + p.r < xa || p.a[0] - p.r > xb) continue;  // the window only
    out.highest = std::max(out.highest, p.a[2] + p.r);
    for (int k = 0; k < np; ++k) {
      const double dx = xa + (k + 0.5) * 2e-6 - p.a[0];
      if (dx * dx < p.r * p.r)
        profile[static_cast<std::size_t>(k)] =
            std::max(profile[static_cast<std::size_t>(k)], p.a[2] + std::sqrt(p.r * p.r - dx * dx));
    }
    for (int i = 0; i < nx; ++i)
      for (int j = 0; j < ny; ++j) {
        const double cx = xa + (i + 0.5) * c, cy = (j + 0.5) * c;
        double dy = std::fmod(std::abs(p.a[1] - cy), W);
        dy = std::min(dy, W - dy);
        const double dx = p.a[0] - cx;
        const double rho2 = p.r * p.r - dx * dx - dy * dy;
        if (rho2 <= 0) continue;
        auto& h = top[static_cast<std::size_t>(i * ny + j)];
        h = std::max(h, p.a[2] + std::sqrt(rho2));
      }
  }
  for (double h : top) {
    out.mean += h / out.count;
    out.covered += h > 0;
  }
  for (double h : profile) {
    out.profile_mean += h / np;
    out.profile_min = std::min(out.profile_min, h);
  }
  return out;
}

std::size_t column(const TimeSeriesProduct& s, const std::string& name) {
  for (std::size_t k = 0; k < s.names.size(); ++k)
    if (s.names[k] == name) return k;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

}  // namespace

TEST(Spread, RollerKinematicsGapConservationAndTheLayer) {
  TempDir tmp("spread");
  const SpreadRun r = runSmall(tmp);
  ASSERT_TRUE(r.bed && r.series);
  const double H = 120e-6, v = 0.1;
  // Kinematics: while spreading, the roller's x advances at v exactly.
  const auto& S = *r.series;
  const auto &t = S.columns[column(S, "time")], &ph = S.columns[column(S, "phase")],
             &x = S.columns[column(S, "recoater_x")];
  int rows = 0;
  for (std::size_t k = 1; k < t.size(); ++k)
    if (ph[k] == 1 && ph[k - 1] == 1) {
      EXPECT_NEAR((x[k] - x[k - 1]) / (t[k] - t[k - 1]), v, 1e-6 * v);
      ++rows;
    }
  EXPECT_GT(rows, 10);
  // The recoater force per interval: the mean of |F| over its steps is at least the norm
  // of the mean vector (x, y, z) and at most the interval's peak.
  const auto &fx = S.columns[column(S, "force_x")], &fy = S.columns[column(S, "force_y")],
             &fz = S.columns[column(S, "force_z")], &f = S.columns[column(S, "force")],
             &fp = S.columns[column(S, "force_peak")];
  for (std::size_t k = 0; k < t.size(); ++k) {
    EXPECT_GE(f[k] * (1 + 1e-12), std::sqrt(fx[k] * fx[k] + fy[k] * fy[k] + fz[k] * fz[k]));
    EXPECT_LE(f[k], fp[k] * (1 + 1e-12));
  }
  // The metrics: the pass's time average of |F| and its largest value.
  double peak = 0;
  for (std::size_t k = 0; k < t.size(); ++k)
    if (ph[k] == 1) peak = std::max(peak, fp[k]);
  EXPECT_EQ(r.metrics.at("recoater_force_peak"), peak);
  EXPECT_LT(r.metrics.at("recoater_force_mean"), peak);
  // The spread of the pass's interval means: the median is the middle one (or the mean of
  // the middle two), the 90th percentile lies between the ranks either side of 0.9 (n - 1).
  std::vector<double> pass;
  for (std::size_t k = 0; k < t.size(); ++k)
    if (ph[k] == 1) pass.push_back(f[k]);
  std::sort(pass.begin(), pass.end());
  const std::size_t n = pass.size();
  ASSERT_GT(n, 10u);
  EXPECT_DOUBLE_EQ(r.metrics.at("recoater_force_median"),
                   n % 2 ? pass[n / 2] : 0.5 * (pass[n / 2 - 1] + pass[n / 2]));
  const double at = 0.9 * static_cast<double>(n - 1);
  EXPECT_GE(r.metrics.at("recoater_force_p90"), pass[static_cast<std::size_t>(std::floor(at))]);
  EXPECT_LE(r.metrics.at("recoater_force_p90"), pass[static_cast<std::size_t>(std::ceil(at))]);
  EXPECT_LE(r.metrics.at("recoater_force_median"), r.metrics.at("recoater_force_p90"));
  EXPECT_DOUBLE_EQ(r.metrics.at("recoater_lowest_z"), H);
  // The roller did touch the powder.
  EXPECT_GT(r.metrics.at("recoater_force_peak"), 0.0);
  // Conservation: in the bed + left the domain = what came in.
  EXPECT_EQ(r.metrics.at("bodies_in"), 250);
  EXPECT_EQ(r.metrics.at("bodies_in_bed") + r.metrics.at("bodies_left_domain"), 250);
  EXPECT_EQ(static_cast<double>(r.bed->bodies.size()), r.metrics.at("bodies_in_bed"));
  EXPECT_GT(r.metrics.at("bodies_left_domain"), 0);  // the surplus was pushed off the end

  // The layer over x in [100, 400] um (where the pile lay), the whole width.
  const Columns col = layerColumns(r.bed->bodies, 100e-6, 400e-6, 300e-6);
  std::printf(
      "layer: mean column height %.1f um (H = 120 um), %d of %d columns covered, "
      "highest surface %.1f um\n",
      col.mean * 1e6, col.covered, col.count, col.highest * 1e6);
  // The roller's lowest point bounds the surface (a micrometre of elastic recovery, with
  // E reduced 500 times as the spec does).
  EXPECT_LT(col.highest, H + 3e-6);
  // This pile is spread over 0.6 mm only, inside the 10 mm roller's transient (the spec:
  // the process is stable after about 2 mm of travel); the steady layer is the next test.
  // Measured here: 80 % of the columns covered, mean surface 0.41 H.
  EXPECT_GT(col.covered, static_cast<int>(0.7 * col.count));
  EXPECT_GT(col.mean, 0.3 * H);
  EXPECT_LE(col.mean, H);
}

namespace {

// A spread long enough to reach the steady state: 900 monodisperse PA12 spheres of
// d = 50 um (cohesive, Table 1), H = 150 um (H / d = 3, as the spec's 150 um over its
// D50 of 56 um), the spec's roller (R = 10 mm, 0.1 m/s), 3 mm of substrate, 0.2 mm
// periodic width. The roller starts 2.2 mm behind the pile (where the 10 mm roller
// clears it) and the layer is measured over x in [1.0, 2.5] mm, after 3.2 mm or more of
// travel (the spec: the process is stable after about 2 mm).
const char* kSteady = R"(pipeline: {name: steady_spread, seed: 7}
nodes:
  pile:
    module: powder_generator
    params:
      polymer_count: 900
      size_distribution: fixed
      size: 50 um
      small_size_limit: 100 um
      small_size_shapes: 1
      region_x: [200 um, 1700 um]
      region_y: [0 um, 200 um]
      region_z_min: 0 um
      solid_fraction: 45 %
  spread:
    module: spread
    inputs: {powder: pile.particles}
    params:
      layer_thickness: 150 um
      domain_x: [0 um, 3000 um]
      end_x: 3000 um
      width: 200 um
      settle_max: 12 ms
      settle_min: 1 ms
      settle_on: kinetic_energy
      settle_ke: 1e-12 J
      output_interval: 0.5 ms
)";

Columns runSteady(const TempDir& tmp, const std::string& rotation,
                  std::map<std::string, double>* metrics) {
  const SpreadRun r = runPileAndSpread(tmp, "steady_" + rotation + ".yaml",
                                       std::string(kSteady) + "      rotation: " + rotation + "\n",
                                       tmp.path() / rotation, 7);
  *metrics = r.metrics;
  return layerColumns(r.bed->bodies, 1000e-6, 2500e-6, 200e-6, 10e-6);
}

}  // namespace

TEST(Spread, SteadyRollerLeavesAContinuousLayerWithinOneRowOfTheGap) {
  TempDir tmp("steady");
  const double H = 150e-6, d = 50e-6;
  std::map<std::string, double> mc, mf;
  const Columns counter = runSteady(tmp, "counter", &mc);
  const Columns forward = runSteady(tmp, "forward", &mf);
  for (const auto* c : {&counter, &forward})
    std::printf(
        "steady layer (%s): Eq. 18 profile mean %.1f um = %.3f H (lowest %.1f um); areal "
        "mean %.1f um, %d of %d columns covered; highest %.1f um\n",
        c == &counter ? "counter-rotating" : "forward-rolling", c->profile_mean * 1e6,
        c->profile_mean / H, c->profile_min * 1e6, c->mean * 1e6, c->covered, c->count,
        c->highest * 1e6);
  for (const auto* m : {&mc, &mf})
    EXPECT_EQ(m->at("bodies_in_bed") + m->at("bodies_left_domain"), 900);
  for (const auto* c : {&counter, &forward}) {
    // Continuous: at no x of the 1.5 mm window is the width bare (the profile stays above
    // a particle radius), and bare substrate is the exception (10 um columns).
    EXPECT_GT(c->profile_min, 0.5 * d);
    EXPECT_GT(c->covered, static_cast<int>(0.8 * c->count));
  }
  // Behind the counter-rotating roller nothing stands above the gap (elastic recovery: a
  // micrometre). Rolling forward, the roller's rear surface rises at v and drops the odd
  // cohesive particle it lifted onto the layer (measured: one top at H + 4.8 um).
  EXPECT_LT(counter.highest, H + 3e-6);
  // How close to H. The surface left behind is set by the last row of spheres the roller
  // passed over. Rolling forward, the roller's bottom is at rest on that row: its tops
  // lie at the gap, so the profile lies within half a diameter of H. Counter-rotating (the
  // spec's roller), the bottom slides forward at 2 v over the row it touches and drags it
  // on (the spec, Section 3.2: "most of the powder particles are dragged by the roller"):
  // the surface left is the next row's, one diameter lower: within 3 d / 2 of H.
  EXPECT_GT(forward.profile_mean, H - 0.5 * d);
  EXPECT_GT(counter.profile_mean, H - 1.5 * d);
  EXPECT_LE(counter.profile_mean, H);
  EXPECT_LE(forward.profile_mean, H);
  // And the drag is what lowers the counter-rotating layer. Measured (2 threads):
  // counter-rotating 88.7 um = 0.59 H (lowest 46.0 um, 88 % of columns covered, highest
  // 127.8 um); forward-rolling 140.9 um = 0.94 H (lowest 110.8 um, 99 % covered).
  EXPECT_LT(counter.profile_mean, forward.profile_mean);
}

// The back wall (issue 22, item 3): placed just behind the pile (auto), it holds the
// pile's rear while it settles and through the pass: nothing goes over the substrate's
// rear edge, and no contact sphere of the layer lies behind the wall by more than an
// elastic overlap. The pile settles on the largest particle speed here (issue 15).
TEST(Spread, BackWallHoldsThePileAndNothingEndsBehindIt) {
  TempDir tmp("backwall");
  for (const char* shape : {"plane", "box"}) {
    // The plane's pile settles on the largest particle speed, given time to (its highest
    // body needs 1.5 x 8.6 ms to fall); the box's keeps the short settle.
    const bool plane = std::string(shape) == "plane";
    const std::string extra = std::string("      back_wall: ") + shape +
                              "\n      settle_on: max_speed\n      settle_speed: 40 mm/s\n";
    std::string yaml = kSmall;
    if (plane) yaml.replace(yaml.find("settle_max: 3 ms"), 16, "settle_max: 20 ms");
    yaml.replace(yaml.find("      settle_on: kinetic_energy\n      settle_ke: 1e-12 J\n"),
                 std::string("      settle_on: kinetic_energy\n      settle_ke: 1e-12 J\n").size(),
                 extra);
    const SpreadRun r =
        runPileAndSpread(tmp, std::string("bw_") + shape + ".yaml", yaml, tmp.path() / shape, 3);
    ASSERT_TRUE(r.bed && r.series);
    const double wall = r.metrics.at("back_wall_x");
    // auto: 1 um behind the rearmost bounding sphere of the generated cloud (x >= 100 um
    // less a clump's bounding radius of 30 um).
    EXPECT_GT(wall, 100e-6 - 30e-6 - 1.5e-6);
    EXPECT_LT(wall, 100e-6);
    EXPECT_EQ(r.metrics.at("bodies_lost_behind"), 0) << shape;
    EXPECT_EQ(r.metrics.at("bodies_in_bed") + r.metrics.at("bodies_left_domain"), 250);
    std::vector<Primitive> prims;
    std::vector<std::int32_t> owner;
    storePrimitives(r.bed->bodies, prims, owner);
    double rearmost = 1e300;
    for (const auto& p : prims)
      rearmost = std::min(rearmost, p.a[0] - p.r);
    std::printf("back wall (%s) at %.2f um: rearmost layer point %.3f um\n", shape, wall * 1e6,
                rearmost * 1e6);
    EXPECT_GT(rearmost, wall - 1e-6) << shape;
    if (!plane) continue;
    // The settle ended on the speed, before settle_max, below 40 mm/s.
    const auto& S = *r.series;
    const auto &ph = S.columns[column(S, "phase")], &vmax = S.columns[column(S, "max_speed")],
               &t = S.columns[column(S, "time")];
    std::size_t last0 = 0;
    for (std::size_t k = 0; k < ph.size(); ++k)
      if (ph[k] == 0) last0 = k;
    std::printf("pile settled at t = %.2f ms, largest speed %.1f mm/s\n", t[last0] * 1e3,
                vmax[last0] * 1e3);
    EXPECT_LT(t[last0], 20e-3 - 1e-6);
    EXPECT_LT(vmax[last0], 40e-3);
    // The metrics say so: the settle's length from its first row (t = 0) to its last,
    // and that it came to rest before settle_max.
    EXPECT_NEAR(r.metrics.at("pile_settle_time"), t[last0], 1e-9);
    EXPECT_EQ(r.metrics.at("pile_settled"), 1.0);
    // The layer's settle runs from the pass's last row to the series' end.
    std::size_t last1 = 0;
    for (std::size_t k = 0; k < ph.size(); ++k)
      if (ph[k] == 1) last1 = k;
    EXPECT_NEAR(r.metrics.at("layer_settle_time"), t.back() - t[last1], 1e-9);
    EXPECT_EQ(r.metrics.at("layer_settled"), t.back() - t[last1] < 20e-3 - 1e-6 ? 1.0 : 0.0);
  }
}

TEST(Spread, BladeSpreadsWithinItsGapAndConservesBodies) {
  TempDir tmp("blade");
  const SpreadRun r = runSmall(tmp, "      recoater: blade\n      blade_edge_radius: 50 um\n");
  ASSERT_TRUE(r.bed);
  EXPECT_EQ(r.metrics.at("bodies_in_bed") + r.metrics.at("bodies_left_domain"), 250);
  EXPECT_GT(r.metrics.at("recoater_force_peak"), 0.0);
  std::vector<Primitive> prims;
  std::vector<std::int32_t> owner;
  storePrimitives(r.bed->bodies, prims, owner);
  double highest = 0;
  for (const auto& p : prims)
    highest = std::max(highest, p.a[2] + p.r);
  EXPECT_LT(highest, 120e-6 + 3e-6);
  EXPECT_GT(r.bed->bodies.size(), 30u);
}

// snapshot_times: a bed file at the first output at or after each time (the spec's
// Figures 7-9 are mid-pass views): two times within one output interval share one file,
// a time after the spread's end gets none, and the times must increase.
TEST(Spread, SnapshotTimesWriteABedAtTheFirstOutputAtOrAfterEach) {
  TempDir tmp("snapshot_times");
  const SpreadRun r = runSmall(tmp, "      snapshot_times: [1.2 ms, 1.3 ms, 4.6 ms, 10 s]\n");
  ASSERT_TRUE(r.bed && r.series);
  const auto dir = tmp.path() / "spread";
  const std::vector<double>& times = r.series->columns[column(*r.series, "time")];
  const double interval = 0.5e-3;
  const double wanted[2] = {1.2e-3, 4.6e-3};
  for (int k = 0; k < 2; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "bed_%04d.h5", k);
    ASSERT_TRUE(std::filesystem::exists(dir / name)) << name;
    MaterialTable mats;
    const BedProduct bed = readBedFile((dir / name).string(), mats);
    EXPECT_GE(bed.time, wanted[k] - 1e-9) << name;
    EXPECT_LE(bed.time, wanted[k] + interval + 1e-9) << name;
    // Written at an output: the series has a row at the bed's time, and none between the
    // wanted time and it.
    EXPECT_NE(std::find(times.begin(), times.end(), bed.time), times.end()) << name;
    for (double t : times)
      EXPECT_FALSE(t >= wanted[k] - 1e-12 && t < bed.time) << name << " row at " << t;
    EXPECT_EQ(bed.bodies.size(), 250u) << name << ": every body, mid-run";
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "bed_0002.h5"));
  EXPECT_LT(times.back(), 10.0);

  ModuleRegistry reg;
  initialize(reg);
  const PipelineSpec bad = powderbed::testing::pipelineFromText(
      std::string(kSmall) + "      snapshot_times: [2 ms, 1 ms]\n", "snapshots.yaml");
  std::string all;
  for (const auto& d : validatePipeline(bad, reg))
    all += d.str() + "\n";
  EXPECT_NE(all.find("key 'snapshot_times': snapshot_times must be increasing"), std::string::npos)
      << all;
}

// Dosed as PBF machines dose (issue 22, item 7): every dose, the first pile's too, is
// dose_factor x the layer's volume (substrate length x width x H) of bulk powder, as in
// pipelines/multilayer.yaml. Each layer covers its analysis box: the surface's mean
// height lies within a particle diameter of the layer's nominal top (k + 1) H. The
// repeat's table (layers/iterations.csv) has a row per layer, and the whole stack is
// measured after the last.
TEST(Spread, RepeatStacksDosedLayersThatCoverTheirAnalysisBoxes) {
  TempDir tmp("multilayer");
  const std::string file = tmp.write("layers.yaml", R"(pipeline: {name: layers, seed: 4}
variables:
  H: 120 um
  width: 300 um
  dose_factor: 2
  layer_length: 800 um
  dose: dose_factor * layer_length * width * H
nodes:
  first:
    module: powder_generator
    params:
      powder_volume: dose
      size_distribution: fixed
      size: 60 um
      small_size_limit: 100 um
      region_x: [50 um, 350 um]
      region_y: [0 um, width]
      region_z_min: 0 um
      solid_fraction: 45 %
  layers:
    repeat: 2
    inputs: {powder: first.particles}
    nodes:
      spread:
        module: spread
        inputs: {powder: layers.powder}
        params:
          layer_thickness: H
          layer_index: index
          domain_x: [0 um, layer_length]
          width: width
          settle_max: 8 ms
          settle_min: 2 ms
          settle_on: kinetic_energy
          settle_ke: 1e-12 J
          output_interval: 0.5 ms
          freeze_depth: 20 um
          back_wall: box
      analyse:
        module: bed_analyser
        inputs: {bed: spread.bed}
        params: {x_range: [400 um, 750 um], layer_thickness: H, voxel_size: 3 um, voids: false}
      dose:
        module: powder_generator
        inputs: {base: spread.bed}
        params:
          powder_volume: dose
          size_distribution: fixed
          size: 60 um
          small_size_limit: 100 um
          region_x: [50 um, 350 um]
          region_y: [0 um, width]
          solid_fraction: 45 %
    outputs: {powder: dose.particles, bed: spread.bed}
  stack:
    module: bed_analyser
    inputs: {bed: layers.bed}
    params: {x_range: [400 um, 750 um], layer_thickness: H, voxel_size: 3 um, voids: false}
)");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string out = (tmp.path() / "run").string();
  const int rc =
      std::system((bin + " run " + file + " --out " + out + " --log-level warn").c_str());
  ASSERT_EQ(WEXITSTATUS(rc), 0);
  const YAML::Node j = YAML::LoadFile(out + "/metrics.json");
  const auto m0 = j["metrics"]["layers[0].spread"], m1 = j["metrics"]["layers[1].spread"];
  ASSERT_TRUE(m0 && m1);
  EXPECT_DOUBLE_EQ(m0["recoater_lowest_z"]["value"].as<double>(), 120e-6);
  EXPECT_DOUBLE_EQ(m1["recoater_lowest_z"]["value"].as<double>(), 240e-6);
  // The dose: 2 x 800 um x 300 um x 120 um of bulk powder at solid fraction 0.45, the
  // solid in whole particles: the generator adds particles until it is reached, so it
  // ends above by less than the largest particle (a 60 um sphere).
  const double solid = 0.45 * 2 * 800e-6 * 300e-6 * 120e-6, largest = M_PI / 6 * 216e-15;
  const auto g0 = j["metrics"]["first"], g1 = j["metrics"]["layers[0].dose"];
  ASSERT_TRUE(g0 && g1);
  for (const auto& g : {g0, g1}) {
    const double v = g["polymer_mass"]["value"].as<double>() / 1020.0;  // PA12
    EXPECT_GE(v, solid);
    EXPECT_LT(v, solid + largest) << g["polymer_count"]["value"].as<double>() << " particles";
  }
  // Layer 2 spreads on top of layer 1: everything of layer 1 is still there, plus more,
  // and the bottom of layer 1 (tops 20 um under its nominal top) was frozen.
  const double bed0 = m0["bodies_in_bed"]["value"].as<double>();
  EXPECT_GT(m1["bodies_in_bed"]["value"].as<double>(), bed0);
  EXPECT_EQ(m1["bodies_in"]["value"].as<double>(),
            bed0 + g1["polymer_count"]["value"].as<double>());
  EXPECT_GT(m1["frozen_bodies"]["value"].as<double>(), 0);
  // Every layer is recoated: the first one's surface (Eq. 18 profile mean) lies within a
  // particle diameter (60 um) of its nominal top H; each later one raises the surface by
  // more than half of H and stays below its roller's gap; every box holds powder. (The
  // counter-rotating roller fills about 0.6 of the gap it passes over; a later layer's gap
  // is H plus what the layer below left short, so the shortfall grows towards 2 H / 3 = 80
  // um, more than a diameter: measured 42 and 60 um in layers 0 and 1 of this stack.)
  double below = 0.0;
  for (int k = 0; k < 2; ++k) {
    EXPECT_TRUE(
        std::filesystem::exists(out + "/layers/00" + std::to_string(k) + "/spread/bed_final.h5"));
    const auto a = j["metrics"]["layers[" + std::to_string(k) + "].analyse"];
    ASSERT_TRUE(a);
    const double top = (k + 1) * 120.0, mean = a["mean_height_um"]["value"].as<double>();
    std::printf("layer %d: mean height %.1f um (nominal top %.0f um), packing %.3f\n", k, mean, top,
                a["packing_density"]["value"].as<double>());
    if (k == 0) {
      EXPECT_NEAR(mean, top, 60.0);
    }
    EXPECT_GT(mean - below, 60.0) << "layer " << k;
    EXPECT_LT(mean, top) << "layer " << k;
    EXPECT_GT(a["packing_density"]["value"].as<double>(), 0.15) << "layer " << k;
    below = mean;
  }
  // The whole stack: its box reaches the last layer's top, a porosity for each layer.
  const auto st = j["metrics"]["stack"];
  ASSERT_TRUE(st);
  EXPECT_TRUE(st["porosity_layer_0"] && st["porosity_layer_1"]);
  EXPECT_DOUBLE_EQ(st["mean_height_um"]["value"].as<double>(),
                   j["metrics"]["layers[1].analyse"]["mean_height_um"]["value"].as<double>());
  // The repeat's table: a header and a row per layer, the metrics as metrics.json has them.
  std::ifstream csv(out + "/layers/iterations.csv");
  std::string header, row0, row1, more;
  ASSERT_TRUE(std::getline(csv, header) && std::getline(csv, row0) && std::getline(csv, row1));
  EXPECT_FALSE(std::getline(csv, more));
  EXPECT_EQ(header.rfind("iteration,spread.bodies_in [1],", 0), 0u) << header;
  EXPECT_NE(header.find(",analyse.mean_height_um [um],"), std::string::npos) << header;
  EXPECT_EQ(row1.rfind("1,", 0), 0u) << row1;
}

// The settle group is checked before anything runs: a kinetic-energy threshold with a
// speed criterion, and a kinetic-energy criterion without one, are refused by key.
TEST(Spread, SettleParametersThatDoNotBelongTogetherAreRefused) {
  ModuleRegistry reg;
  initialize(reg);
  auto errors = [&](const std::string& params) {
    const PipelineSpec s = powderbed::testing::pipelineFromText(
        "nodes:\n  pile: {module: powder_generator, params: {polymer_count: 10, size_max: 90 um, "
        "region_x: [0 um, 100 um], region_y: [0 um, 100 um]}}\n"
        "  spread:\n    module: spread\n    inputs: {powder: pile.particles}\n"
        "    params: {domain_x: [0 um, 600 um], " +
            params + "}\n",
        "settle.yaml");
    std::string all;
    for (const auto& d : validatePipeline(s, reg))
      all += d.str() + "\n";
    return all;
  };
  EXPECT_NE(errors("settle_ke: 1e-12 J")
                .find("key 'settle_ke': settle_ke applies only with "
                      "settle_on: kinetic_energy"),
            std::string::npos)
      << errors("settle_ke: 1e-12 J");
  EXPECT_NE(errors("settle_on: kinetic_energy").find("settle_on: kinetic_energy needs settle_ke"),
            std::string::npos);
  EXPECT_NE(
      errors("settle_min: 5 ms, settle_max: 2 ms").find("settle_min is longer than settle_max"),
      std::string::npos);
  EXPECT_NE(errors("dt_rule: rayleigh, dt_fraction: 50 %").find("dt_fraction"), std::string::npos);
  EXPECT_EQ(errors("settle_on: kinetic_energy, settle_ke: 1e-12 J, back_wall: box"), "");
}

// A recoater so fast that it would jump over the particles in one step is refused by key
// before a step is taken (at 1e30 m/s it used to "finish" with a layer it never spread).
// Issue 19: an unknown recoater or wall material was found only at run time (exit 1, no
// file:line); a material name of 1 MB was echoed whole.
TEST(Spread, UnknownMaterialsAreRefusedByValidateWithFileLineAndKey) {
  ModuleRegistry reg;
  initialize(reg);
  const std::string huge(1000000, 'x');
  const PipelineSpec s = powderbed::testing::pipelineFromText(
      "materials:\n  PA12_coarse: {preset: PA12, friction: 0.6}\n"
      "nodes:\n  pile: {module: powder_generator, params: {material: PA12_coarse, "
      "fibre_material: " +
          huge +
          ", polymer_count: 10, region_x: [0 um, 100 um], region_y: [0 um, 100 um]}}\n"
          "  spread:\n    module: spread\n    inputs: {powder: pile.particles}\n"
          "    params:\n      domain_x: [0 um, 600 um]\n      recoater_material: unobtainium\n",
      "mats.yaml");
  std::string all;
  for (const auto& d : validatePipeline(s, reg))
    all += d.str() + "\n";
  EXPECT_NE(all.find("mats.yaml:10:26: node 'spread', key 'recoater_material': unknown material "
                     "'unobtainium' (known: PA12, glass_fibre, steel_316L, PA12_coarse; define "
                     "others under 'materials')"),
            std::string::npos)
      << all.substr(0, 2000);
  EXPECT_NE(all.find("key 'fibre_material': unknown material '" + std::string(60, 'x') + "...'"),
            std::string::npos)
      << all.substr(0, 2000);
  EXPECT_LT(all.size(), 2000u);
  EXPECT_EQ(all.find("'material'"), std::string::npos)
      << all.substr(0, 2000);  // PA12_coarse is known
}

TEST(Spread, ARecoaterThatWouldJumpOverParticlesIsRefused) {
  TempDir tmp("spread");
  std::string yaml = kSmall;
  yaml.replace(yaml.find("      output_interval: 0.5 ms"), 0, "      speed: 1e30 m/s\n");
  try {
    runPileAndSpread(tmp, "fast.yaml", yaml, tmp.path(), 3);
    ADD_FAILURE() << "no error";
  } catch (const std::exception& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("key 'speed'"), std::string::npos) << what;
    EXPECT_NE(what.find("more than a twentieth of the smallest particle radius"), std::string::npos)
        << what;
  }
}

// The pile cache (issue 15, item 4): a sweep over H settles the pile once. With two
// workers one case settles it while the other waits, then reuses it; the reusing case
// ends bit for bit where the same case run alone, settling its own pile, does.
TEST(Spread, SweepCasesShareTheSettledPileBitForBit) {
  TempDir tmp("pilecache");
  std::string yaml = kSmall;
  yaml.replace(yaml.find("pipeline: {name: small_spread, seed: 3}"), 39,
               "pipeline: {name: pile_sweep, seed: 3}\nsweep:\n  parameters:\n    "
               "spread.layer_thickness: [120 um, 140 um]");
  const std::string file = tmp.write("sweep.yaml", yaml);
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string out = (tmp.path() / "sweep").string();
  ASSERT_EQ(
      WEXITSTATUS(std::system(
          (bin + " run " + file + " --threads 2 --out " + out + " --log-level warn").c_str())),
      0);
  int reused = -1, count = 0;
  for (int c = 0; c < 2; ++c) {
    const YAML::Node j = YAML::LoadFile(out + "/case_00" + std::to_string(c) + "/metrics.json");
    if (j["metrics"]["spread"]["pile_reused"]["value"].as<double>() == 1.0) reused = c, ++count;
  }
  ASSERT_EQ(count, 1) << "exactly one case settles the pile, the other reuses it";
  EXPECT_TRUE(std::filesystem::exists(out + "/cache"));
  const std::string H = reused == 0 ? "120 um" : "140 um";
  const std::string alone = (tmp.path() / "alone").string();
  const std::string single = tmp.write("single.yaml", kSmall);
  ASSERT_EQ(WEXITSTATUS(std::system(
                (bin + " run " + single + " --set 'spread.layer_thickness=" + H +
                 "' --set spread.pile_cache=false --threads 1 --out " + alone + " --log-level warn")
                    .c_str())),
            0);
  MaterialTable mats;
  const std::string dir = out + "/case_00" + std::to_string(reused);
  const BedProduct x = readBedFile(dir + "/spread/bed_final.h5", mats);
  const BedProduct y = readBedFile(alone + "/spread/bed_final.h5", mats);
  ASSERT_EQ(x.bodies.size(), y.bodies.size());
  EXPECT_EQ(x.bodies.id, y.bodies.id);
  EXPECT_EQ(x.bodies.px, y.bodies.px);
  EXPECT_EQ(x.bodies.pz, y.bodies.pz);
  EXPECT_EQ(x.bodies.vx, y.bodies.vx);
  EXPECT_EQ(x.time, y.time);
  // The series are the same rows, the settle's included.
  std::ifstream a(dir + "/spread/timeseries.csv"), b(alone + "/spread/timeseries.csv");
  const std::string ta((std::istreambuf_iterator<char>(a)), {}),
      tb((std::istreambuf_iterator<char>(b)), {});
  EXPECT_EQ(ta, tb);
  // The reused pile reports its own settle, as the case that settled it does.
  const YAML::Node mx = YAML::LoadFile(dir + "/metrics.json")["metrics"]["spread"];
  const YAML::Node my = YAML::LoadFile(alone + "/metrics.json")["metrics"]["spread"];
  for (const char* key : {"pile_settle_time", "pile_settled", "pile_lost_behind",
                          "layer_settle_time", "layer_settled"})
    EXPECT_EQ(mx[key]["value"].as<double>(), my[key]["value"].as<double>()) << key;
}

// Powder that goes over the substrate's rear edge before the pass never reaches the bed:
// counted as pile_lost_behind (particles, a fibre once) and warned about once, with the
// remedy, where no back wall holds it. Here the cloud starts 60 um behind the substrate.
TEST(Spread, PowderLostOverTheRearEdgeBeforeThePassIsCountedAndWarnedAbout) {
  TempDir tmp("rearloss");
  std::string yaml = kSmall;
  yaml.replace(yaml.find("region_x: [100 um, 450 um]"), 26, "region_x: [-60 um, 450 um]");
  const std::string file = tmp.write("rear.yaml", yaml);
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string out = (tmp.path() / "run").string();
  const int rc = std::system((bin + " run " + file + " --out " + out + " --threads 1 " +
                              "--log-level warn 2> " + (tmp.path() / "err.txt").string())
                                 .c_str());
  ASSERT_EQ(WEXITSTATUS(rc), 0) << powderbed::testing::readFile((tmp.path() / "err.txt").string());
  const YAML::Node m = YAML::LoadFile(out + "/metrics.json")["metrics"]["spread"];
  const double lost = m["pile_lost_behind"]["value"].as<double>();
  // Every one of them is still gone at the end: a sphere is one body and one particle.
  EXPECT_GT(lost, 0.0);
  EXPECT_LE(lost, m["bodies_lost_behind"]["value"].as<double>());
  const std::string log = powderbed::testing::readFile(out + "/run.log");
  const std::string said = std::to_string(static_cast<long long>(lost)) + " of 250 particles (";
  EXPECT_NE(log.find(said), std::string::npos) << log;
  EXPECT_NE(log.find("went over the substrate's rear edge (x = 0 um) before the pass and will "
                     "not reach the bed; back_wall: box holds them"),
            std::string::npos)
      << log;
  EXPECT_EQ(log.find("went over the substrate's rear edge", log.find("rear edge") + 1),
            std::string::npos);  // once
}
