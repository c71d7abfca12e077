// The calibrate section: parsing and its bad input, materials set by key, by variable and
// by include, and the search (grid, Brent, BOBYQA, COBYLA) on a module whose response is
// known in closed form, with and without noise; determinism and resume.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <sstream>

#include "powderbed/calibrator.hpp"
#include "powderbed/cli.hpp"
#include "powderbed/interrupt.hpp"
#include "test_modules.hpp"
#include "test_util.hpp"

using namespace powderbed;
namespace fs = std::filesystem;
using powderbed::testing::pipelineFromText;

namespace {

class Calibration : public ::testing::Test {
 protected:
  void SetUp() override {
    powderbed::testing::registerTestModules(registry);
    clearStopRequest();
  }
  int cli(std::vector<std::string> args) {
    return powderbed::testing::runCliWith(registry, std::move(args), out, err);
  }
  // Runs a calibration file in-process; returns the result and leaves the folder.
  RunResult calibrate(const std::string& text, const fs::path& dir, int threads = 1,
                      bool resume = false) {
    const std::string file = tmp.write("cal.yaml", text);
    PipelineSpec spec = parsePipeline(loadConfigFile(file), file);
    const auto errors = validateCalibration(spec, registry);
    EXPECT_TRUE(errors.empty()) << (errors.empty() ? "" : errors.front().str());
    if (!resume) prepareRunFolder(dir, true);
    Logger logger;
    logger.setStderrLevel(LogLevel::kWarn);
    RunOptions o{dir, threads, &logger, nullptr, {}, resume, false};
    return runCalibration(spec, registry, o, MpiWorld{});
  }
  static YAML::Node calibrationOf(const fs::path& dir) {
    return YAML::LoadFile((dir / "metrics.json").string())["calibration"];
  }
  // calibration.csv without its wall time and commit columns (they differ between runs).
  static std::string csvWithoutTimes(const fs::path& dir) {
    std::ifstream in(dir / "calibration.csv");
    std::string line, out;
    while (std::getline(in, line)) {
      for (int k = 0; k < 2; ++k)
        line = line.substr(0, line.rfind(','));
      out += line + "\n";
    }
    return out;
  }
  ModuleRegistry registry;
  std::ostringstream out, err;
  powderbed::testing::TempDir tmp{"calibration"};
};

// u = 10 + 40 x + 10 y, v = 5 + 30 x - 20 y (t_response).
const char* kOneParameter = R"(pipeline: {name: cal1, seed: 1}
variables:
  x: 0
nodes:
  r: {module: t_response, params: {x: x, noise: NOISE}}
calibrate:
  parameters:
    x: [0, 1]
  targets:
    - {metric: r.u, value: 31, tolerance: 0.01}
  replicates: 3
  grid: GRID
  max_evaluations: 40
)";

std::string with(std::string text, const std::string& key, const std::string& value) {
  const auto at = text.find(key);
  EXPECT_NE(at, std::string::npos) << key;
  return text.replace(at, key.size(), value);
}

}  // namespace

TEST_F(Calibration, SectionIsReadWithExperimentsAndUnits) {
  const PipelineSpec s = pipelineFromText(R"(pipeline: {name: c}
variables: {w: 0}
nodes:
  r: {module: t_response, params: {x: w}}
calibrate:
  method: cobyla
  parameters:
    r.y: [0, 1]
    r.speed: {min: 10 mm/s, max: 50 mm/s, start: 20 mm/s}
  targets:
    - {metric: r.u, value: 12, tolerance: 0.5}
    - {metric: r.u, value: 14, tolerance: 0.5, set: {w: 0.1}}
    - {metric: r.v, value: 3, tolerance: 1, set: {w: 0.1}}
  replicates: 2
  grid: 0
  max_evaluations: 9
)");
  ASSERT_TRUE(s.calibrate);
  const CalibrationSpec& c = *s.calibrate;
  EXPECT_EQ(c.localMethod(), CalibrationMethod::kCobyla);
  ASSERT_EQ(c.parameters.size(), 2u);
  EXPECT_DOUBLE_EQ(c.parameters[1].min, 0.01);
  EXPECT_DOUBLE_EQ(c.parameters[1].max, 0.05);
  EXPECT_DOUBLE_EQ(*c.parameters[1].start, 0.02);
  EXPECT_EQ(c.parameters[1].dim, dimensionOf(UnitKind::kVelocity));
  ASSERT_EQ(c.experiments.size(), 2u);  // the last two targets share one
  EXPECT_EQ(c.targets[1].experiment, 1u);
  EXPECT_EQ(c.targets[2].experiment, 1u);
  EXPECT_EQ(c.experiments[1].name, "exp2");
  EXPECT_EQ(c.replicates, 2);
  // The cases of one evaluation: 2 experiments x 2 seeds, each with the values set.
  const auto cases = calibrationCases(s, {0.25, 0.03}, "eval_001");
  ASSERT_EQ(cases.size(), 4u);
  EXPECT_EQ(cases[0].name, "eval_001/exp1_seed1");
  EXPECT_EQ(cases[3].name, "eval_001/exp2_seed2");
  EXPECT_EQ(cases[3].spec.seed, 2u);
  EXPECT_TRUE(validateCalibration(s, registry).empty());
  // The dimensioned value reads back exactly.
  const ConfigNode* speed =
      cases[0].spec.root.find("nodes")->find("r")->find("params")->find("speed");
  ASSERT_NE(speed, nullptr);
  EXPECT_EQ(evaluateExpression(speed->text()).value, 0.03);
  EXPECT_EQ(evaluateExpression(speed->text()).dim, dimensionOf(UnitKind::kVelocity));
}

TEST_F(Calibration, TargetsMayBeVariablesSetOnTheCommandLine) {
  const std::string file = tmp.write("v.yaml", R"(variables: {measured: 12.5, error: 0.25}
nodes:
  r: {module: t_response}
calibrate:
  parameters: {r.x: [0, 1]}
  targets: [{metric: r.u, value: measured, tolerance: error}]
)");
  ConfigNode root = loadConfigFile(file);
  applyOverride(root, "measured", ConfigNode::scalar("31.5"), {});
  const PipelineSpec s = parsePipeline(root, file);
  ASSERT_TRUE(s.calibrate);
  EXPECT_EQ(s.calibrate->targets[0].value, 31.5);
  EXPECT_EQ(s.calibrate->targets[0].tolerance, 0.25);
}

TEST_F(Calibration, BadSectionsGetOneSentenceEach) {
  auto problems = [&](const std::string& section) {
    std::vector<std::string> found;
    try {
      const PipelineSpec s =
          pipelineFromText("nodes:\n  r: {module: t_response}\ncalibrate:\n" + section, "bad.yaml");
      for (const auto& d : validateCalibration(s, registry))
        found.push_back(d.str());
    } catch (const ConfigError& e) {
      for (const auto& d : e.diagnostics())
        found.push_back(d.str());
    }
    return found;
  };
  auto expectOne = [&](const std::string& section, const std::string& words) {
    const auto p = problems(section);
    ASSERT_EQ(p.size(), 1u) << section << (p.empty() ? "" : "\n" + p.front());
    EXPECT_NE(p.front().find(words), std::string::npos) << p.front();
    EXPECT_EQ(p.front().find('\n'), std::string::npos) << p.front();
  };
  const std::string target = "  targets: [{metric: r.u, value: 1, tolerance: 0.1}]\n";
  expectOne("  parameters: {r.x: [0.5, 0.5]}\n" + target, "empty bounds");
  expectOne("  parameters: {r.x: [1, 0]}\n" + target, "empty bounds");
  expectOne("  parameters: {r.nope: [0, 1]}\n" + target, "nope");
  expectOne("  parameters: {q.x: [0, 1]}\n" + target, "no node 'q'");
  expectOne("  parameters: {materials.unobtainium.friction: [0, 1]}\n" + target, "unobtainium");
  expectOne("  parameters: {r.x: [0 m, 1]}\n" + target, "different dimensions");
  expectOne("  parameters: {r.x: {min: 0, max: 1, start: 2}}\n" + target, "within the bounds");
  expectOne("  parameters: {pipeline.seed: [1, 9]}\n" + target, "replicates");
  expectOne("  parameters: {r.x: [0, 1]}\n  targets: [{metric: q.u, value: 1, tolerance: 1}]\n",
            "names no node");
  expectOne("  parameters: {r.x: [0, 1]}\n  targets: [{metric: u, value: 1, tolerance: 1}]\n",
            "node.metric");
  expectOne("  parameters: {r.x: [0, 1]}\n  targets: [{metric: r.u, value: 1 deg, tolerance: 1}]\n",
            "bare number");
  expectOne("  parameters: {r.x: [0, 1]}\n  targets: [{metric: r.u, value: 1, tolerance: 0}]\n",
            "> 0");
  expectOne("  parameters: {r.x: [0, 1]}\n  targets: [{metric: r.u, value: nope, tolerance: 1}]\n",
            "nope");
  expectOne("  parameters: {r.x: [0, 1]}\n  targets: [{metric: r.u, value: 1, tolerance: 0}]\n",
            "> 0");
  expectOne("  parameters: {r.x: [0, 1]}\n  targets: [{metric: r.u, value: 1}]\n", "tolerance");
  expectOne("  method: bobyqa\n  parameters: {r.x: [0, 1]}\n" + target, "two parameters");
  expectOne("  method: brent\n  parameters: {r.x: [0, 1], r.y: [0, 1]}\n" + target,
            "one parameter");
  expectOne("  method: newton\n  parameters: {r.x: [0, 1]}\n" + target, "brent, bobyqa");
  expectOne("  grid: 7\n  max_evaluations: 6\n  parameters: {r.x: [0, 1]}\n" + target,
            "more than max_evaluations");
  expectOne(
      "  parameters: {r.x: [0, 1]}\n  targets: [{metric: r.u, value: 1, tolerance: 1, "
      "set: {r.x: 0.5}}]\n",
      "parameter being fitted");
  // A value outside what the module accepts, at one end of the bounds.
  expectOne("  parameters: {r.noise: [-1, 1]}\n" + target, "at their min");
}

TEST_F(Calibration, CommandLineRefusesBadInputWithExitTwo) {
  const std::string bad_param = tmp.write("p.yaml", R"(nodes:
  r: {module: t_response}
calibrate:
  parameters: {r.nope: [0, 1]}
  targets: [{metric: r.u, value: 1, tolerance: 0.1}]
)");
  EXPECT_EQ(cli({"validate", bad_param}), kExitBadInput);
  EXPECT_NE(err.str().find("nope"), std::string::npos) << err.str();
  EXPECT_EQ(cli({"run", bad_param, "--out", (tmp.path() / "a").string()}), kExitBadInput);

  const std::string empty = tmp.write("e.yaml", R"(nodes:
  r: {module: t_response}
calibrate:
  parameters: {r.x: [2, 1]}
  targets: [{metric: r.u, value: 1, tolerance: 0.1}]
)");
  EXPECT_EQ(cli({"validate", empty}), kExitBadInput);
  EXPECT_NE(err.str().find("empty bounds"), std::string::npos) << err.str();

  // A metric the node does not record is found after the first evaluation's runs: one
  // sentence naming what the node does give, and exit 2.
  const std::string no_metric = tmp.write("m.yaml", R"(nodes:
  r: {module: t_response}
calibrate:
  parameters: {r.x: [0, 1]}
  targets: [{metric: r.angle, value: 1, tolerance: 0.1}]
  replicates: 1
  grid: 2
)");
  EXPECT_EQ(cli({"validate", no_metric}), kExitOk) << err.str();
  EXPECT_EQ(cli({"run", no_metric, "--out", (tmp.path() / "m").string(), "--log-level", "off"}),
            kExitBadInput);
  EXPECT_NE(err.str().find("no metric 'r.angle'; node 'r' gives u, v, speed"), std::string::npos)
      << err.str();
  const std::string said = err.str();
  EXPECT_EQ(std::count(said.begin(), said.end(), '\n'), 1) << said;
}

TEST_F(Calibration, MaterialsTakeVariablesOverridesAndIncludes) {
  tmp.write("fitted.yaml",
            "materials:\n  beads: {preset: PA12, friction: 0.3}\n"
            "  grit: {preset: glass_fibre, friction: 0.7}\n");
  const std::string file = tmp.write("m.yaml", R"(variables: {mu: 0.25}
materials:
  include: fitted.yaml
  grit: {preset: glass_fibre, friction: 0.2 * 2, rolling_friction: mu}
nodes:
  r: {module: t_response, params: {material: grit}}
)");
  ConfigNode root = loadConfigFile(file);
  expandMaterialIncludes(root);
  applyOverride(root, "materials.beads.rolling_friction", ConfigNode::scalar("0.125"), {});
  applyOverride(root, "materials.steel_316L.friction", ConfigNode::scalar("0.5"), {});
  applyOverride(root, "mu", ConfigNode::scalar("0.0625"), {});
  const PipelineSpec s = parsePipeline(root, file);
  std::vector<Diagnostic> errors;
  const MaterialTable t = buildMaterials(s, errors);
  ASSERT_TRUE(errors.empty()) << errors.front().str();
  const Material& beads = t[t.find("beads")];
  EXPECT_EQ(beads.friction, 0.3);            // from the included file
  EXPECT_EQ(beads.rolling_friction, 0.125);  // set by key
  const Material& grit = t[t.find("grit")];
  EXPECT_EQ(grit.friction, 0.4);             // the file's own entry replaces the included one
  EXPECT_EQ(grit.rolling_friction, 0.0625);  // a variable, overridden
  EXPECT_EQ(t[t.find("steel_316L")].friction, 0.5);  // a preset, added by the override
  EXPECT_EQ(t[t.find("steel_316L")].youngs_modulus, materialPreset("steel_316L")->youngs_modulus);

  // An include that is missing, or has no materials, is named with the line that names it.
  tmp.write("none.yaml", "nodes: {}\n");
  for (const char* inc : {"missing.yaml", "none.yaml"}) {
    const std::string f = tmp.write("i.yaml", std::string("materials: {include: ") + inc +
                                                  "}\nnodes:\n  r: {module: t_response}\n");
    try {
      parsePipeline(loadConfigFile(f), f);
      ADD_FAILURE() << inc;
    } catch (const ConfigError& e) {
      EXPECT_NE(e.diagnostics().front().str().find("i.yaml:1:"), std::string::npos)
          << e.diagnostics().front().str();
      EXPECT_NE(std::string(e.what()).find(inc), std::string::npos) << e.what();
    }
  }
}

TEST_F(Calibration, OneParameterIsFoundExactlyByRootOrMinimum) {
  // u = 10 + 40 x = 31 at x = 0.525.
  const fs::path dir = tmp.path() / "brent";
  const RunResult r = calibrate(with(with(kOneParameter, "NOISE", "0"), "GRID", "4"), dir);
  ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
  const YAML::Node c = calibrationOf(dir);
  EXPECT_TRUE(c["within"].as<bool>());
  EXPECT_EQ(c["method"].as<std::string>(), "brent");
  // Within the tolerance: |40 (x - 0.525)| <= 0.01.
  EXPECT_NEAR(c["parameters"]["x"]["value"].as<double>(), 0.525, 0.01 / 40);
  EXPECT_LT(c["evaluations"].as<int>(), 40);
  // The fitted value is in the metrics, and every evaluation has its row.
  ASSERT_EQ(r.metrics.size(), 1u);
  EXPECT_EQ(r.metrics[0].metric.name, "x");
  std::ifstream csv(dir / "calibration.csv");
  std::string line;
  int rows = -1;
  while (std::getline(csv, line))
    ++rows;
  EXPECT_EQ(rows, c["evaluations"].as<int>());
  EXPECT_TRUE(fs::exists(dir / "eval_001" / "seed3" / "metrics.json"));
  // A run of the calibration knows the folder --resume takes (the calibration's).
  EXPECT_EQ(powderbed::testing::readFile(dir / "eval_001" / "seed3" / "r" / "top_dir.txt"),
            dir.string());
  // One target is a root (TOMS 748 in the grid's bracket); two are a minimum (Brent's
  // minimiser): u = 31 and v = 5 + 30 x = 20.75 meet at x = 0.525 too.
  std::ifstream again(dir / "calibration.csv");
  std::string all((std::istreambuf_iterator<char>(again)), std::istreambuf_iterator<char>());
  EXPECT_NE(all.find(",toms748,"), std::string::npos) << all;
  const fs::path two = tmp.path() / "brent2";
  const std::string text = with(with(with(kOneParameter, "NOISE", "0"), "GRID", "4"),
                                "    - {metric: r.u, value: 31, tolerance: 0.01}\n",
                                "    - {metric: r.u, value: 31, tolerance: 0.01}\n"
                                "    - {metric: r.v, value: 20.75, tolerance: 0.01}\n");
  ASSERT_EQ(calibrate(text, two).status, RunResult::Status::kOk);
  const YAML::Node c2 = calibrationOf(two);
  EXPECT_TRUE(c2["within"].as<bool>());
  EXPECT_NEAR(c2["parameters"]["x"]["value"].as<double>(), 0.525, 0.01 / 40);
  std::ifstream csv2(two / "calibration.csv");
  std::string all2((std::istreambuf_iterator<char>(csv2)), std::istreambuf_iterator<char>());
  EXPECT_NE(all2.find(",brent,"), std::string::npos) << all2;
}

TEST_F(Calibration, NoisyResponseIsMatchedWithinItsReplicateError) {
  // Noise of sd 2 on u: the mean of 3 replicates has a standard error near 1.2, far above
  // the tolerance; the search stops when the target is within that error. The same seeds
  // at every evaluation (common random numbers) make the noise a fixed offset e, so the
  // value found is x = (31 - e - 10) / 40, and e is what the replicates measure.
  const fs::path dir = tmp.path() / "noisy";
  const RunResult r = calibrate(with(with(kOneParameter, "NOISE", "2"), "GRID", "4"), dir);
  ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
  const YAML::Node c = calibrationOf(dir);
  ASSERT_TRUE(c["within"].as<bool>());
  const double x = c["parameters"]["x"]["value"].as<double>();
  const double mean = c["targets"][0]["mean"].as<double>(), se = c["targets"][0]["se"].as<double>();
  EXPECT_LE(std::abs(mean - 31.0), std::max(0.01, se));
  // The noise-free response at x differs from the mean by the noise's sample mean, which
  // lies within 4 of its standard errors (2 / sqrt(3)) of zero.
  EXPECT_LT(std::abs(10 + 40 * x - mean), 4 * 2 / std::sqrt(3.0));
}

TEST_F(Calibration, TwoParametersConvergeFromTwoStarts) {
  // u = 30 and v = 10 at x = 45/110, y = 4/11 (the two responses cross there once).
  const double x0 = 45.0 / 110.0, y0 = 4.0 / 11.0;
  for (const char* method : {"bobyqa", "cobyla"})
    for (const char* start : {"0.1, 0.9", "0.9, 0.1"}) {
      std::string s = start;
      const std::string sx = s.substr(0, s.find(',')), sy = s.substr(s.find(',') + 2);
      const std::string text = std::string(R"(pipeline: {name: cal2, seed: 7}
nodes:
  r: {module: t_response}
calibrate:
  method: )") + method + R"(
  parameters:
    r.x: {min: 0, max: 1, start: )" +
                               sx + R"(}
    r.y: {min: 0, max: 1, start: )" +
                               sy + R"(}
  targets:
    - {metric: r.u, value: 30, tolerance: 0.05}
    - {metric: r.v, value: 10, tolerance: 0.05}
  replicates: 1
  grid: 0
  max_evaluations: 80
)";
      const fs::path dir = tmp.path() / (std::string(method) + "_" + sx);
      const RunResult r = calibrate(text, dir);
      ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
      const YAML::Node c = calibrationOf(dir);
      EXPECT_TRUE(c["within"].as<bool>()) << method << " from " << start;
      const double x = c["parameters"]["r.x"]["value"].as<double>();
      const double y = c["parameters"]["r.y"]["value"].as<double>();
      // |du|, |dv| <= 0.05 bound the distance to the crossing: the inverse of the 2x2
      // response matrix [[40, 10], [30, -20]] (determinant -1100) has rows of 1-norm
      // 30/1100 and 70/1100.
      EXPECT_NEAR(x, x0, 0.05 * 30 / 1100 + 1e-12) << method << " from " << start;
      EXPECT_NEAR(y, y0, 0.05 * 70 / 1100 + 1e-12) << method << " from " << start;
    }
}

TEST_F(Calibration, SameResultOnOneAndTwoThreadsAndOnResume) {
  const std::string text = with(with(kOneParameter, "NOISE", "2"), "GRID", "3");
  const fs::path one = tmp.path() / "one", two = tmp.path() / "two";
  ASSERT_EQ(calibrate(text, one, 1).status, RunResult::Status::kOk);
  ASSERT_EQ(calibrate(text, two, 2).status, RunResult::Status::kOk);
  EXPECT_EQ(csvWithoutTimes(one), csvWithoutTimes(two));

  // An interrupted calibration: its last evaluation's runs and its files are gone. The
  // resumed one runs only what is missing and takes the same path to the same result.
  const int evaluations = calibrationOf(one)["evaluations"].as<int>();
  char last[32];
  std::snprintf(last, sizeof last, "eval_%03d", evaluations);
  fs::remove_all(one / last);
  fs::remove(one / "calibration.csv");
  fs::remove(one / "metrics.json");
  powderbed::testing::executionLog().clear();
  ASSERT_EQ(calibrate(text, one, 1, true).status, RunResult::Status::kOk);
  EXPECT_EQ(powderbed::testing::executionLog().size(), 3u);  // the last evaluation's 3 seeds
  EXPECT_EQ(csvWithoutTimes(one), csvWithoutTimes(two));
  EXPECT_TRUE(fs::exists(one / "fitted_materials.yaml"));
}

TEST_F(Calibration, FittedMaterialsFileIsReadBackByALaterPipeline) {
  const fs::path dir = tmp.path() / "fit";
  const RunResult r = calibrate(R"(pipeline: {name: calm, seed: 3}
materials:
  beads: {preset: PA12, surface_energy: 0 mJ/m^2}
nodes:
  r: {module: t_response, params: {material: beads}}
calibrate:
  parameters:
    materials.beads.friction: [0.1, 0.9]
  targets:
    - {metric: r.friction, value: 0.42, tolerance: 0.001}
  replicates: 1
  grid: 3
)",
                                dir);
  ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
  const double fitted =
      calibrationOf(dir)["parameters"]["materials.beads.friction"]["value"].as<double>();
  EXPECT_NEAR(fitted, 0.42, 0.001);
  // A later pipeline that includes the file runs with exactly the fitted value.
  const std::string later = tmp.write(
      "later.yaml", "materials: {include: " + (dir / "fitted_materials.yaml").string() +
                        "}\nnodes:\n  r: {module: t_response, params: {material: beads}}\n");
  const fs::path run = tmp.path() / "later";
  ASSERT_EQ(cli({"run", later, "--out", run.string(), "--log-level", "off"}), kExitOk) << err.str();
  const YAML::Node m = YAML::LoadFile((run / "metrics.json").string());
  EXPECT_EQ(m["metrics"]["r"]["friction"]["value"].as<double>(), fitted);
  // The rest of the material is the file's: PA12 with no cohesion.
  const PipelineSpec s = parsePipeline(loadConfigFile(later), later);
  std::vector<Diagnostic> errors;
  const MaterialTable t = buildMaterials(s, errors);
  ASSERT_TRUE(errors.empty());
  EXPECT_EQ(t[t.find("beads")].surface_energy, 0.0);
  EXPECT_EQ(t[t.find("beads")].youngs_modulus, materialPreset("PA12")->youngs_modulus);
}

// Targets in two experiments: every evaluation runs both with every seed, each target is
// the mean over its own experiment's runs, and the evaluation's wall time counts each run
// once.
TEST_F(Calibration, ExperimentsAreRunAndCountedOnce) {
  const fs::path dir = tmp.path() / "exp";
  const RunResult r = calibrate(R"(pipeline: {name: cale, seed: 4}
variables: {y: 0}
nodes:
  r: {module: t_response, params: {y: y}}
calibrate:
  parameters: {r.x: [0, 1]}
  targets:
    - {metric: r.u, value: 30, tolerance: 0.01}
    - {metric: r.u, value: 35, tolerance: 0.01, set: {y: 0.5}}
  replicates: 2
  grid: 2
  max_evaluations: 3
)",
                                dir);
  ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
  for (const char* run : {"exp1_seed4", "exp1_seed5", "exp2_seed4", "exp2_seed5"})
    EXPECT_TRUE(fs::exists(dir / "eval_001" / run / "metrics.json")) << run;
  std::ifstream csv(dir / "calibration.csv");
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  // u = 10 + 40 x + 10 y at the grid's first point x = 0.25: 20 and 25, noise-free.
  EXPECT_NE(row.find(",20,0,30,"), std::string::npos) << row;
  EXPECT_NE(row.find(",25,0,35,"), std::string::npos) << row;
  double wall = 0;
  for (const char* run : {"exp1_seed4", "exp1_seed5", "exp2_seed4", "exp2_seed5"})
    wall += YAML::LoadFile((dir / "eval_001" / run / "metrics.json").string())["wall_time_s"]["r"]
                .as<double>();
  const std::string fields = row.substr(0, row.rfind(','));
  const double csv_wall = std::stod(fields.substr(fields.rfind(',') + 1));
  EXPECT_NEAR(csv_wall, wall, 1e-3 * wall + 1e-9) << row;
}
