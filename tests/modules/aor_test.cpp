// The angle-of-repose test: the surface fit against a cone of known angle, and a small
// lifted-tube run end to end.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>

#include "aor/aor.hpp"
#include "test_util.hpp"

using namespace powderbed;

TEST(Aor, SurfaceFitRecoversTheAngleOfAConeOfSpheres) {
  // Spheres whose tops lie on a cone of 30 deg and radius 1 mm, on a 20 um grid.
  for (double deg : {20.0, 30.0, 40.0}) {
    BodyStore b;
    const double R = 1e-3, r = 10e-6, t = std::tan(deg * M_PI / 180);
    for (double x = -R; x <= R; x += 20e-6)
      for (double y = -R; y <= R; y += 20e-6) {
        const double rho = std::hypot(x, y);
        if (rho >= R) continue;
        b.addSphere({x, y, t * (R - rho) - r}, r, 0, 1000.0);
      }
    const ReposeAngle a = measureReposeAngle(b, 0, 0, 0, 0.25 * R, 0.8 * R, 40e-6, 8);
    EXPECT_NEAR(a.angle * 180 / M_PI, deg, 0.5) << deg;
    EXPECT_LT(a.standard_error * 180 / M_PI, 0.5);
    EXPECT_EQ(a.sector_angle.size(), 8u);
  }
}

// A cone of spheres with particles that rolled far out onto the plate, alone: the pile's
// radius is the cone's, and its angle is the cone's (the lone particles once set the
// radius, and a 30 deg cone measured about 0 deg).
TEST(Aor, LoneParticlesFarOutDoNotMoveThePileEdge) {
  BodyStore b;
  const double R = 1e-3, r = 10e-6, t = std::tan(30 * M_PI / 180);
  for (double x = -R; x <= R; x += 20e-6)
    for (double y = -R; y <= R; y += 20e-6) {
      const double rho = std::hypot(x, y);
      if (rho < R) b.addSphere({x, y, t * (R - rho) - r}, r, 0, 1000.0);
    }
  // Clumps of three stacked spheres (60 um tall) at 1.6-2.8 mm, every 45 deg.
  for (int k = 0; k < 8; ++k)
    for (double rho : {1.6e-3, 2.2e-3, 2.8e-3})
      for (int z = 0; z < 3; ++z)
        b.addSphere({rho * std::cos(k * M_PI / 4), rho * std::sin(k * M_PI / 4), r + 2 * r * z}, r,
                    0, 1000.0);
  const PileAngle p = measurePile(b, 3e-3, 40e-6, 0.25, 0.8, 8);
  EXPECT_NEAR(p.pile_radius, R, 60e-6);
  EXPECT_NEAR(p.angle.angle * 180 / M_PI, 30.0, 1.0);
}

// The fill's height in the tube: a square layer of spheres (one per cell, tops at 2 r)
// reads 2 r; stacked two high, 4 r; with the half x < 0 empty, the mean over the cells
// inside the tube counts those as 0; spheres outside the tube (and in the ring half a
// cell wide against its wall) do not count.
TEST(Aor, FillHeightIsTheMeanTopOverTheTubesCrossSection) {
  const double R = 250e-6, r = 10e-6, cell = 2 * r;
  auto layer = [&](int rows, bool left) {
    BodyStore b;
    for (double x = -R - cell; x < R + cell; x += cell)
      for (double y = -R - cell; y < R + cell; y += cell) {
        if (!left && x + r < 0) continue;
        for (int k = 0; k < rows; ++k)
          b.addSphere({x + r, y + r, r + 2 * r * k}, r, 0, 1000.0);
      }
    return b;
  };
  EXPECT_NEAR(fillHeight(layer(1, true), R, cell), 2 * r, 1e-15);
  EXPECT_NEAR(fillHeight(layer(2, true), R, cell), 4 * r, 1e-15);
  // Half the disc's cells, by symmetry about x = 0 (the cells' centres are at +-(k + 1/2)
  // cells): exactly half.
  EXPECT_NEAR(fillHeight(layer(1, false), R, cell), r, 1e-15);
  EXPECT_EQ(fillHeight(BodyStore{}, R, cell), 0.0);
}

namespace {

// A tube of 60 um PA12 spheres lifted off a plate, through the real binary: `count`
// spheres in a cloud of half-width `half` inside a tube of radius `tube`. The aor node's
// metrics and the run's log.
struct TubeRun {
  YAML::Node metrics;
  std::string log;
  std::string out;
};
TubeRun runTube(const powderbed::testing::TempDir& tmp, int count, const std::string& half,
                const std::string& tube, const std::string& plate, const std::string& lift,
                const std::string& settle_max) {
  std::string yaml = R"(pipeline: {name: aor_small, seed: 5}
nodes:
  fill:
    module: powder_generator
    params:
      polymer_count: COUNT
      size_distribution: fixed
      size: 60 um
      small_size_limit: 100 um
      region_x: [-HALF, HALF]
      region_y: [-HALF, HALF]
      region_z_min: 0 um
      solid_fraction: 40 %
  aor:
    module: aor
    inputs: {powder: fill.particles}
    params:
      tube_radius: TUBE
      plate_radius: PLATE
      lift_speed: LIFT
      settle_max: SETTLE
      settle_on: kinetic_energy
      settle_ke: 1e-12 J
)";
  for (const auto& [key, value] :
       {std::pair<std::string, std::string>{"COUNT", std::to_string(count)},
        {"HALF", half},
        {"TUBE", tube},
        {"PLATE", plate},
        {"LIFT", lift},
        {"SETTLE", settle_max}})
    for (std::size_t at = yaml.find(key); at != std::string::npos; at = yaml.find(key))
      yaml.replace(at, key.size(), value);
  const std::string file = tmp.write("aor.yaml", yaml);
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  TubeRun r;
  r.out = (tmp.path() / "run").string();
  const int rc =
      std::system((bin + " run " + file + " --out " + r.out + " --log-level error").c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 0);
  if (WEXITSTATUS(rc) != 0) return r;
  r.metrics = YAML::LoadFile(r.out + "/metrics.json")["metrics"]["aor"];
  std::ifstream log(r.out + "/run.log");
  r.log.assign((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  return r;
}

}  // namespace

TEST(Aor, LiftedTubeLeavesAPileWhoseAngleIsMeasured) {
  powderbed::testing::TempDir tmp("aor");
  const TubeRun run = runTube(tmp, 200, "170 um", "250 um", "900 um", "20 mm/s", "5 ms");
  ASSERT_TRUE(run.metrics);
  const std::string& out = run.out;
  const YAML::Node& m = run.metrics;
  const double angle = m["angle_of_repose_deg"]["value"].as<double>();
  std::printf("small AoR run: %.2f deg +- %.2f, pile radius %.0f um, %g bodies off the plate\n",
              angle, m["angle_of_repose_error_deg"]["value"].as<double>(),
              m["pile_radius"]["value"].as<double>() * 1e6,
              m["bodies_left_plate"]["value"].as<double>());
  // A pile of cohesive PA12 clumps: steeper than flat and below vertical; wider than
  // the tube it came out of.
  EXPECT_GT(angle, 5.0);
  EXPECT_LT(angle, 70.0);
  EXPECT_GT(m["pile_radius"]["value"].as<double>(), 250e-6);
  EXPECT_TRUE(std::filesystem::exists(out + "/aor/profile.csv"));
  // The fill before the lift: 200 spheres of 30 um radius (2.26e-11 m3) in the tube's
  // 1.96e-7 m2 stand, packed at 0.55-0.64, 180-209 um high; the surface's tops lie up to
  // a diameter above that (the highest top in each 60 um cell).
  const double solid = 200 * 4.0 / 3.0 * M_PI * std::pow(30e-6, 3), area = M_PI * 250e-6 * 250e-6;
  const double fill = m["fill_height"]["value"].as<double>();
  EXPECT_GT(fill, solid / (0.64 * area)) << fill;
  EXPECT_LT(fill, solid / (0.55 * area) + 60e-6) << fill;
  // Below half the tube's radius, and for a pile under 1.25 tube radii, the run says that
  // its slope is not an angle of repose; this fill and this pile are neither.
  const std::string& text = run.log;
  EXPECT_EQ(text.find("less than half its radius") != std::string::npos, fill < 125e-6) << fill;
  EXPECT_EQ(text.find("barely ran out of the tube") != std::string::npos,
            m["pile_radius"]["value"].as<double>() < 1.25 * 250e-6);
  // The pile's settle: from the lift's last row (phase 1) to the series' end, at most
  // settle_max, and "settled" exactly when it ended before that.
  std::ifstream series(out + "/aor/timeseries.csv");
  std::string line;
  std::getline(series, line);
  double t_lifted = -1, t_end = -1;
  while (std::getline(series, line)) {
    double t = 0, phase = 0;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf", &t, &phase), 2) << line;
    if (phase == 1) t_lifted = t;
    t_end = t;
  }
  ASSERT_GT(t_lifted, 0.0);
  const double settle_time = m["pile_settle_time"]["value"].as<double>();
  EXPECT_NEAR(settle_time, t_end - t_lifted, 1e-9);
  EXPECT_LT(settle_time, 5e-3 + 1e-4);
  EXPECT_EQ(m["pile_settled"]["value"].as<double>(), settle_time < 5e-3 - 1e-9 ? 1.0 : 0.0);
}

// A tube filled about one sphere deep (150 spheres of 60 um over a 400 um radius: 34 um of
// solid height) cannot make a pile steeper than atan(fill / R): the run says so, and
// still measures and reports what is there (and says whether it ran out of the tube).
TEST(Aor, AFillTooLowForAnAngleIsNamed) {
  powderbed::testing::TempDir tmp("aor");
  const TubeRun run = runTube(tmp, 150, "250 um", "400 um", "1.2 mm", "50 mm/s", "3 ms");
  ASSERT_TRUE(run.metrics);
  const YAML::Node& m = run.metrics;
  const double fill = m["fill_height"]["value"].as<double>();
  EXPECT_LT(fill, 200e-6);
  const std::string& text = run.log;
  EXPECT_NE(text.find("less than half its radius 400 um: its pile can be no steeper than 26.6 deg"),
            std::string::npos)
      << text;
  EXPECT_EQ(text.find("barely ran out of the tube") != std::string::npos,
            m["pile_radius"]["value"].as<double>() < 1.25 * 400e-6)
      << m["pile_radius"]["value"].as<double>();
}

namespace {

// Runs validation/liggghts/aor_spheres/aor_spheres.yaml through the binary, with its
// rolling friction replaced by `mu_r`; returns the aor node's metrics.
YAML::Node runSpheres(const powderbed::testing::TempDir& tmp, const std::string& mu_r) {
  const std::string src =
      std::string(POWDERBED_SOURCE_DIR) + "/validation/liggghts/aor_spheres/aor_spheres.yaml";
  std::ifstream in(src);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string key = "rolling_friction: 0.2";
  const auto at = text.find(key);
  EXPECT_NE(at, std::string::npos);
  text.replace(at, key.size(), "rolling_friction: " + mu_r);
  const std::string file = tmp.write("spheres_" + mu_r + ".yaml", text);
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string out = (tmp.path() / ("run_" + mu_r)).string();
  const int rc =
      std::system((bin + " run " + file + " --out " + out + " --log-level warn").c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 0);
  return YAML::LoadFile(out + "/metrics.json")["metrics"]["aor"];
}

}  // namespace

// The angle of repose of monodisperse spheres (d = 60 um, the spec's PA12 properties
// without cohesion, mu_s = 0.5, mu_r = 0.2) against the same case run in LIGGGHTS 3.8
// (validation/liggghts/aor_spheres/run.sh: the same initial spheres, tube, lift speed and
// contact laws, Hertz-Mindlin with `rolling_friction cdt`; its final pile is stored in
// tests/data and measured here with the aor module's own surface fit). And the published
// trend: Zhou, Xu, Yu and Zulli, "Numerical investigation of the angle of repose of
// monosized spheres", Phys. Rev. E 64 (2001) 021301: sliding and rolling friction are what
// form the pile, and the angle rises with the rolling friction coefficient.
TEST(Aor, MonodisperseSpheresMatchLiggghtsAndRiseWithRollingFriction) {
  powderbed::testing::TempDir tmp("aor_spheres");
  const YAML::Node ours = runSpheres(tmp, "0.2");
  const double angle = ours["angle_of_repose_deg"]["value"].as<double>();
  const double err = ours["angle_of_repose_error_deg"]["value"].as<double>();

  BodyStore ref;
  std::ifstream csv(std::string(POWDERBED_SOURCE_DIR) +
                    "/tests/data/aor_spheres_liggghts_pile.csv");
  ASSERT_TRUE(csv.good());
  std::string line;
  double rsum = 0;
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#') continue;
    double x, y, z, r;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf", &x, &y, &z, &r), 4) << line;
    ref.addSphere({x, y, z}, r, 0, 1020.0);
    rsum += r;
  }
  ASSERT_EQ(ref.size(), 1200u);
  const PileAngle lig = measurePile(ref, 2e-3, 2 * rsum / ref.size(), 0.25, 0.8, 8);
  const double deg = 180 / M_PI;
  const double lig_angle = lig.angle.angle * deg, lig_err = lig.angle.standard_error * deg;
  std::printf(
      "spheres, mu_s 0.5, mu_r 0.2: powderbed %.2f +- %.2f deg (pile radius %.0f um), "
      "LIGGGHTS %.2f +- %.2f deg (pile radius %.0f um)\n",
      angle, err, ours["pile_radius"]["value"].as<double>() * 1e6, lig_angle, lig_err,
      lig.pile_radius * 1e6);
  // The two piles grow from the same start along different (chaotic) paths: they agree
  // to within three combined standard errors of the sector fits (the fit is the aor
  // module's: 8 sectors, 25-80 % of the pile radius, bins of one diameter). Measured:
  // 20.69 +- 0.72 deg here, 21.02 +- 0.77 deg in LIGGGHTS, both piles 810 um in radius.
  EXPECT_LT(std::abs(angle - lig_angle), 3 * std::hypot(err, lig_err));
  EXPECT_NEAR(ours["pile_radius"]["value"].as<double>(), lig.pile_radius, 0.1 * lig.pile_radius);

  // Less rolling friction, a flatter pile (Zhou et al. 2001).
  const YAML::Node low = runSpheres(tmp, "0.05");
  const double low_angle = low["angle_of_repose_deg"]["value"].as<double>();
  std::printf("spheres, mu_s 0.5, mu_r 0.05: powderbed %.2f +- %.2f deg\n", low_angle,
              low["angle_of_repose_error_deg"]["value"].as<double>());
  EXPECT_LT(low_angle + 3 * std::hypot(err, low["angle_of_repose_error_deg"]["value"].as<double>()),
            angle);
}

namespace {

// 500 non-cohesive spheres of d = 60 um (PA12's elastic properties, mu_s = 0.5) in a tube
// of 220 um lifted at 50 mm/s: a pile in about 5 s of one core, whose angle rises with
// the rolling friction mu_r (about 3.5, 10 and 19 deg at mu_r = 0.05, 0.15, 0.4).
const char* kSmallPile = R"(pipeline: {name: aor_mini, seed: 1}
variables:
  mu_r: 0.15
materials:
  beads: {preset: PA12, surface_energy: 0 mJ/m^2, rolling_friction: mu_r}
nodes:
  fill:
    module: powder_generator
    params:
      material: beads
      polymer_count: 500
      size_distribution: fixed
      size: 60 um
      small_size_limit: 100 um
      small_size_shapes: 1
      region_x: [-154 um, 154 um]
      region_y: [-154 um, 154 um]
      region_z_min: 0 um
      solid_fraction: 45 %
  aor:
    module: aor
    inputs: {powder: fill.particles}
    params:
      material: beads
      cohesion: false
      tube_radius: 220 um
      plate_radius: 1.2 mm
      lift_speed: 50 mm/s
      settle_min: 2 ms
      settle_max: 15 ms
      dt_rule: rayleigh
      settle_on: kinetic_energy
      settle_ke: 1e-13 J
)";

std::vector<std::vector<std::string>> readCsv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> row;
    std::string cell;
    for (char c : line) {
      if (c == ',') {
        row.push_back(cell);
        cell.clear();
      } else {
        cell += c;
      }
    }
    row.push_back(cell);
    rows.push_back(row);
  }
  return rows;
}

std::size_t column(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t c = 0; c < header.size(); ++c)
    if (header[c] == name) return c;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

}  // namespace

// Hidden-value recovery (the calibration issue's test): the target angle is made with a
// rolling friction of 0.15 that the calibration does not know, on seeds it does not use;
// the calibration then fits mu_r over [0.02, 0.4] with 3 replicate seeds. The recovered
// value must lie where the angles' errors allow: within the combined error of the target
// (its standard error over 5 seeds) and the fit (the standard error at the fitted value),
// three of them, plus the stopping rule's own allowance (the larger of the tolerance and
// the fit's error), converted into mu_r by the slope of the angle between the two grid
// points that bracket the target.
TEST(Aor, CalibrationRecoversAHiddenRollingFriction) {
  powderbed::testing::TempDir tmp("aor_calibrate");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string target_file = tmp.write(
      "target.yaml", std::string(kSmallPile) +
                         "sweep:\n  parameters:\n    pipeline.seed: [101, 102, 103, 104, 105]\n");
  const std::string target_dir = (tmp.path() / "target").string();
  ASSERT_EQ(
      WEXITSTATUS(std::system(
          (bin + " run " + target_file + " --out " + target_dir + " --log-level warn").c_str())),
      0);
  const auto rows = readCsv(target_dir + "/summary.csv");
  ASSERT_EQ(rows.size(), 6u);
  const std::size_t ca = column(rows[0], "aor.angle_of_repose_deg [1]");
  double mean = 0, ss = 0;
  for (std::size_t r = 1; r < rows.size(); ++r)
    mean += std::stod(rows[r][ca]) / 5;
  for (std::size_t r = 1; r < rows.size(); ++r)
    ss += std::pow(std::stod(rows[r][ca]) - mean, 2);
  const double se_target = std::sqrt(ss / 4 / 5);

  char section[400];
  std::snprintf(section, sizeof section,
                "calibrate:\n  parameters:\n    mu_r: [0.02, 0.4]\n  targets:\n"
                "    - {metric: aor.angle_of_repose_deg, value: %.17g, tolerance: %.17g}\n"
                "  replicates: 3\n  grid: 3\n  max_evaluations: 12\n",
                mean, se_target);
  const std::string cal_file = tmp.write("cal.yaml", std::string(kSmallPile) + section);
  const std::string cal_dir = (tmp.path() / "cal").string();
  ASSERT_EQ(WEXITSTATUS(std::system(
                (bin + " run " + cal_file + " --out " + cal_dir + " --log-level warn").c_str())),
            0);
  const YAML::Node cal = YAML::LoadFile(cal_dir + "/metrics.json")["calibration"];
  const double mu = cal["parameters"]["mu_r"]["value"].as<double>();
  const double se_fit = cal["targets"][0]["se"].as<double>();

  // The slope between the grid points (mu_r = 0.0833, 0.21, 0.337) around the target.
  const auto evals = readCsv(cal_dir + "/calibration.csv");
  const std::size_t cx = column(evals[0], "mu_r [1]");
  const std::size_t cm = column(evals[0], "aor.angle_of_repose_deg mean");
  std::vector<std::pair<double, double>> grid;
  for (std::size_t r = 1; r < evals.size(); ++r)
    if (evals[r][1] == "grid") grid.emplace_back(std::stod(evals[r][cx]), std::stod(evals[r][cm]));
  ASSERT_EQ(grid.size(), 3u);
  double slope = 0;
  for (std::size_t k = 0; k + 1 < grid.size(); ++k)
    if ((grid[k].second - mean) * (grid[k + 1].second - mean) <= 0)
      slope = (grid[k + 1].second - grid[k].second) / (grid[k + 1].first - grid[k].first);
  ASSERT_GT(slope, 0) << "the grid's angles do not bracket the target " << mean;
  const double allowed = (3 * std::hypot(se_target, se_fit) + std::max(se_target, se_fit)) / slope;
  std::printf(
      "hidden mu_r 0.15: target %.2f +- %.2f deg (5 seeds); recovered mu_r %.4f after %d "
      "evaluations (angle %.2f +- %.2f deg); slope %.1f deg per unit mu_r; allowed |mu_r - "
      "0.15| <= %.3f\n",
      mean, se_target, mu, cal["evaluations"].as<int>(), cal["targets"][0]["mean"].as<double>(),
      se_fit, slope, allowed);
  EXPECT_TRUE(cal["within"].as<bool>());
  EXPECT_LT(std::abs(mu - 0.15), allowed);
  EXPECT_TRUE(std::filesystem::exists(cal_dir + "/report.html"));
  EXPECT_TRUE(std::filesystem::exists(cal_dir + "/report/convergence.png"));
}
