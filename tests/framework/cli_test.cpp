#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <sstream>

#include "powderbed/cli.hpp"
#include "powderbed/core_budget.hpp"
#include "powderbed/interrupt.hpp"
#include "powderbed/runner.hpp"
#include "test_modules.hpp"
#include "test_util.hpp"

using namespace powderbed;
namespace fs = std::filesystem;

namespace {

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    powderbed::testing::registerTestModules(registry);
    clearStopRequest();
  }
  int cli(std::vector<std::string> args) {
    return powderbed::testing::runCliWith(registry, std::move(args), out, err);
  }
  ModuleRegistry registry;
  std::ostringstream out, err;
  powderbed::testing::TempDir tmp{"cli"};
};

const char* kGood = R"(
pipeline: {name: good}
nodes:
  src: {module: t_source, params: {count: 4}}
  sink: {module: t_sink, inputs: {particles: src.particles}}
)";

}  // namespace

TEST_F(Cli, VersionHelpAndUnknownCommand) {
  EXPECT_EQ(cli({"--version"}), kExitOk);
  EXPECT_EQ(out.str(),
            std::string("powderbed ") + versionString() + " (" + commitString() + ")\n");
  EXPECT_EQ(cli({"--help"}), kExitOk);
  EXPECT_NE(out.str().find("validate FILE"), std::string::npos);
  EXPECT_EQ(cli({"run", "--help"}), kExitOk);
  EXPECT_NE(out.str().find("--threads"), std::string::npos);
  EXPECT_EQ(cli({"frobnicate"}), kExitBadInput);
  EXPECT_EQ(cli({}), kExitBadInput);
  EXPECT_EQ(cli({"run", "--bogus-flag"}), kExitBadInput);
}

TEST_F(Cli, ValidateReportsEveryProblemWithFileLineColumn) {
  const std::string file = tmp.write("broken.yaml", R"(nodes:
  src: {module: t_source, params: {count: -3, colour: red}}
  sink: {module: t_sink, inputs: {particles: src.particles}}
  grow: {module: t_grow, params: {z: 5 m/s}}
)");
  EXPECT_EQ(cli({"validate", file}), kExitBadInput);
  const std::string e = err.str();
  EXPECT_NE(e.find(file + ":2:43: node 'src', key 'count': value '-3' is out of range"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find(file + ":2:47: node 'src', key 'colour': unknown parameter"), std::string::npos)
      << e;
  EXPECT_NE(e.find(file + ":4:38: node 'grow', key 'z': expected length"), std::string::npos) << e;
  EXPECT_NE(e.find(file + ":4:3: node 'grow', key 'particles': required input"), std::string::npos)
      << e;
  EXPECT_EQ(std::count(e.begin(), e.end(), '\n'), 4) << e;
  EXPECT_EQ(cli({"validate", tmp.write("good.yaml", kGood)}), kExitOk);
  EXPECT_NE(out.str().find("ok (2 nodes)"), std::string::npos) << out.str();
  EXPECT_EQ(cli({"validate", (tmp.path() / "missing.yaml").string()}), kExitBadInput);
  EXPECT_NE(err.str().find("missing.yaml: no such file"), std::string::npos) << err.str();
  EXPECT_EQ(cli({"validate", tmp.write("bad.yaml", "nodes: [\n")}), kExitBadInput);
  EXPECT_NE(err.str().find("bad.yaml:"), std::string::npos);
}

// A sweep with a bad value on one axis still has the other axes' problems reported,
// those found only once a case is built (a value out of range, an unknown parameter)
// included: it stopped at the first bad axis.
TEST_F(Cli, ValidateReportsTheProblemsOfEverySweepAxis) {
  const std::string file = tmp.write("axes.yaml", std::string(kGood) + R"(sweep:
  parameters:
    pipeline.seed: [1, x]
    src.count: [2, -3]
    src.colour: [red]
)");
  EXPECT_EQ(cli({"validate", file}), kExitBadInput);
  const std::string e = err.str();
  EXPECT_NE(e.find(file + ":8:24: key 'pipeline.seed': expected a non-negative whole number"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find(file + ":9:20: node 'src', key 'count': value '-3' is out of range"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find(file + ":10:5: node 'src', key 'colour': unknown parameter"), std::string::npos)
      << e;
  EXPECT_EQ(std::count(e.begin(), e.end(), '\n'), 3) << e;
}

TEST_F(Cli, RunWritesTheRunFolderAndRefusesToOverwrite) {
  const std::string file = tmp.write("good.yaml", kGood);
  const std::string dir = (tmp.path() / "out").string();
  EXPECT_EQ(cli({"run", file, "--out", dir, "--threads", "1", "--log-level", "warn"}), kExitOk)
      << err.str();
  for (const char* f : {"metrics.json", "run.log", "config.resolved.yaml", "src/made.txt"})
    EXPECT_TRUE(fs::exists(fs::path(dir) / f)) << f;
  EXPECT_NE(powderbed::testing::readFile(fs::path(dir) / "run.log").find("running t_sink"),
            std::string::npos);
  EXPECT_EQ(cli({"run", file, "--out", dir, "--log-level", "warn"}), kExitBadInput);
  EXPECT_NE(err.str().find("exists and is not empty"), std::string::npos) << err.str();
  EXPECT_EQ(cli({"run", file, "--out", dir, "--force", "--log-level", "warn"}), kExitOk);
}

TEST_F(Cli, SetAndSeedOverridesAndTheirErrors) {
  const std::string file = tmp.write("good.yaml", kGood);
  const fs::path dir = tmp.path() / "set";
  EXPECT_EQ(cli({"run", file, "--out", dir.string(), "--set", "src.count=7", "--seed", "42",
                 "--log-level", "off"}),
            kExitOk)
      << err.str();
  const std::string metrics = powderbed::testing::readFile(dir / "metrics.json");
  EXPECT_NE(metrics.find("\"seed\": 42"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("\"value\": 7"), std::string::npos) << metrics;
  EXPECT_EQ(cli({"validate", file, "--set", "ghost.count=1"}), kExitBadInput);
  EXPECT_NE(err.str().find("--set ghost.count=1: key 'ghost.count': the pipeline has no node"),
            std::string::npos)
      << err.str();
  EXPECT_EQ(cli({"validate", file, "--set", "src.count=1 m"}), kExitBadInput);
  EXPECT_NE(err.str().find("expected a whole number"), std::string::npos) << err.str();
  EXPECT_EQ(cli({"run", file, "--threads", "0"}), kExitBadInput);
  EXPECT_EQ(cli({"run", file, "--log-level", "loud"}), kExitBadInput);
  // A negative or oversized seed does not wrap around, and --out "" is not runs/... (issue 19).
  for (const char* bad : {"-1", "18446744073709551616", "4e3", ""}) {
    EXPECT_EQ(cli({"run", file, "--seed", bad, "--out", (tmp.path() / "seed").string()}),
              kExitBadInput)
        << bad;
    EXPECT_NE(err.str().find("--seed must be a whole number from 0 to 18446744073709551615"),
              std::string::npos)
        << err.str();
    EXPECT_FALSE(fs::exists(tmp.path() / "seed")) << bad;
  }
  EXPECT_EQ(cli({"run", file, "--out", ""}), kExitBadInput);
  EXPECT_NE(err.str().find("--out needs a folder"), std::string::npos) << err.str();
  const fs::path top = tmp.path() / "maxseed";
  EXPECT_EQ(cli({"run", file, "--seed", "18446744073709551615", "--out", top.string(),
                 "--log-level", "off"}),
            kExitOk)
      << err.str();
}

TEST_F(Cli, AFailedRunExitsOneAndAParameterRefusedAtRunTimeTwo) {
  const std::string file = tmp.write("fail.yaml", "nodes:\n  boom: {module: t_fail}\n");
  EXPECT_EQ(cli({"run", file, "--out", (tmp.path() / "f").string(), "--log-level", "off"}),
            kExitRunFailed);
  EXPECT_TRUE(fs::exists(tmp.path() / "f" / "metrics.json"));
  // What a module finds wrong with one of its parameters only at run time (ParamError: a
  // time step the bodies make unstable, a list behind `file`) is bad input where the node
  // set that key: file:line:column, exit 2, and what it wrote kept.
  const std::string refused =
      tmp.write("refused.yaml", "nodes:\n  boom:\n    module: t_fail\n    params: {limit: 2}\n");
  EXPECT_EQ(cli({"run", refused, "--out", (tmp.path() / "r").string(), "--log-level", "off"}),
            kExitBadInput);
  EXPECT_NE(err.str().find(refused +
                           ":4:21: node 'boom', key 'limit': limit is above what the bodies allow"),
            std::string::npos)
      << err.str();
  EXPECT_TRUE(fs::exists(tmp.path() / "r" / "boom" / "partial.txt"));
  EXPECT_TRUE(fs::exists(tmp.path() / "r" / "metrics.json"));
}

// `--set sweep.AXIS=[...]` runs part of a sweep (one seed of a study, some of its values)
// without a copy of the pipeline; the axis is named as the sweep writes it, dots and all.
// An axis the sweep does not have, or a value that is not a list, is named (exit 2).
TEST_F(Cli, SetSweepAxisRunsPartOfASweep) {
  const std::string file = tmp.write("axes.yaml", std::string(kGood) + R"(sweep:
  parameters:
    src.count: [2, 3, 4]
    pipeline.seed: [1, 2, 3]
)");
  EXPECT_EQ(cli({"validate", file}), kExitOk) << err.str();
  EXPECT_NE(out.str().find("9 sweep cases"), std::string::npos) << out.str();
  out.str("");
  EXPECT_EQ(cli({"validate", file, "--set", "sweep.pipeline.seed=[2]", "--set",
                 "sweep.src.count=[4, 2]"}),
            kExitOk)
      << err.str();
  EXPECT_NE(out.str().find("2 sweep cases"), std::string::npos) << out.str();
  const fs::path dir = tmp.path() / "part";
  EXPECT_EQ(cli({"run", file, "--out", dir.string(), "--set", "sweep.pipeline.seed=[2]", "--set",
                 "sweep.src.count=[4, 2]", "--log-level", "off"}),
            kExitOk)
      << err.str();
  const std::string summary = powderbed::testing::readFile(dir / "summary.csv");
  EXPECT_NE(summary.find("\ncase_000,ok,4,2,"), std::string::npos) << summary;
  EXPECT_NE(summary.find("\ncase_001,ok,2,2,"), std::string::npos) << summary;
  EXPECT_EQ(summary.find("case_002"), std::string::npos) << summary;
  EXPECT_EQ(cli({"validate", file, "--set", "sweep.src.colour=[1]"}), kExitBadInput);
  EXPECT_NE(err.str().find("key 'sweep.src.colour': the sweep has no axis 'src.colour' (its "
                           "axes: src.count, pipeline.seed)"),
            std::string::npos)
      << err.str();
  EXPECT_EQ(cli({"validate", file, "--set", "sweep.src.count=3"}), kExitBadInput);
  EXPECT_NE(err.str().find("a sweep axis takes a list of values"), std::string::npos) << err.str();
  EXPECT_EQ(cli({"validate", tmp.write("plain.yaml", kGood), "--set", "sweep.src.count=[3]"}),
            kExitBadInput);
  EXPECT_NE(err.str().find("the pipeline has no sweep"), std::string::npos) << err.str();
}

// `--cache DIR` puts the results that cases may share (the spread module's settled piles)
// in a folder of the user's, so that two runs on the same powder (two studies) share
// them; `--resume` keeps it. Without it each run has its own, <run>/cache.
TEST_F(Cli, RunsGivenOneCacheShareIt) {
  const std::string file = tmp.write("cache.yaml", R"(
pipeline: {name: cached}
nodes:
  mark: {module: t_cache}
sweep:
  parameters:
    pipeline.seed: [1, 2]
)");
  const fs::path cache = tmp.path() / "shared_cache";
  const auto reused = [&](const fs::path& dir) {
    const std::string summary = powderbed::testing::readFile(dir / "summary.csv");
    std::string flags;
    for (const char* c : {"case_000,ok,", "case_001,ok,"}) {
      const auto at = summary.find(c);
      if (at == std::string::npos) return summary;
      const std::string row = summary.substr(at, summary.find('\n', at) - at);
      flags += row.substr(row.find(',', std::string(c).size()) + 1, 1);
    }
    return flags;
  };
  const fs::path a = tmp.path() / "a", b = tmp.path() / "b", c = tmp.path() / "c";
  EXPECT_EQ(cli({"run", file, "--out", a.string(), "-j", "1", "--cache", cache.string(),
                 "--log-level", "off"}),
            kExitOk)
      << err.str();
  EXPECT_EQ(reused(a), "01");  // the first case left the mark, the second found it
  EXPECT_TRUE(fs::exists(cache / "mark"));
  EXPECT_FALSE(fs::exists(a / "cache"));
  EXPECT_NE(powderbed::testing::readFile(a / "resume" / "invocation.txt")
                .find("cache\t" + cache.string() + "\n"),
            std::string::npos);
  EXPECT_EQ(cli({"run", file, "--out", b.string(), "-j", "1", "--cache", cache.string(),
                 "--log-level", "off"}),
            kExitOk)
      << err.str();
  EXPECT_EQ(reused(b), "11");  // another run, the same cache
  EXPECT_EQ(cli({"run", file, "--out", c.string(), "-j", "1", "--log-level", "off"}), kExitOk);
  EXPECT_EQ(reused(c), "01");  // its own
  EXPECT_TRUE(fs::exists(c / "cache" / "mark"));
  EXPECT_EQ(cli({"run", "--resume", a.string(), "--cache", cache.string()}), kExitBadInput);
  EXPECT_NE(err.str().find("--cache cannot be given with it"), std::string::npos) << err.str();
  EXPECT_EQ(cli({"run", file, "--out", (tmp.path() / "d").string(), "--cache", ""}), kExitBadInput);
  EXPECT_NE(err.str().find("--cache needs a folder"), std::string::npos) << err.str();
  // A cache that cannot be a folder (a file in the way): bad input before any node runs.
  const std::string in_the_way = tmp.write("not_a_folder", "x");
  powderbed::testing::executionLog().clear();
  EXPECT_EQ(cli({"run", file, "--out", (tmp.path() / "e").string(), "--cache", in_the_way,
                 "--log-level", "off"}),
            kExitBadInput);
  EXPECT_NE(err.str().find("--cache " + in_the_way + " cannot be made a folder"), std::string::npos)
      << err.str();
  EXPECT_TRUE(powderbed::testing::executionLog().empty());
}

TEST_F(Cli, ModulesAndConfigDefault) {
  EXPECT_EQ(cli({"modules"}), kExitOk);
  for (const char* name : {"t_source", "t_grow", "t_sink", "t_bed"})
    EXPECT_NE(out.str().find(std::string(name) + ": test"), std::string::npos) << name;
  EXPECT_NE(out.str().find("param  radius [real, length] = 10 um; > 0 um"), std::string::npos)
      << out.str();
  EXPECT_EQ(cli({"modules", "nope"}), kExitBadInput);
  EXPECT_EQ(cli({"config", "--default", "t_grow"}), kExitOk);
  const std::string section = out.str();
  EXPECT_NE(section.find("# spheres to add"), std::string::npos) << section;
  // The printed section, with its input connected, is a valid pipeline node.
  const std::string file =
      tmp.write("from_default.yaml", section + "  src:\n    module: t_source\n");
  std::string text = powderbed::testing::readFile(file);
  const auto at = text.find("SOURCE_NODE.particles");
  ASSERT_NE(at, std::string::npos) << text;
  text.replace(at, std::string("SOURCE_NODE.particles").size(), "src.particles");
  EXPECT_EQ(cli({"validate", tmp.write("from_default.yaml", text)}), kExitOk) << err.str() << text;
  EXPECT_EQ(cli({"config", "--default", "nope"}), kExitBadInput);
  EXPECT_EQ(cli({"config"}), kExitBadInput);
}

// --threads never exceeds the cores this process may use; the log says how many it got.
TEST_F(Cli, ThreadsAreCappedAtTheCoresThisProcessMayUse) {
  const std::string file = tmp.write("good.yaml", kGood);
  const CoreBudget cores = coreBudget();
  const std::string dir = (tmp.path() / "many").string();
  EXPECT_EQ(cli({"run", file, "--out", dir, "--threads", "4096", "--log-level", "off"}), kExitOk)
      << err.str();
  const std::string log = powderbed::testing::readFile(fs::path(dir) / "run.log");
  const std::string n = std::to_string(cores.usable);
  EXPECT_NE(log.find("threads: " + n + " of " + cores.describe()), std::string::npos) << log;
  EXPECT_NE(log.find("--threads 4096 is more than the " + cores.describe() +
                     " this process may use; running " + n),
            std::string::npos)
      << log;
  // The default is the same budget, without a warning.
  const std::string dflt = (tmp.path() / "default").string();
  EXPECT_EQ(cli({"run", file, "--out", dflt, "--log-level", "off"}), kExitOk) << err.str();
  const std::string log2 = powderbed::testing::readFile(fs::path(dflt) / "run.log");
  EXPECT_NE(log2.find("threads: " + n + " of "), std::string::npos) << log2;
  EXPECT_EQ(log2.find("is more than the"), std::string::npos) << log2;
}

namespace {

const char* kStopping = R"(
pipeline: {name: stopping}
nodes:
  src: {module: t_source, params: {count: 4}}
  stop: {module: t_stop}
  sink: {module: t_sink, inputs: {particles: src.particles}}
)";

// kStopping over three cases: each try of the sweep finishes a case and stops in the next.
std::string stoppingSweep() {
  return std::string(kStopping) + R"(sweep:
  parameters:
    src.count: [2, 3, 4]
)";
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

// An interrupted run goes on with --resume: the nodes that finished are restored, not
// run again, and what they measured is in metrics.json; a finished run stays finished.
TEST_F(Cli, ResumeRestoresFinishedNodesAndRunsTheRest) {
  registry.addProductCodec(product::kParticles, powderbed::testing::sphereTextCodec());
  const std::string file = tmp.write("stopping.yaml", kStopping);
  const fs::path dir = tmp.path() / "run";
  EXPECT_EQ(cli({"run", file, "--out", dir.string(), "--log-level", "off"}), kExitRunFailed);
  const auto& log = powderbed::testing::executionLog();
  ASSERT_EQ(log.size(), 2u);  // src and stop (in the graph's order), then the stop
  EXPECT_EQ(slurp(dir / "metrics.json").find("\"count\""), std::string::npos);
  clearStopRequest();
  powderbed::testing::executionLog().clear();
  EXPECT_EQ(cli({"run", "--resume", dir.string(), "--log-level", "off"}), kExitOk) << err.str();
  ASSERT_EQ(log, std::vector<std::string>{"sink"});
  const std::string metrics = slurp(dir / "metrics.json");
  EXPECT_NE(metrics.find("\"before_stop\""), std::string::npos);  // stop's, restored
  EXPECT_NE(metrics.find("\"count\""), std::string::npos);
  EXPECT_NE(metrics.find("\"status\": \"ok\""), std::string::npos);
  powderbed::testing::executionLog().clear();
  EXPECT_EQ(cli({"run", "--resume", dir.string(), "--log-level", "off"}), kExitOk);
  EXPECT_TRUE(log.empty());
  EXPECT_EQ(slurp(dir / "metrics.json"), metrics);
}

TEST_F(Cli, ResumeRefusesOtherSettingsAChangedPipelineAndDamagedRecords) {
  registry.addProductCodec(product::kParticles, powderbed::testing::sphereTextCodec());
  const std::string file = tmp.write("stopping.yaml", kStopping);
  const fs::path dir = tmp.path() / "run";
  EXPECT_EQ(cli({"run", file, "--out", dir.string(), "--log-level", "off"}), kExitRunFailed);
  clearStopRequest();
  for (const std::vector<std::string>& bad :
       {std::vector<std::string>{"run", file, "--resume", dir.string()},
        {"run", "--resume", dir.string(), "--set", "src.count=5"},
        {"run", "--resume", dir.string(), "--seed", "4"},
        {"run", "--resume", dir.string(), "--out", "elsewhere"},
        {"run", file, "--restart-unfinished"},
        {"run", "--resume", (tmp.path() / "nothing-here").string()}}) {
    EXPECT_EQ(cli(bad), kExitBadInput) << bad[2];
    EXPECT_FALSE(err.str().empty());
  }
  EXPECT_NE(err.str().find("holds no run that can be resumed"), std::string::npos) << err.str();
  // A damaged record of a finished node: named, exit 2; --restart-unfinished runs it again.
  {
    std::ofstream cut(dir / "resume" / "nodes" / "src" / "done.txt", std::ios::trunc);
    cut << "# powderbed node record\nnode\tsrc\n";
  }
  powderbed::testing::executionLog().clear();
  EXPECT_EQ(cli({"run", "--resume", dir.string(), "--log-level", "error"}), kExitBadInput);
  EXPECT_NE(err.str().find("done.txt is truncated"), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("--restart-unfinished"), std::string::npos) << err.str();
  EXPECT_EQ(cli({"run", "--resume", dir.string(), "--restart-unfinished", "--log-level", "off"}),
            kExitOk)
      << err.str();
  EXPECT_EQ(powderbed::testing::executionLog(), (std::vector<std::string>{"src", "sink"}));
  // The pipeline file edited since: refused.
  tmp.write("stopping.yaml", std::string(kStopping) + "variables: {extra: 1}\n");
  fs::remove(dir / "resume" / "result.txt");
  EXPECT_EQ(cli({"run", "--resume", dir.string()}), kExitBadInput);
  EXPECT_NE(err.str().find("has changed since the run"), std::string::npos) << err.str();
}

// A run folder can be moved (to another disk or machine) and resumed there when the
// pipeline file it was started with is gone: the run keeps its own copy of the pipeline as
// loaded (the --set override applied), and the resume reads it, says so, and finishes as
// the unmoved run would. A file that is there but edited is still refused.
TEST_F(Cli, AMovedRunFolderResumesFromItsOwnCopyOfThePipeline) {
  registry.addProductCodec(product::kParticles, powderbed::testing::sphereTextCodec());
  const std::string file = tmp.write("stopping.yaml", kStopping);
  const fs::path dir = tmp.path() / "run";
  EXPECT_EQ(cli({"run", file, "--out", dir.string(), "--set", "src.count=6", "--log-level", "off"}),
            kExitRunFailed);
  const fs::path copy = dir / "resume" / "pipeline" / "stopping.yaml";
  ASSERT_TRUE(fs::exists(copy));
  EXPECT_NE(slurp(copy).find("count: 6"), std::string::npos) << slurp(copy);
  const fs::path moved = tmp.path() / "elsewhere" / "run";
  fs::create_directories(moved.parent_path());
  fs::rename(dir, moved);
  fs::remove(file);
  clearStopRequest();
  powderbed::testing::executionLog().clear();
  EXPECT_EQ(cli({"run", "--resume", moved.string(), "--log-level", "info"}), kExitOk) << err.str();
  EXPECT_EQ(powderbed::testing::executionLog(), std::vector<std::string>{"sink"});
  const std::string log = slurp(moved / "run.log");
  EXPECT_NE(log.find("stopping.yaml is gone; the pipeline is the run's own copy"),
            std::string::npos)
      << log;
  const std::string metrics = slurp(moved / "metrics.json");
  EXPECT_NE(metrics.find("\"status\": \"ok\""), std::string::npos);
  const auto count = metrics.find("\"count\": {");
  ASSERT_NE(count, std::string::npos) << metrics;
  const auto value = metrics.find("\"value\":", count);
  ASSERT_NE(value, std::string::npos);
  EXPECT_EQ(std::stod(metrics.substr(value + 8)), 6.0);  // the override, from the copy
  EXPECT_NE(metrics.find("\"pipeline\": \"stopping\""), std::string::npos) << metrics;
}

// A sweep stopped in its first case goes on case by case: cases that finished are kept
// (not run again), and summary.csv ends with every case.
TEST_F(Cli, ResumedSweepKeepsFinishedCasesAndEndsWithEveryCase) {
  registry.addProductCodec(product::kParticles, powderbed::testing::sphereTextCodec());
  const std::string file = tmp.write("sweep.yaml", stoppingSweep());
  const fs::path dir = tmp.path() / "sweep";
  EXPECT_EQ(cli({"run", file, "--out", dir.string(), "-j", "1", "--log-level", "off"}),
            kExitRunFailed);
  // Each try finishes one case and stops in the next one's t_stop.
  int tries = 1;
  bool edited = false;
  for (; tries < 8; ++tries) {
    clearStopRequest();
    if (cli({"run", "--resume", dir.string(), "-j", "1", "--log-level", "off"}) == kExitOk) break;
    // The first case's record names the build that finished it: as if another one had.
    const fs::path record = dir / "case_000" / "resume" / "result.txt";
    if (edited || !fs::exists(record)) continue;
    std::string text = slurp(record);
    const std::string mine = std::string("commit\t") + commitString() + "\n";
    ASSERT_NE(text.find(mine), std::string::npos) << text;
    text.replace(text.find(mine), mine.size(), "commit\tfeedc0de\n");
    std::ofstream(record) << text;
    edited = true;
  }
  EXPECT_TRUE(edited);
  EXPECT_EQ(tries, 3);
  // Over all the tries every node of every case ran exactly once.
  std::map<std::string, int> runs;
  for (const auto& n : powderbed::testing::executionLog())
    ++runs[n];
  EXPECT_EQ(runs, (std::map<std::string, int>{{"src", 3}, {"stop", 3}, {"sink", 3}}));
  const std::string summary = slurp(dir / "summary.csv");
  for (const char* row : {"\ncase_000,ok,2,1,2,", "\ncase_001,ok,3,1,3,", "\ncase_002,ok,4,1,4,"})
    EXPECT_NE(summary.find(row), std::string::npos) << summary;
  // Each row names the build that finished its case, not the one that wrote the table.
  const auto row = [&](const std::string& c) {
    const auto at = summary.find("\n" + c + ",");
    return summary.substr(at + 1, summary.find('\n', at + 1) - at - 1);
  };
  const std::string tail = std::string(",") + commitString();
  EXPECT_EQ(row("case_000").substr(row("case_000").size() - 9), ",feedc0de") << summary;
  for (const char* c : {"case_001", "case_002"})
    EXPECT_EQ(row(c).substr(row(c).size() - tail.size()), tail) << summary;
}

// A folder a run is using (its lock held) is neither resumed nor cleared by --force.
TEST_F(Cli, AFolderInUseIsNeitherResumedNorCleared) {
  registry.addProductCodec(product::kParticles, powderbed::testing::sphereTextCodec());
  const std::string file = tmp.write("stopping.yaml", kStopping);
  const fs::path dir = tmp.path() / "run";
  EXPECT_EQ(cli({"run", file, "--out", dir.string(), "--log-level", "off"}), kExitRunFailed);
  clearStopRequest();
  {
    RunFolderLock held(dir);  // as the run that is still going would hold it
    EXPECT_EQ(cli({"run", "--resume", dir.string()}), kExitBadInput);
    EXPECT_NE(err.str().find("is in use by process"), std::string::npos) << err.str();
    EXPECT_EQ(cli({"run", file, "--out", dir.string(), "--force"}), kExitBadInput);
    EXPECT_NE(err.str().find("is in use by process"), std::string::npos) << err.str();
    EXPECT_TRUE(fs::exists(dir / "metrics.json"));  // nothing was cleared
  }
  EXPECT_EQ(cli({"run", "--resume", dir.string(), "--log-level", "off"}), kExitOk) << err.str();
}

// `powderbed status` reads where a sweep stands from its folder alone: the cases not
// begun, the one interrupted (with the nodes it finished and its last progress line and
// how old that is), a case running while the folder's lock is held, and every case done
// at the end. A folder that holds no run is bad input.
TEST_F(Cli, StatusSaysWhereEachCaseOfASweepStands) {
  registry.addProductCodec(product::kParticles, powderbed::testing::sphereTextCodec());
  const std::string file = tmp.write("sweep.yaml", stoppingSweep());
  const fs::path dir = tmp.path() / "sweep";
  EXPECT_EQ(cli({"run", file, "--out", dir.string(), "-j", "1", "--log-level", "off"}),
            kExitRunFailed);
  out.str("");
  EXPECT_EQ(cli({"status", dir.string()}), kExitOk) << err.str();
  std::string s = out.str();
  EXPECT_NE(s.find(dir.string() + ": sweep stopping, last try interrupted\n"), std::string::npos)
      << s;
  EXPECT_NE(s.find("  case_000  interrupted src.count=2\n    finished: src, stop\n"),
            std::string::npos)
      << s;
  EXPECT_NE(s.find("  case_001  not begun   src.count=3\n"), std::string::npos) << s;
  EXPECT_NE(s.find("3 cases: 1 interrupted, 2 not begun\n"), std::string::npos) << s;
  // The last progress line the case's process kept, ten minutes old.
  const auto now = std::chrono::duration_cast<std::chrono::seconds>(
                       std::chrono::system_clock::now().time_since_epoch())
                       .count();
  const fs::path progress = dir / "case_000" / "resume" / "progress";
  std::ofstream(progress) << (now - 600) << "\nstop: 50.0% 10 steps/s ETA 5.0 s\n";
  out.str("");
  EXPECT_EQ(cli({"status", dir.string()}), kExitOk);
  EXPECT_NE(out.str().find("    last: stop: 50.0% 10 steps/s ETA 5.0 s (10 min ago); finished: "
                           "src, stop\n"),
            std::string::npos)
      << out.str();
  {
    // A process holds the folder and the case's line is fresh: running.
    RunFolderLock held(dir);
    std::ofstream(progress) << now << "\nstop: 60.0% 10 steps/s ETA 4.0 s\n";
    out.str("");
    EXPECT_EQ(cli({"status", dir.string()}), kExitOk);
    s = out.str();
    EXPECT_NE(s.find(", in use by process " + std::to_string(::getpid()) + "\n"), std::string::npos)
        << s;
    EXPECT_NE(
        s.find(
            "  case_000  running     src.count=2\n    stop: 60.0% 10 steps/s ETA 4.0 s; finished"),
        std::string::npos)
        << s;
    EXPECT_NE(s.find("3 cases: 1 running, 2 not begun\n"), std::string::npos) << s;
    // Held, but the case's line is ten minutes old: it waits (its turn, a pile).
    std::ofstream(progress) << (now - 600) << "\nstop: 60.0% 10 steps/s ETA 4.0 s\n";
    out.str("");
    EXPECT_EQ(cli({"status", dir.string()}), kExitOk);
    EXPECT_NE(out.str().find("  case_000  waiting     src.count=2\n    last: stop: 60.0%"),
              std::string::npos)
        << out.str();
  }
  for (int tries = 0; tries < 8; ++tries) {
    clearStopRequest();
    if (cli({"run", "--resume", dir.string(), "-j", "1", "--log-level", "off"}) == kExitOk) break;
  }
  out.str("");
  EXPECT_EQ(cli({"status", dir.string()}), kExitOk);
  s = out.str();
  EXPECT_NE(s.find("last try ok\n"), std::string::npos) << s;
  EXPECT_NE(s.find("  case_002  done        src.count=4\n"), std::string::npos) << s;
  EXPECT_NE(s.find("3 cases: 3 done\n"), std::string::npos) << s;
  // A single run that failed gives the failure's message.
  const std::string fail = tmp.write("fail.yaml", "nodes:\n  boom: {module: t_fail}\n");
  EXPECT_EQ(cli({"run", fail, "--out", (tmp.path() / "f").string(), "--log-level", "off"}),
            kExitRunFailed);
  out.str("");
  EXPECT_EQ(cli({"status", (tmp.path() / "f").string()}), kExitOk);
  EXPECT_NE(out.str().find(": run fail, last try failed\n  failed: "), std::string::npos)
      << out.str();
  // Not a run folder, or none given: one sentence, exit 2.
  EXPECT_EQ(cli({"status", tmp.path().string()}), kExitBadInput);
  EXPECT_NE(err.str().find("powderbed status: "), std::string::npos) << err.str();
  EXPECT_EQ(cli({"status"}), kExitBadInput);
  EXPECT_NE(err.str().find("missing the run folder"), std::string::npos) << err.str();
}
