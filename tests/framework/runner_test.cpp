#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <fstream>

#include "powderbed/cli.hpp"
#include "powderbed/interrupt.hpp"
#include "powderbed/runner.hpp"
#include "test_modules.hpp"
#include "test_util.hpp"

using namespace powderbed;
namespace fs = std::filesystem;

namespace {

class Runner : public ::testing::Test {
 protected:
  void SetUp() override {
    powderbed::testing::registerTestModules(registry);
    clearStopRequest();
    logger.setStderrLevel(LogLevel::kWarn);
  }
  void TearDown() override { clearStopRequest(); }

  RunResult run(const std::string& yaml, const fs::path& dir) {
    const PipelineSpec s = powderbed::testing::pipelineFromText(yaml, "r.yaml");
    const auto errors = validatePipeline(s, registry);
    EXPECT_TRUE(errors.empty()) << (errors.empty() ? "" : errors[0].str());
    prepareRunFolder(dir, false);
    return runPipeline(s, registry, {dir, 1, &logger, nullptr, {}});
  }

  ModuleRegistry registry;
  Logger logger;
  powderbed::testing::TempDir tmp{"runner"};
};

double metric(const RunResult& r, const std::string& node, const std::string& name) {
  for (const auto& m : r.metrics)
    if (m.node == node && m.metric.name == name) return m.metric.value;
  ADD_FAILURE() << "no metric " << node << "." << name;
  return NAN;
}

}  // namespace

TEST_F(Runner, RunsInTopologicalOrderAndWritesMetricsJson) {
  const auto r = run(R"(
pipeline: {name: order, seed: 9}
nodes:
  sink: {module: t_sink, inputs: {particles: grow.particles}}
  grow: {module: t_grow, inputs: {particles: src.particles}, params: {add: 2}}
  src: {module: t_source, params: {count: 3}}
)",
                     tmp.path() / "run");
  ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
  EXPECT_EQ(powderbed::testing::executionLog(), (std::vector<std::string>{"src", "grow", "sink"}));
  EXPECT_EQ(metric(r, "sink", "count"), 5.0);
  const YAML::Node j = YAML::LoadFile((tmp.path() / "run" / "metrics.json").string());
  EXPECT_EQ(j["pipeline"].as<std::string>(), "order");
  EXPECT_EQ(j["status"].as<std::string>(), "ok");
  EXPECT_EQ(j["seed"].as<int>(), 9);
  EXPECT_EQ(j["metrics"]["sink"]["count"]["value"].as<double>(), 5.0);
  EXPECT_EQ(j["metrics"]["sink"]["z_max"]["unit"].as<std::string>(), "m");
  EXPECT_TRUE(j["wall_time_s"]["grow"].IsDefined());
  // The resolved config has every default filled in and runs again as it is.
  const ConfigNode resolved =
      loadConfigFile((tmp.path() / "run" / "config.resolved.yaml").string());
  EXPECT_EQ(resolved.find("nodes")->find("grow")->find("params")->find("z")->text(), "0 m");
  EXPECT_EQ(resolved.find("nodes")->find("src")->find("params")->find("radius")->text(), "10 um");
  EXPECT_TRUE(validatePipeline(parsePipeline(resolved, "resolved"), registry).empty());
  EXPECT_TRUE(fs::exists(tmp.path() / "run" / "src" / "made.txt"));
}

TEST_F(Runner, RepeatFeedsEachIterationThePreviousOutput) {
  const auto r = run(R"(
variables: {h: 150 um}
nodes:
  src: {module: t_source, params: {count: 2}}
  layers:
    repeat: 4
    variables: {platform: -index * h}
    inputs: {bed: src.particles}
    nodes:
      g: {module: t_grow, inputs: {particles: layers.bed}, params: {add: index + 1, z: platform}}
    outputs: {bed: g.particles}
  sink: {module: t_sink, inputs: {particles: layers.bed}}
)",
                     tmp.path() / "rep");
  ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
  // 2 + 1 + 2 + 3 + 4 spheres; each iteration saw the previous one's bed.
  EXPECT_EQ(metric(r, "layers[0].g", "count"), 3.0);
  EXPECT_EQ(metric(r, "layers[3].g", "count"), 12.0);
  EXPECT_EQ(metric(r, "sink", "count"), 12.0);
  EXPECT_NEAR(metric(r, "layers[2].g", "z"), -300e-6, 1e-18);
  EXPECT_EQ(powderbed::testing::executionLog(),
            (std::vector<std::string>{"src", "layers[0].g", "layers[1].g", "layers[2].g",
                                      "layers[3].g", "sink"}));
}

// A repeat whose outputs feed none of its inputs is a set of replicates: its iterations
// may run apart (over MPI ranks, runPipelineOverRanks) and be read back. Here they run
// in reverse order through runRepeatIteration, each reading what it needs from the
// records, and the run's metrics must be the serial run's, value for value and in order.
const char* kReplicates = R"(
pipeline: {name: replicates, seed: 5}
nodes:
  src: {module: t_source, params: {count: 2}}
  reps:
    repeat: 4
    inputs: {base: src.particles}
    nodes:
      g: {module: t_grow, inputs: {particles: reps.base}, params: {add: index + 1}}
      noisy: {module: t_response, params: {x: index, noise: 1}}
    outputs: {grown: g.particles}
  sink: {module: t_sink, inputs: {particles: reps.grown}}
)";

TEST_F(Runner, IndependentRepeatIterationsRunApartAsTheSerialRunDoes) {
  const PipelineSpec spec = powderbed::testing::pipelineFromText(kReplicates, "r.yaml");
  ASSERT_TRUE(validatePipeline(spec, registry).empty());
  // Without a codec for the particles, nothing can be read back: not independent.
  EXPECT_EQ(firstIndependentRepeat(spec, registry), nullptr);
  registry.addProductCodec(product::kParticles, powderbed::testing::sphereTextCodec());
  ASSERT_NE(firstIndependentRepeat(spec, registry), nullptr);
  // A repeat whose output feeds its input (layer on layer) is not.
  const PipelineSpec layered = powderbed::testing::pipelineFromText(R"(
nodes:
  src: {module: t_source}
  layers:
    repeat: 2
    inputs: {bed: src.particles}
    nodes: {g: {module: t_grow, inputs: {particles: layers.bed}}}
    outputs: {bed: g.particles}
)",
                                                                    "l.yaml");
  EXPECT_EQ(firstIndependentRepeat(layered, registry), nullptr);

  const fs::path serial_dir = tmp.path() / "serial", apart_dir = tmp.path() / "apart";
  prepareRunFolder(serial_dir, false);
  const RunResult serial = runPipeline(spec, registry, {serial_dir, 1, &logger, nullptr, {}});
  ASSERT_EQ(serial.status, RunResult::Status::kOk) << serial.message;

  prepareRunFolder(apart_dir, false);
  RunOptions o{apart_dir, 1, &logger, nullptr, {}};
  std::vector<long long> asked;
  o.iteration_farm = [&](const std::string& repeat, long long count) {
    EXPECT_EQ(repeat, "reps");
    std::vector<RunResult> out(static_cast<std::size_t>(count));
    for (long long k = count - 1; k >= 0; --k) {
      asked.push_back(k);
      out[static_cast<std::size_t>(k)] = runRepeatIteration(spec, registry, o, repeat, k);
    }
    return out;
  };
  powderbed::testing::executionLog().clear();
  const RunResult apart = runPipeline(spec, registry, o);
  ASSERT_EQ(apart.status, RunResult::Status::kOk) << apart.message;
  EXPECT_EQ(asked, (std::vector<long long>{3, 2, 1, 0}));
  // Each iteration's nodes ran once, apart and in reverse; the read-back ran nothing.
  EXPECT_EQ(powderbed::testing::executionLog(),
            (std::vector<std::string>{"src", "reps[3].g", "reps[3].noisy", "reps[2].g",
                                      "reps[2].noisy", "reps[1].g", "reps[1].noisy", "reps[0].g",
                                      "reps[0].noisy", "sink"}));
  ASSERT_EQ(apart.metrics.size(), serial.metrics.size());
  for (std::size_t i = 0; i < serial.metrics.size(); ++i) {
    EXPECT_EQ(apart.metrics[i].node, serial.metrics[i].node);
    EXPECT_EQ(apart.metrics[i].metric.name, serial.metrics[i].metric.name);
    EXPECT_EQ(apart.metrics[i].metric.value, serial.metrics[i].metric.value)
        << serial.metrics[i].node << "." << serial.metrics[i].metric.name;
  }
  // Each iteration kept its own seed (the noise differs), and the last one's output went on.
  EXPECT_NE(metric(apart, "reps[0].noisy", "u") - 10.0, metric(apart, "reps[1].noisy", "u") - 50.0);
  EXPECT_EQ(metric(apart, "sink", "count"), 6.0);
  std::ifstream a(serial_dir / "reps" / "iterations.csv"), b(apart_dir / "reps" / "iterations.csv");
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}),
            std::string(std::istreambuf_iterator<char>(b), {}));

  // An iteration that did not finish stops the run there, keeping the ones before it.
  const fs::path stopped_dir = tmp.path() / "stopped";
  prepareRunFolder(stopped_dir, false);
  RunOptions s{stopped_dir, 1, &logger, nullptr, {}};
  s.iteration_farm = [&](const std::string& repeat, long long count) {
    std::vector<RunResult> out(static_cast<std::size_t>(count));
    for (long long k = 0; k < count; ++k) {
      if (k == 2) {
        out[2].status = RunResult::Status::kInterrupted;
        continue;
      }
      out[static_cast<std::size_t>(k)] = runRepeatIteration(spec, registry, s, repeat, k);
    }
    return out;
  };
  const RunResult stopped = runPipeline(spec, registry, s);
  EXPECT_EQ(stopped.status, RunResult::Status::kInterrupted);
  EXPECT_EQ(metric(stopped, "reps[1].g", "count"), 4.0);
  for (const auto& m : stopped.metrics) {
    EXPECT_NE(m.node, "reps[2].g");
    EXPECT_NE(m.node, "reps[3].g");  // ran apart, but not read back past the stop
    EXPECT_NE(m.node, "sink");
  }

  // Bad input found by an iteration apart is said as the iteration said it: the
  // --restart-unfinished hint where a record or checkpoint was at fault, none otherwise.
  const fs::path bare_dir = tmp.path() / "bare";
  prepareRunFolder(bare_dir, false);
  const RunResult no_record =
      runRepeatIteration(spec, registry, {bare_dir, 1, &logger, nullptr, {}}, "reps", 0);
  EXPECT_TRUE(no_record.bad_input);
  EXPECT_NE(no_record.message.find("node 'src', which repeat 'reps' reads, has no resume record"),
            std::string::npos)
      << no_record.message;
  EXPECT_NE(no_record.message.find("add --restart-unfinished"), std::string::npos)
      << no_record.message;
  const std::string config = "r.yaml:12: reps.g: add: a count is needed";
  const fs::path bad_dir = tmp.path() / "bad";
  prepareRunFolder(bad_dir, false);
  RunOptions bo{bad_dir, 1, &logger, nullptr, {}};
  bo.iteration_farm = [&](const std::string& repeat, long long count) {
    std::vector<RunResult> out(static_cast<std::size_t>(count));
    out[0] = runRepeatIteration(spec, registry, bo, repeat, 0);
    out[1].status = RunResult::Status::kFailed;
    out[1].bad_input = true;
    out[1].message = config;
    return out;
  };
  const RunResult bad = runPipeline(spec, registry, bo);
  EXPECT_EQ(bad.status, RunResult::Status::kFailed);
  EXPECT_TRUE(bad.bad_input);
  EXPECT_EQ(bad.message, config);
  EXPECT_EQ(metric(bad, "reps[0].g", "count"), 3.0);
}

TEST_F(Runner, FailureKeepsWhatWasWrittenAndReportsTheNode) {
  const auto r = run(R"(
nodes:
  src: {module: t_source}
  boom: {module: t_fail, inputs: {particles: src.particles}}
  after: {module: t_sink, inputs: {particles: boom.particles}}
)",
                     tmp.path() / "fail");
  EXPECT_EQ(r.status, RunResult::Status::kFailed);
  EXPECT_NE(r.message.find("node 'boom' (t_fail) failed: deliberate failure"), std::string::npos)
      << r.message;
  EXPECT_TRUE(fs::exists(tmp.path() / "fail" / "boom" / "partial.txt"));
  EXPECT_TRUE(fs::exists(tmp.path() / "fail" / "src" / "made.txt"));
  const YAML::Node j = YAML::LoadFile((tmp.path() / "fail" / "metrics.json").string());
  EXPECT_EQ(j["status"].as<std::string>(), "failed");
  EXPECT_EQ(powderbed::testing::executionLog().back(), "boom");
}

TEST_F(Runner, InterruptStopsAtTheNextNodeAndKeepsMetrics) {
  const auto r = run(R"(
nodes:
  stop: {module: t_stop}
  never: {module: t_sink, inputs: {particles: stop.particles}}
)",
                     tmp.path() / "int");
  EXPECT_EQ(r.status, RunResult::Status::kInterrupted);
  EXPECT_EQ(powderbed::testing::executionLog(), (std::vector<std::string>{"stop"}));
  const YAML::Node j = YAML::LoadFile((tmp.path() / "int" / "metrics.json").string());
  EXPECT_EQ(j["status"].as<std::string>(), "interrupted");
  EXPECT_EQ(j["metrics"]["stop"]["before_stop"]["value"].as<double>(), 1.0);
}

TEST_F(Runner, RunFolderIsNeverOverwrittenWithoutForce) {
  const fs::path dir = tmp.path() / "existing";
  prepareRunFolder(dir, false);
  EXPECT_TRUE(fs::is_directory(dir));
  prepareRunFolder(dir, false);  // empty: fine
  std::ofstream(dir / "keep.txt") << "precious";
  EXPECT_THROW(prepareRunFolder(dir, false), RunFolderError);
  EXPECT_TRUE(fs::exists(dir / "keep.txt"));
  // Not an earlier run: even --force leaves it alone.
  EXPECT_THROW(prepareRunFolder(dir, true), RunFolderError);
  EXPECT_TRUE(fs::exists(dir / "keep.txt"));
  // An earlier run with a user's files beside it (issue 19: --force used to clear them
  // with the run): refused, naming them, and nothing is removed.
  std::ofstream(dir / "run.log") << "an earlier run";
  fs::create_directories(dir / "photos");
  std::ofstream(dir / "photos" / "rig.jpg") << "jpeg";
  try {
    prepareRunFolder(dir, true);
    ADD_FAILURE() << "a user's files were cleared with the run";
  } catch (const RunFolderError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("keep.txt, photos/, which no run wrote"), std::string::npos) << w;
  }
  EXPECT_TRUE(fs::exists(dir / "keep.txt"));
  EXPECT_TRUE(fs::exists(dir / "photos" / "rig.jpg"));
  EXPECT_TRUE(fs::exists(dir / "run.log"));
  // Only what a run writes: logs, resolved configuration (its nodes name their folders),
  // metrics, report, sweep cases, resume records, cache, a file mid-write.
  fs::remove(dir / "keep.txt");
  fs::remove_all(dir / "photos");
  std::ofstream(dir / "config.resolved.yaml")
      << "pipeline: {name: old}\nnodes:\n  src: {module: t_source, params: {count: 2}}\n";
  for (const char* d : {"src", "case_000", "case_013", "resume", "cache", "report"})
    fs::create_directories(dir / d);
  for (const char* f :
       {"metrics.json", "report.html", "summary.csv", "run.rank1.log", "metrics.json.part"})
    std::ofstream(dir / f) << "x";
  prepareRunFolder(dir, true);
  EXPECT_TRUE(fs::is_empty(dir));
  // A folder not named by the resolved configuration is not the run's.
  std::ofstream(dir / "run.log") << "an earlier run";
  fs::create_directories(dir / "case_1x");
  EXPECT_THROW(prepareRunFolder(dir, true), RunFolderError);
  EXPECT_TRUE(fs::exists(dir / "case_1x"));
  fs::remove_all(dir / "case_1x");
  fs::remove(dir / "run.log");
  const fs::path d1 = defaultRunFolder("quick", tmp.path());
  EXPECT_EQ(d1.parent_path(), tmp.path());
  EXPECT_EQ(d1.filename().string().rfind("quick-", 0), 0u);
}

TEST_F(Runner, SweepRunsEveryCaseAndWritesSummary) {
  const PipelineSpec s = powderbed::testing::pipelineFromText(R"(
pipeline: {name: sw}
variables: {h: 1 um}
nodes:
  src: {module: t_source, params: {count: 2}}
  grow: {module: t_grow, inputs: {particles: src.particles}, params: {z: h}}
sweep:
  parameters:
    h: [1 um, 2 um]
    src.count: [1, 5, 10]
)");
  const auto cases = expandSweep(s);
  ASSERT_EQ(cases.size(), 6u);
  const fs::path dir = tmp.path() / "sweep";
  prepareRunFolder(dir, false);
  const RunResult r = runSweep(s, cases, registry, {dir, 2, &logger, nullptr, {}});
  ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
  for (const auto& c : cases)
    EXPECT_TRUE(fs::exists(dir / c.name / "metrics.json")) << c.name;
  const std::string csv = powderbed::testing::readFile(dir / "summary.csv");
  std::vector<std::string> lines;
  std::stringstream ss(csv);
  for (std::string l; std::getline(ss, l);)
    lines.push_back(l);
  ASSERT_EQ(lines.size(), 7u) << csv;
  EXPECT_EQ(lines[0], "case,status,h,src.count,grow.count [1],grow.z [m],wall_time [s],commit");
  // Each row ends with the case's wall time and the build's commit.
  const std::string tail = std::string(",") + commitString();
  for (std::size_t k : {1u, 6u}) {
    ASSERT_GT(lines[k].size(), tail.size());
    EXPECT_EQ(lines[k].substr(lines[k].size() - tail.size()), tail) << lines[k];
  }
  EXPECT_EQ(lines[1].substr(0, 28), "case_000,ok,1 um,1,2,1e-06,0");
  EXPECT_EQ(lines[6].substr(0, 30), "case_005,ok,2 um,10,11,2e-06,0");
}

// The metric paths of a repeat's nodes, as iterations.csv and the report's table read
// them; anything else is not an iteration's.
TEST(IterationPath, SplitsIntoRepeatIterationAndNode) {
  const auto p = splitIterationPath("layers[12].analyse");
  ASSERT_TRUE(p);
  EXPECT_EQ(p->repeat, "layers");
  EXPECT_EQ(p->iteration, 12);
  EXPECT_EQ(p->node, "analyse");
  for (const char* bad : {"analyse", "layers[].x", "layers[1x].x", "layers[1]", "a[1234567890].x"})
    EXPECT_FALSE(splitIterationPath(bad)) << bad;
}
