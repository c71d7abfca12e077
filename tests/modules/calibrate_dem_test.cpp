// A two-parameter calibration on the real DEM engine: the sliding and the rolling friction
// of a sphere, from its kinetic energy on two inclines. On the gentle one (10 deg) it rolls
// without slipping, held back by the rolling resistance only; on the steep one (60 deg) it
// slides, held back mostly by the sliding friction. The targets come from hidden values;
// BOBYQA must find them from two starts, to within what the tolerances allow.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <array>
#include <cmath>

#include "powderbed/builtin_modules.hpp"
#include "powderbed/calibrator.hpp"
#include "powderbed/interrupt.hpp"
#include "test_util.hpp"

using namespace powderbed;
namespace fs = std::filesystem;

namespace {

// A sphere of 100 um resting on a plane of its own material; gravity tilted by the angle
// whose sine and cosine gx, gz give. No cohesion: the spec's PA12 otherwise.
const char* kIncline = R"(pipeline: {name: incline, seed: 1}
variables:
  mu_s: 0.3
  mu_r: 0.05
  gx: 1.7034845 m/s^2       # 10 deg: 9.81 sin, -9.81 cos
  gz: -9.6609678 m/s^2
materials:
  bead: {preset: PA12, surface_energy: 0 mJ/m^2, friction: mu_s, rolling_friction: mu_r}
nodes:
  ball:
    module: load_particles
    params: {file: ball.csv, material: bead}
  roll:
    module: dem
    inputs: {particles: ball.particles}
    params:
      gravity: [gx, 0 m/s^2, gz]
      duration: 5 ms
      output_interval: 1 ms
      cohesion: false
      snapshots: false
      walls:
        - {name: slope, shape: plane, material: bead, position: [0 um, 0 um, 0 um]}
)";
const char* kSteep = "{gx: 8.4957121 m/s^2, gz: -4.905 m/s^2}";  // 60 deg

class DemCalibration : public ::testing::Test {
 protected:
  void SetUp() override {
    initialize(reg);
    clearStopRequest();
    ball = tmp.write("ball.csv", "x [um], y [um], z [um], r [um]\n0, 0, 50, 50\n");
  }
  PipelineSpec spec(std::string text, const std::vector<std::string>& sets = {}) {
    text.replace(text.find("ball.csv"), 8, ball);  // load_particles reads from the cwd
    const std::string file = tmp.write("incline.yaml", text);
    ConfigNode root = loadConfigFile(file);
    for (const auto& s : sets) {
      auto [key, value] = parseAssignment(s, "test");
      applyOverride(root, key, value, {"test", 0, 0});
    }
    return parsePipeline(root, file);
  }
  RunResult run(const PipelineSpec& s, const fs::path& dir) {
    Logger log;
    log.setStderrLevel(LogLevel::kOff);
    prepareRunFolder(dir, true);
    RunOptions o{dir, 2, &log, nullptr, {}, false, false};
    return s.calibrate ? runCalibration(s, reg, o, MpiWorld{}) : runPipeline(s, reg, o);
  }
  // The kinetic energy at the end on the gentle and the steep incline.
  std::array<double, 2> energies(double mu_s, double mu_r) {
    std::array<double, 2> e{};
    for (int k = 0; k < 2; ++k) {
      std::vector<std::string> sets = {"mu_s=" + std::to_string(mu_s),
                                       "mu_r=" + std::to_string(mu_r)};
      if (k == 1) sets.insert(sets.end(), {"gx=8.4957121 m/s^2", "gz=-4.905 m/s^2"});
      const fs::path dir = tmp.path() / ("e" + std::to_string(n_++));
      const RunResult r = run(spec(kIncline, sets), dir);
      EXPECT_EQ(r.status, RunResult::Status::kOk) << r.message;
      e[static_cast<std::size_t>(k)] =
          YAML::LoadFile(
              (dir / "metrics.json").string())["metrics"]["roll"]["kinetic_energy"]["value"]
              .as<double>();
    }
    return e;
  }
  ModuleRegistry reg;
  powderbed::testing::TempDir tmp{"dem_calibration"};
  int n_ = 0;
  std::string ball;
};

}  // namespace

TEST_F(DemCalibration, SlidingAndRollingFrictionFromTwoInclinesFromTwoStarts) {
  const double mu_s = 0.3, mu_r = 0.05;
  const auto target = energies(mu_s, mu_r);
  // The gentle incline against the analytic rolling sphere under a constant rolling
  // resistance torque mu_r R N: a = (5/7) g (sin - mu_r cos), KE = (7/10) m (a t)^2.
  const double m = 1020.0 * 4.0 / 3.0 * M_PI * std::pow(50e-6, 3);
  const double a = 5.0 / 7.0 * 9.81 * (std::sin(M_PI / 18) - mu_r * std::cos(M_PI / 18));
  EXPECT_NEAR(target[0], 0.7 * m * std::pow(a * 5e-3, 2), 0.01 * target[0]);

  // What the tolerances (1e-3 of each target) allow: the inverse of the sensitivities
  // (relative change of each energy per unit change of each friction, by differences).
  const double tol = 1e-3;
  const auto ds = energies(mu_s + 0.01, mu_r), dr = energies(mu_s, mu_r + 0.001);
  double J[2][2];
  for (int i = 0; i < 2; ++i) {
    J[i][0] = (ds[i] - target[i]) / target[i] / 0.01;
    J[i][1] = (dr[i] - target[i]) / target[i] / 0.001;
  }
  const double det = J[0][0] * J[1][1] - J[0][1] * J[1][0];
  ASSERT_GT(std::abs(det), 1e-6) << "the two inclines do not tell the frictions apart";
  const double allowed_s = (std::abs(J[1][1]) + std::abs(J[0][1])) * tol / std::abs(det);
  const double allowed_r = (std::abs(J[1][0]) + std::abs(J[0][0])) * tol / std::abs(det);

  for (const auto& start : {std::array<double, 2>{0.5, 0.12}, std::array<double, 2>{0.12, 0.01}}) {
    char section[700];
    std::snprintf(section, sizeof section,
                  "calibrate:\n  method: bobyqa\n  parameters:\n"
                  "    mu_s: {min: 0.1, max: 0.55, start: %g}\n"
                  "    mu_r: {min: 0.005, max: 0.15, start: %g}\n"
                  "  targets:\n"
                  "    - {metric: roll.kinetic_energy, value: %.17g, tolerance: %.17g}\n"
                  "    - {metric: roll.kinetic_energy, value: %.17g, tolerance: %.17g, set: %s}\n"
                  "  replicates: 1\n  grid: 0\n  max_evaluations: 60\n",
                  start[0], start[1], target[0], tol * target[0], target[1], tol * target[1],
                  kSteep);
    const fs::path dir = tmp.path() / ("cal" + std::to_string(n_++));
    const RunResult r = run(spec(std::string(kIncline) + section), dir);
    ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
    const YAML::Node c = YAML::LoadFile((dir / "metrics.json").string())["calibration"];
    const double fs_ = c["parameters"]["mu_s"]["value"].as<double>();
    const double fr = c["parameters"]["mu_r"]["value"].as<double>();
    std::printf(
        "from (%g, %g): mu_s %.5f, mu_r %.6f after %d evaluations; allowed +-%.2g, +-%.2g\n",
        start[0], start[1], fs_, fr, c["evaluations"].as<int>(), allowed_s, allowed_r);
    EXPECT_TRUE(c["within"].as<bool>()) << c["stop"].as<std::string>();
    EXPECT_NEAR(fs_, mu_s, allowed_s);
    EXPECT_NEAR(fr, mu_r, allowed_r);
  }
}
