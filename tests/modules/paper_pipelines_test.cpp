// The spec's studies (pipelines/paper/): every pipeline validates in its full and its
// reduced variant, and one tiny case of each study runs to the end with every column the
// study's summary.csv needs (issue 17): packing density exact and voxel, roughness, Sa,
// Sq, mean height, coordination number, the roller force peak and mean, bodies kept and
// lost (the angle and its error for the AoR study), the wall time and the commit.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>
#include <tuple>

#include "powderbed/builtin_modules.hpp"
#include "powderbed/calibrator.hpp"
#include "powderbed/interrupt.hpp"
#include "powderbed/mpi_sweep.hpp"
#include "powderbed/pipeline.hpp"
#include "powderbed/runner.hpp"
#include "test_util.hpp"

using namespace powderbed;
namespace fs = std::filesystem;

namespace {

const std::string kDir = POWDERBED_SOURCE_DIR "/pipelines/paper/";

PipelineSpec load(const std::string& name, const std::vector<std::string>& sets) {
  const std::string file = kDir + name;
  ConfigNode root = loadConfigFile(file);
  for (const auto& s : sets) {
    auto [key, value] = parseAssignment(s, "test");
    applyOverride(root, key, value, {"test", 0, 0});
  }
  return parsePipeline(root, file);
}

std::vector<std::string> header(const fs::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> cols(1);
  for (char c : line) {
    if (c == ',')
      cols.emplace_back();
    else
      cols.back() += c;
  }
  return cols;
}

// Runs the one case of the study whose swept value `key` is written `value`, and
// returns summary.csv's header and its row's status.
std::pair<std::vector<std::string>, std::string> runTinyCase(const PipelineSpec& spec,
                                                             const std::string& key,
                                                             const std::string& value,
                                                             const fs::path& dir) {
  ModuleRegistry reg;
  initialize(reg);
  auto cases = expandSweep(spec);
  std::vector<SweepCase> one;
  for (const auto& c : cases)
    for (const auto& [k, v] : c.values)
      if (k == key && v == value && one.empty()) one.push_back(c);
  EXPECT_EQ(one.size(), 1u) << key << " = " << value;
  if (one.empty()) return {};
  for (const auto& d : validatePipeline(one.front().spec, reg))
    ADD_FAILURE() << d.str();
  Logger log;
  log.setStderrLevel(LogLevel::kOff);
  prepareRunFolder(dir, true);
  const RunResult r = runSweep(spec, one, reg, {dir, 2, &log, nullptr, {}});
  EXPECT_EQ(r.status, RunResult::Status::kOk) << r.message;
  std::ifstream in(dir / "summary.csv");
  std::string line, row;
  std::getline(in, line);
  std::getline(in, row);
  const std::string status =
      row.substr(row.find(',') + 1, row.find(',', row.find(',') + 1) - row.find(',') - 1);
  return {header(dir / "summary.csv"), status};
}

void expectColumns(const std::vector<std::string>& cols, const std::vector<std::string>& want) {
  for (const auto& w : want) {
    bool found = false;
    for (const auto& c : cols)
      found = found || c == w;
    EXPECT_TRUE(found) << "summary.csv has no column '" << w << "'";
  }
}

// A spreading study's case made tiny: 200 PA12 particles of one size (60 um, so no table
// to scale; no fibres and no small particles, whose steps are 4-15 times shorter), a
// 250 um periodic width, a 1.2 mm substrate, a 1 mm roller at 0.3 m/s, 1 ms settles: a
// few seconds.
std::vector<std::string> tinySpread(bool set_w, bool set_v = true) {
  std::vector<std::string> s = {"polymers=200",
                                "width=250 um",
                                "cloud.size_distribution=fixed",
                                "cloud.size=60 um",
                                "size_scale=1",  // the dose's table scale: no table here
                                "cloud.small_size_limit=100 um",
                                "cloud.region_x=[150 um, 600 um]",
                                "spread.domain_x=[0 um, 1200 um]",
                                "spread.roller_radius=1 mm",
                                "spread.settle_max=1 ms",
                                "spread.settle_min=0.5 ms",
                                "spread.output_interval=0.5 ms",
                                "analyse.x_range=[600 um, 1100 um]",
                                "render.views=top"};
  if (set_w) s.push_back("w=0 %");
  if (set_v) s.push_back("v=0.3 m/s");
  return s;
}

const std::vector<std::string> kSpreadColumns = {"analyse.packing_density [1]",
                                                 "analyse.packing_density_voxel [1]",
                                                 "analyse.surface_roughness_um [um]",
                                                 "analyse.sa_um [um]",
                                                 "analyse.sq_um [um]",
                                                 "analyse.mean_height_um [um]",
                                                 "analyse.coordination_number [1]",
                                                 "spread.recoater_force_peak [N]",
                                                 "spread.recoater_force_mean [N]",
                                                 "spread.recoater_force_median [N]",
                                                 "spread.recoater_force_p90 [N]",
                                                 "spread.bodies_in_bed [1]",
                                                 "spread.bodies_left_domain [1]",
                                                 "spread.bodies_lost_behind [1]",
                                                 "cloud.fibre_weight_fraction [1]",
                                                 "cloud.fibre_count [1]",
                                                 "wall_time [s]",
                                                 "commit"};

}  // namespace

TEST(PaperPipelines, EveryStudyValidatesInBothVariantsWithThreeSeeds) {
  ModuleRegistry reg;
  initialize(reg);
  const std::vector<std::pair<std::string, std::size_t>> studies = {
      {"figure11_layer_thickness.yaml", 12},
      {"figure13_roller_speed.yaml", 12},
      {"figure15_fibre_fraction.yaml", 15},
      {"figure15_fibre_count.yaml", 15},
      {"figure5_aor.yaml", 12}};
  for (const auto& [name, count] : studies)
    for (const char* reduced : {"reduced=0", "reduced=1"}) {
      const PipelineSpec spec = load(name, {reduced});
      const auto cases = expandSweep(spec);
      ASSERT_EQ(cases.size(), count) << name;
      std::set<std::string> seeds;
      for (const auto& c : cases) {
        for (const auto& d : validatePipeline(c.spec, reg))
          ADD_FAILURE() << name << " " << reduced << " " << c.name << ": " << d.str();
        seeds.insert(std::to_string(c.spec.seed));
      }
      EXPECT_EQ(seeds.size(), 3u) << name;
    }
}

// The glass fibres' calibration (Section 3.1) needs the measured angles, which the spec
// does not print: without them it is refused naming each; with them both variants are
// valid at both ends of the bounds, with 3 fractions x 3 seeds per evaluation.
TEST(PaperPipelines, GlassFibreCalibrationNeedsTheMeasuredAngles) {
  ModuleRegistry reg;
  initialize(reg);
  try {
    load("calibrate_glass_fibre.yaml", {});
    ADD_FAILURE() << "accepted without the measured angles";
  } catch (const ConfigError& e) {
    std::string all = e.what();
    for (const char* v : {"aor_w10", "aor_w20", "aor_w30", "aor_error"})
      EXPECT_NE(all.find(std::string(v) + "': has no value in the file: give it with --set"),
                std::string::npos)
          << all;
    // One line per missing value, and none for the targets that use them (each used to
    // add "unknown variable 'aor_w10'" and the like: six lines more).
    EXPECT_EQ(std::count(all.begin(), all.end(), '\n'), 3) << all;
    EXPECT_EQ(all.find("unknown variable"), std::string::npos) << all;
    EXPECT_EQ(e.diagnostics().size(), 4u);
  }
  for (const char* reduced : {"reduced=0", "reduced=1"}) {
    const PipelineSpec spec =
        load("calibrate_glass_fibre.yaml",
             {reduced, "aor_w10=31.5", "aor_w20=34", "aor_w30=36.5", "aor_error=1"});
    ASSERT_TRUE(spec.calibrate);
    for (const auto& d : validatePipeline(spec, reg))
      ADD_FAILURE() << reduced << ": " << d.str();
    for (const auto& d : validateCalibration(spec, reg))
      ADD_FAILURE() << reduced << ": " << d.str();
    EXPECT_EQ(spec.calibrate->targets[2].value, 36.5);
    const auto cases = calibrationCases(spec, {0.65, 0.6}, "eval_001");
    ASSERT_EQ(cases.size(), 9u);
    EXPECT_EQ(cases.back().name, "eval_001/exp3_seed3");
  }
}

TEST(PaperPipelines, TinyLayerThicknessCaseHasEveryColumn) {
  clearStopRequest();
  powderbed::testing::TempDir tmp("paper");
  const auto [cols, status] = runTinyCase(load("figure11_layer_thickness.yaml", tinySpread(true)),
                                          "H", "100 um", tmp.path() / "run");
  EXPECT_EQ(status, "ok");
  expectColumns(cols, kSpreadColumns);
  expectColumns(cols, {"H", "pipeline.seed"});
}

TEST(PaperPipelines, TinyRollerSpeedCaseHasEveryColumn) {
  clearStopRequest();
  powderbed::testing::TempDir tmp("paper");
  const auto [cols, status] =
      runTinyCase(load("figure13_roller_speed.yaml", tinySpread(true, false)), "v", "0.3 m/s",
                  tmp.path() / "run");
  EXPECT_EQ(status, "ok");
  expectColumns(cols, kSpreadColumns);
}

TEST(PaperPipelines, TinyFibreFractionCasesHaveEveryColumn) {
  clearStopRequest();
  powderbed::testing::TempDir tmp("paper");
  auto [cols, status] = runTinyCase(load("figure15_fibre_fraction.yaml", tinySpread(false)), "w",
                                    "0 %", tmp.path() / "run");
  EXPECT_EQ(status, "ok");
  expectColumns(cols, kSpreadColumns);
  std::tie(cols, status) = runTinyCase(load("figure15_fibre_count.yaml", tinySpread(false)),
                                       "fibres", "0", tmp.path() / "count");
  EXPECT_EQ(status, "ok");
  expectColumns(cols, kSpreadColumns);
}

TEST(PaperPipelines, TinyAngleOfReposeCaseHasEveryColumn) {
  clearStopRequest();
  powderbed::testing::TempDir tmp("paper");
  const auto [cols, status] = runTinyCase(
      load("figure5_aor.yaml",
           {"reduced=1", "polymers=150", "fill.d10=55 um", "fill.d50=60 um", "fill.d90=66 um",
            "aor.settle_max=5 ms", "lift=200 mm/s", "render.views=side"}),
      "w", "0 %", tmp.path() / "run");
  EXPECT_EQ(status, "ok");
  expectColumns(
      cols, {"aor.angle_of_repose_deg [1]", "aor.angle_of_repose_error_deg [1]",
             "aor.pile_radius [m]", "aor.bodies_left_plate [1]", "fill.fibre_weight_fraction [1]",
             "w", "pipeline.seed", "wall_time [s]", "commit"});
}

// The order an MPI sweep hands its cases out in: longest first by the modules' cost hints
// (bodies x steps), the case order where they tie.
TEST(PaperPipelines, SweepCasesAreHandedOutLongestFirst) {
  ModuleRegistry reg;
  initialize(reg);
  const std::string file = POWDERBED_SOURCE_DIR "/tests/data/mpi_sweep.yaml";
  const auto cases = expandSweep(parsePipeline(loadConfigFile(file), file));
  // polymer_count 40, 100, 70, 55 over the same 1.5 ms.
  EXPECT_EQ(caseOrder(cases, reg), (std::vector<std::size_t>{1, 2, 3, 0}));
  // The roller-speed study: the slowest roller travels longest; seeds tie.
  const auto speed = expandSweep(load("figure13_roller_speed.yaml", {}));
  const auto order = caseOrder(speed, reg);
  ASSERT_EQ(order.size(), 12u);
  const std::vector<std::string> slowest_first = {"0.05 m/s", "0.1 m/s", "0.15 m/s", "0.3 m/s"};
  for (std::size_t k = 0; k < 12; ++k)
    EXPECT_EQ(speed[order[k]].values.front().second, slowest_first[k / 3]) << k;
  // A swept time step: the smallest step makes the most steps over the same simulated
  // time (seed outermost: cases 2, 5 and 8 are the spec's step, 0, 3 and 6 three times it).
  const auto steps = expandSweep(load("../dt_convergence.yaml", {}));
  EXPECT_EQ(caseOrder(steps, reg), (std::vector<std::size_t>{2, 5, 8, 1, 4, 7, 0, 3, 6}));
  // The iterations of an independent repeat, too: iteration k doses 30 + 10 k clumps.
  const std::string rep = POWDERBED_SOURCE_DIR "/tests/data/mpi_repeat.yaml";
  const PipelineSpec reps = parsePipeline(loadConfigFile(rep), rep);
  EXPECT_EQ(iterationOrder(reps, "replicates", 4, reg), (std::vector<long long>{3, 2, 1, 0}));
  ASSERT_NE(firstIndependentRepeat(reps, reg), nullptr);
  EXPECT_EQ(firstIndependentRepeat(reps, reg)->name, "replicates");
  // A stack of layers feeds each layer the last: not independent.
  EXPECT_EQ(firstIndependentRepeat(load("../multilayer.yaml", {}), reg), nullptr);
}

// A sweep run on this process's threads (`-j`, no MPI) takes its cases in the same order:
// longest first, and the log says so. (It used to take them in index order.)
TEST(PaperPipelines, ASweepOnThreadsRunsItsCasesLongestFirst) {
  powderbed::testing::TempDir tmp("order");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string file = POWDERBED_SOURCE_DIR "/tests/data/mpi_sweep.yaml";
  const std::string log = (tmp.path() / "stderr.txt").string();
  const int rc = std::system((bin + " run " + file + " --out " + (tmp.path() / "run").string() +
                              " -j1 --log-level info 2> " + log)
                                 .c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  ASSERT_EQ(WEXITSTATUS(rc), 0);
  const std::string text = powderbed::testing::readFile(log);
  EXPECT_NE(text.find("sweep: 4 cases, 1 at a time, 1 thread(s) each, longest first by the cost "
                      "hints: case_001 case_002 case_003 case_000"),
            std::string::npos)
      << text;
  std::vector<std::size_t> at;
  for (const char* c : {"case_001", "case_002", "case_003", "case_000"}) {
    at.push_back(text.find(std::string(c) + " sweep: case cloud.polymer_count="));
    ASSERT_NE(at.back(), std::string::npos) << c << "\n" << text;
  }
  EXPECT_TRUE(std::is_sorted(at.begin(), at.end())) << text;
  // The summary keeps the case order, whatever order they ran in.
  const std::string summary =
      powderbed::testing::readFile((tmp.path() / "run/summary.csv").string());
  EXPECT_LT(summary.find("\ncase_000,"), summary.find("\ncase_001,")) << summary;
}

// A periodic axis narrower than 2 neighbour cells of the largest contact sphere the
// incoming powder may hold (and powder wholly beside the substrate) is refused by `validate`,
// naming the consumer's key, across nodes and into a repeat (it used to pass validate and stop
// every case 15 s into the run). The bound is half the largest size the generator can draw (the
// shipped sphere is used at every size), the lattice's radius; unknown where a source cannot say.
TEST(PaperPipelines, ValidateRefusesAPeriodicWidthTheIncomingPowderCannotFit) {
  ModuleRegistry reg;
  initialize(reg);
  auto problems = [&](const PipelineSpec& spec) {
    std::string all;
    for (const auto& d : validatePipeline(spec, reg))
      all += d.str() + "\n";
    return all;
  };
  // The default table reaches 190.55 um: r = 95.275 um, 2 cells of 190.55 um = 381.1 um.
  EXPECT_EQ(problems(load("../multilayer.yaml", {"width=382 um"})), "");
  const std::string narrow = problems(load("../multilayer.yaml", {"width=370 um"}));
  EXPECT_NE(narrow.find("node 'spread', key 'width': the periodic length along y (370 um) is "
                        "under the 2 neighbour cells"),
            std::string::npos)
      << narrow;
  EXPECT_NE(narrow.find("contact spheres up to 95.275 um in radius"), std::string::npos) << narrow;
  EXPECT_NE(narrow.find("so at least 381.1 um"), std::string::npos) << narrow;
  // Powder that lies wholly beside the substrate (it would fall past it) is refused too,
  // in every layer of the stack; over it, or reaching onto it, passes.
  const std::string beside = problems(load("../multilayer.yaml", {"first.region_x=[5 mm, 6 mm]"}));
  EXPECT_NE(beside.find("node 'spread', key 'domain_x': the powder it gets lies at x = 5000 um to "
                        "6000 um, wholly beside the substrate (domain_x 0 um to 2000 um)"),
            std::string::npos)
      << beside;
  EXPECT_EQ(problems(load("../multilayer.yaml", {"first.region_x=[1.5 mm, 2.5 mm]"})), "");
  // The reduced studies cut the table at 150 um to fit their 325 um.
  EXPECT_EQ(problems(load("figure11_layer_thickness.yaml", {"reduced=1"})), "");
  EXPECT_NE(problems(load("figure11_layer_thickness.yaml", {"reduced=1", "cloud.size_max=200 um"}))
                .find("key 'width'"),
            std::string::npos);

  powderbed::testing::TempDir tmp("facts");
  auto text = [&](const std::string& body) {
    const std::string file = tmp.write("p.yaml", body);
    return parsePipeline(loadConfigFile(file), file);
  };
  // dem: each periodic axis of its box, with the skin it is given.
  const std::string lattice_dem = R"(
nodes:
  lat: {module: lattice, params: {lattice: sc, radius: 20 um, cells_x: 4, cells_y: 4, cells_z: 1}}
  drop:
    module: dem
    inputs: {particles: lat.particles}
    params: {duration: 1 ms, periodic_x: true, domain_max: [WIDTH, 0 um, 0 um], skin: 2 um}
)";
  auto withWidth = [&](const std::string& w) {
    std::string s = lattice_dem;
    s.replace(s.find("WIDTH"), 5, w);
    return text(s);
  };
  EXPECT_EQ(problems(withWidth("84 um")), "");  // 2 x (40 + 2) um
  EXPECT_NE(problems(withWidth("83 um")).find("node 'drop', key 'domain_max'"), std::string::npos)
      << problems(withWidth("83 um"));
  // Own shape templates: the generator does not bound them, and nothing is refused.
  tmp.write("blob.csv", "x, y, z, r\n0, 0, 0, 1\n1, 0, 0, 1\n");
  EXPECT_EQ(problems(text(R"(
nodes:
  cloud:
    module: powder_generator
    params: {polymer_count: 10, size_distribution: fixed, size: 100 um, shapes: [{file: blob.csv}],
             region_x: [0 um, 200 um], region_y: [0 um, 200 um]}
  drop:
    module: dem
    inputs: {particles: cloud.particles}
    params: {duration: 1 ms, periodic_y: true, domain_max: [0 um, 200 um, 0 um]}
)")),
            "");
}

// Every pipeline the project ships validates as a user would check it, through the
// binary (`powderbed validate`, exit 0), including each sweep case; the glass-fibre
// calibration with its required angles given. (aor.yaml and the other examples under
// pipelines/ had no test that read them.)
TEST(ShippedPipelines, EveryOneValidatesThroughTheBinary) {
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  std::vector<fs::path> files;
  for (const char* dir : {"/pipelines", "/pipelines/paper"})
    for (const auto& e : fs::directory_iterator(std::string(POWDERBED_SOURCE_DIR) + dir))
      if (e.path().extension() == ".yaml") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 17u);
  for (const auto& f : files) {
    std::string cmd = bin + " validate " + f.string();
    if (f.filename() == "calibrate_glass_fibre.yaml")
      cmd += " --set aor_w10=31.5 --set aor_w20=34 --set aor_w30=36.5 --set aor_error=1";
    const int rc = std::system((cmd + " > /dev/null 2>&1").c_str());
    EXPECT_EQ(WEXITSTATUS(rc), 0) << cmd;
  }
}
