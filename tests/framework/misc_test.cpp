#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>

#include "powderbed/interrupt.hpp"
#include "powderbed/json.hpp"
#include "powderbed/log.hpp"
#include "powderbed/module.hpp"
#include "powderbed/progress.hpp"
#include "powderbed/quantile.hpp"
#include "test_util.hpp"

using namespace powderbed;

TEST(Json, DumpsValidJsonThatParsesBack) {
  Json j;
  j["name"] = "a \"quoted\"\nline";
  j["pi"] = 3.141592653589793;
  j["nan"] = std::nan("");
  j["list"].push(1);
  j["list"].push(Json(true));
  j["nested"]["x"] = 1e-300;
  const YAML::Node y = YAML::Load(j.dump());
  EXPECT_EQ(y["name"].as<std::string>(), "a \"quoted\"\nline");
  EXPECT_EQ(y["pi"].as<double>(), 3.141592653589793);
  EXPECT_TRUE(y["nan"].IsNull());
  EXPECT_EQ(y["list"].size(), 2u);
  EXPECT_EQ(y["nested"]["x"].as<double>(), 1e-300);
  EXPECT_EQ(Json(2.5).dump(0), "2.5");
}

TEST(Progress, LineHasPercentRateAndEta) {
  EXPECT_EQ(ProgressReporter::formatLine("spread", 250, 1000, 5.0, "steps"),
            "spread:  25.0% 50 steps/s ETA 15.0 s");
  EXPECT_EQ(ProgressReporter::formatDuration(65), "1m 05s");
  EXPECT_EQ(ProgressReporter::formatDuration(7322), "2h 02m");
  EXPECT_EQ(ProgressReporter::formatDuration(NAN), "?");
}

// A stage that slows down (a cloud that falls fast and then piles up; a placement that
// slows as its box fills): the recent rate is the last minute's, where the mean since the
// start would promise an ETA several times too early.
TEST(Progress, TheRateIsTheLastMinutesNotTheMeanSinceTheStart) {
  RecentRate r;
  r.reset(0.0, 0);
  std::uint64_t done = 0;
  double t = 0.0;
  for (int k = 0; k < 1000; ++k) {  // 100 s at 1,000 units/s, sampled every 0.1 s
    t += 0.1, done += 100;
    r.add(t, done);
  }
  EXPECT_NEAR(r.rate(t, done), 1000.0, 1e-6);
  for (int k = 0; k < 1200; ++k) {  // then 120 s at 100 units/s
    t += 0.1, done += 10;
    r.add(t, done);
  }
  EXPECT_NEAR(r.rate(t, done), 100.0, 1e-6);
  const double mean = static_cast<double>(done) / t;  // 509
  EXPECT_GT(mean, 5.0 * r.rate(t, done));
  // Half a minute after a change the rate lies between the two.
  for (int k = 0; k < 300; ++k) {
    t += 0.1, done += 40;
    r.add(t, done);
  }
  EXPECT_GT(r.rate(t, done), 100.0);
  EXPECT_LT(r.rate(t, done), 400.0);
  // Before any time has passed: 0, and the ETA unknown.
  RecentRate fresh;
  fresh.reset(5.0, 10);
  EXPECT_EQ(fresh.rate(5.0, 10), 0.0);
  EXPECT_EQ(ProgressReporter::formatRateLine("spread", 250, 1000, 0.0, 5.0, "steps"),
            "spread:  25.0% 0 steps/s ETA ?");
  EXPECT_EQ(ProgressReporter::formatRateLine("spread", 250, 1000, 100.0, 5.0, "steps"),
            "spread:  25.0% 100 steps/s ETA 7.5 s");
}

TEST(Interrupt, RequestAndClear) {
  clearStopRequest();
  EXPECT_FALSE(stopRequested());
  requestStop();
  EXPECT_TRUE(stopRequested());
  clearStopRequest();
  EXPECT_FALSE(stopRequested());
}

// mpirun sends SIGKILL 1 s after it passes SIGTERM on, so the status a batch script reads
// must be on disk when the handler returns, not when the run has flushed.
TEST(Interrupt, TheFirstSignalWritesTheStatusFileBeforeTheRunFlushes) {
  powderbed::testing::TempDir dir("interrupt_status");
  const auto status = dir.path() / "status";
  installInterruptHandlers();
  clearStopRequest();
  setInterruptStatusFile(status.string());
  std::raise(SIGINT);
  EXPECT_TRUE(stopRequested());
  EXPECT_EQ(powderbed::testing::readFile(status), "interrupted\n");
  EXPECT_FALSE(std::filesystem::exists(status.string() + ".signal.tmp"));
  // Without a file (setInterruptStatusFile("")), a signal writes nothing.
  std::filesystem::remove(status);
  clearStopRequest();
  setInterruptStatusFile("");
  std::raise(SIGINT);
  EXPECT_TRUE(stopRequested());
  EXPECT_FALSE(std::filesystem::exists(status));
  clearStopRequest();
}

TEST(Log, LevelsAndFile) {
  EXPECT_EQ(parseLogLevel("debug"), LogLevel::kDebug);
  EXPECT_THROW(parseLogLevel("loud"), std::invalid_argument);
  powderbed::testing::TempDir tmp("log");
  Logger log;
  log.setStderrLevel(LogLevel::kOff);
  log.openFile((tmp.path() / "x.log").string(), LogLevel::kInfo);
  log.debug("src", "hidden");
  log.warn("src", "shown");
  log.closeFile();
  const std::string text = powderbed::testing::readFile(tmp.path() / "x.log");
  EXPECT_EQ(text.find("hidden"), std::string::npos);
  EXPECT_NE(text.find("warn  src: shown"), std::string::npos) << text;
}

TEST(Seeds, PerNodeStreamsAreDeterministicAndDistinct) {
  EXPECT_EQ(mixSeed(1, "gen"), mixSeed(1, "gen"));
  EXPECT_NE(mixSeed(1, "gen"), mixSeed(2, "gen"));
  EXPECT_NE(mixSeed(1, "gen"), mixSeed(1, "layers[0].gen"));
}

TEST(Registry, InitializeTwiceIsHarmlessButConflictsAreNot) {
  ModuleRegistry r;
  ModuleInfo m;
  m.name = "x";
  m.outputs = {{"o", {product::kMetrics}, true, ""}};
  m.make = [](const Params&) -> std::unique_ptr<Module> { return nullptr; };
  r.add(m);
  r.add(m);
  EXPECT_EQ(r.all().size(), 1u);
  ModuleInfo other = m;
  other.outputs = {{"p", {product::kMetrics}, true, ""}};
  EXPECT_THROW(r.add(other), std::logic_error);
  ModuleInfo two_types = m;
  two_types.name = "y";
  two_types.outputs = {{"o", {product::kMetrics, product::kBed}, true, ""}};
  EXPECT_THROW(r.add(two_types), std::logic_error);
}

TEST(Progress, NoteIsShownAfterTheLineUntilTheNextStage) {
  powderbed::testing::TempDir tmp{"progress"};
  const std::string path = (tmp.path() / "log.txt").string();
  {
    Logger log;
    log.setStderrLevel(LogLevel::kOff);
    log.openFile(path);
    ProgressReporter r(ProgressReporter::Mode::kPlain, &log, 0.0);
    r.begin("spread", 100);
    r.setNote("another process is competing for the cores");
    r.update(10);
    r.end();
    r.begin("settle", 100);
    r.update(20);
    r.end();
  }
  const std::string text = powderbed::testing::readFile(path);
  EXPECT_NE(text.find("ETA"), std::string::npos) << text;
  EXPECT_NE(text.find(" (another process is competing for the cores)"), std::string::npos) << text;
  const auto settle = text.find("settle:");
  ASSERT_NE(settle, std::string::npos) << text;
  EXPECT_EQ(text.find("competing", settle), std::string::npos) << text;
}

// The latest line also goes to the progress file (with the time it was written) for
// `powderbed status`: the first line of a stage at once, later ones at most every 5 s.
TEST(Progress, TheLatestLineIsKeptInTheProgressFile) {
  powderbed::testing::TempDir tmp{"progress_file"};
  const auto file = tmp.path() / "case" / "resume" / "progress";
  ProgressReporter r(ProgressReporter::Mode::kPlain, nullptr, 0.0);
  r.setFile(file.string());
  r.begin("spread", 100);
  const auto before = std::chrono::duration_cast<std::chrono::seconds>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count();
  ::testing::internal::CaptureStderr();
  r.update(10);
  r.update(20);  // within 5 s of the first: the file keeps the first
  ::testing::internal::GetCapturedStderr();
  r.end();
  const std::string text = powderbed::testing::readFile(file.string());
  const auto nl = text.find('\n');
  ASSERT_NE(nl, std::string::npos) << text;
  const long long t = std::stoll(text.substr(0, nl));
  EXPECT_GE(t, before);
  EXPECT_LE(t, before + 5);
  EXPECT_EQ(text.substr(nl + 1, 15), "spread:  10.0% ") << text;
  EXPECT_EQ(text.back(), '\n');
  // Another file (the next case): its first line at once.
  r.setFile((tmp.path() / "other").string());
  r.begin("settle", 100);
  ::testing::internal::CaptureStderr();
  r.update(50);
  ::testing::internal::GetCapturedStderr();
  EXPECT_NE(powderbed::testing::readFile((tmp.path() / "other").string()).find("settle:  50.0% "),
            std::string::npos);
}

// numpy.quantile / statistics.quantiles(method='inclusive') of the same values, worked by
// hand: rank p (n - 1), linear between the neighbours.
TEST(Quantile, InterpolatesBetweenTheClosestRanksAsNumpy) {
  const std::vector<double> odd = {5, 1, 4, 2, 3};  // sorted 1..5
  EXPECT_DOUBLE_EQ(quantile(odd, 0.5), 3.0);
  EXPECT_DOUBLE_EQ(quantile(odd, 0.9), 4.6);  // rank 3.6
  EXPECT_DOUBLE_EQ(quantile(odd, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(quantile(odd, 1.0), 5.0);
  // An even count: the median is the mean of the two middle values (12 windows: the
  // 6th and 7th, not the upper middle one alone).
  const std::vector<double> even = {0.40, 0.05, 0.37, 0.30, 0.02, 0.36,
                                    0.41, 0.28, 0.15, 0.33, 0.21, 0.03};
  EXPECT_DOUBLE_EQ(quantile(even, 0.5), 0.5 * (0.28 + 0.30));
  EXPECT_DOUBLE_EQ(quantile(even, 0.25), 0.05 + 0.75 * (0.15 - 0.05));  // rank 2.75
  EXPECT_EQ(quantile({}, 0.5), 0.0);
  EXPECT_EQ(quantile({7.0}, 0.9), 7.0);
}
