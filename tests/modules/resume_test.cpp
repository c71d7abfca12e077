// Checkpoint and resume of the process modules (dem/step_driver.hpp): a run interrupted
// at an arbitrary step and resumed gives the same bed, series and metrics, bit for bit,
// as one that was never stopped, on another thread count; a damaged checkpoint is
// refused by name and the node starts over only when asked.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include "bed_io/bed_io.hpp"
#include "powderbed/builtin_modules.hpp"
#include "powderbed/interrupt.hpp"
#include "powderbed/pipeline.hpp"
#include "powderbed/runner.hpp"
#include "test_util.hpp"

using namespace powderbed;
using powderbed::testing::TempDir;
namespace fs = std::filesystem;

namespace {

// Spheres and clumps falling onto a plate in a periodic box, with a wall load series.
const char* kDem = R"(pipeline: {name: resume_dem, seed: 5}
nodes:
  cloud:
    module: powder_generator
    params:
      polymer_count: 80
      size_distribution: fixed
      size: 50 um
      small_size_limit: 100 um
      region_x: [0 um, 300 um]
      region_y: [0 um, 300 um]
      region_z_min: 20 um
      solid_fraction: 30 %
  drop:
    module: dem
    inputs: {particles: cloud.particles}
    params:
      duration: 3 ms
      output_interval: 0.25 ms
      periodic_x: true
      periodic_y: true
      domain_max: [300 um, 300 um, 0 um]
      snapshots: false
      walls:
        - {name: plate, shape: plane, position: [0 um, 0 um, 0 um]}
)";

PipelineSpec parse(const TempDir& tmp, const std::string& name, const std::string& yaml) {
  const std::string file = tmp.write(name, yaml);
  return parsePipeline(loadConfigFile(file), file);
}

RunResult runIn(const PipelineSpec& spec, const fs::path& dir, int threads, bool resume,
                bool restart = false) {
  ModuleRegistry reg;
  initialize(reg);
  EXPECT_TRUE(validatePipeline(spec, reg).empty());
  Logger log;
  log.setStderrLevel(LogLevel::kOff);
  log.openFile((dir / "run.log").string());
  RunOptions o{dir, threads, &log, nullptr, {}, resume, restart};
  if (!resume) prepareRunFolder(dir, true);
  return runPipeline(spec, reg, o);
}

std::vector<std::vector<std::string>> csvRows(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f(1);
    for (char c : line)
      if (c == ',')
        f.emplace_back();
      else
        f.back().push_back(c);
    rows.push_back(f);
  }
  return rows;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Asks the run to stop (as SIGINT does) once `csv` has a data row whose column `col`
// holds `value` and at least `min_rows` rows: an arbitrary step, wherever the slice
// happens to be. Returns the thread; `armed` false stops it waiting.
std::thread stopWhen(fs::path csv, std::size_t col, std::string value, std::size_t min_rows,
                     std::atomic<bool>& armed) {
  return std::thread([=, &armed] {
    while (armed) {
      const auto rows = csvRows(csv);
      std::size_t matching = 0;
      for (std::size_t r = 1; r < rows.size(); ++r)
        matching += rows[r].size() > col && rows[r][col] == value;
      if (matching >= min_rows) {
        requestStop();
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
}

// Asks the run to stop once `csv` holds `rows` lines (header included).
std::thread stopAfterRows(fs::path csv, std::size_t rows, std::atomic<bool>& armed) {
  return std::thread([=, &armed] {
    while (armed) {
      if (csvRows(csv).size() >= rows) {
        requestStop();
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
}

// `spec` run straight through in <tmp>/straight on `threads` threads (it must end ok),
// and the folder <tmp>/stopped for the run that is stopped and resumed.
std::pair<fs::path, fs::path> straightRun(const TempDir& tmp, const PipelineSpec& spec,
                                          int threads) {
  const fs::path straight = tmp.path() / "straight", stopped = tmp.path() / "stopped";
  fs::create_directories(straight);
  fs::create_directories(stopped);
  const RunResult r = runIn(spec, straight, threads, false);
  EXPECT_EQ(r.status, RunResult::Status::kOk) << r.message;
  return {straight, stopped};
}

void expectSameBeds(const fs::path& a, const fs::path& b) {
  MaterialTable ma, mb;
  const BedProduct x = readBedFile(a.string(), ma), y = readBedFile(b.string(), mb);
  ASSERT_EQ(x.bodies.id, y.bodies.id);
  EXPECT_EQ(x.bodies.flags, y.bodies.flags);
  for (auto f : {&BodyStore::px, &BodyStore::py, &BodyStore::pz, &BodyStore::vx, &BodyStore::vy,
                 &BodyStore::vz, &BodyStore::wx, &BodyStore::wy, &BodyStore::wz, &BodyStore::qw,
                 &BodyStore::qx, &BodyStore::qy, &BodyStore::qz})
    EXPECT_EQ(x.bodies.*f, y.bodies.*f);
  EXPECT_EQ(x.time, y.time);
  EXPECT_EQ(x.contacts.body_a, y.contacts.body_a);
  EXPECT_EQ(x.contacts.normal_force, y.contacts.normal_force);
  EXPECT_EQ(x.contacts.tangential_force, y.contacts.tangential_force);
  ASSERT_TRUE(x.engine_state && y.engine_state);
  EXPECT_EQ(x.engine_state->steps, y.engine_state->steps);
  EXPECT_EQ(x.engine_state->pair_history, y.engine_state->pair_history);
  EXPECT_EQ(x.engine_state->wall_history, y.engine_state->wall_history);
  EXPECT_EQ(x.engine_state->body_load, y.engine_state->body_load);
}

// Every metric but the wall times.
std::vector<std::string> metricLines(const fs::path& run) {
  std::vector<std::string> out;
  std::istringstream in(slurp(run / "metrics.json"));
  bool wall = false;
  for (std::string l; std::getline(in, l);) {
    if (l.find("\"wall_time_s\"") != std::string::npos) wall = true;
    if (!wall) out.push_back(l);
  }
  return out;
}

}  // namespace

TEST(Resume, SpreadStoppedInEachPhaseGoesOnBitForBit) {
  clearStopRequest();
  TempDir tmp("resume");
  const std::string file = POWDERBED_SOURCE_DIR "/tests/data/resume_spread.yaml";
  const PipelineSpec spec = parsePipeline(loadConfigFile(file), file);
  const fs::path straight = tmp.path() / "straight", stopped = tmp.path() / "stopped";
  fs::create_directories(straight);
  fs::create_directories(stopped);
  ASSERT_EQ(runIn(spec, straight, 1, false).status, RunResult::Status::kOk);
  const fs::path series = stopped / "spread" / "timeseries.csv";
  // Stopped while the pile settles (phase 0), during the pass (1), while the layer
  // settles (2); each try resumed on another thread count than the last.
  int tries = 0;
  for (const char* phase : {"0", "1", "2"}) {
    std::atomic<bool> armed{true};
    std::thread stopper = stopWhen(series, 1, phase, phase[0] == '1' ? 3 : 2, armed);
    const RunResult r = runIn(spec, stopped, 1 + tries % 2, tries > 0);
    armed = false;
    stopper.join();
    ++tries;
    ASSERT_EQ(r.status, RunResult::Status::kInterrupted) << "phase " << phase << ": " << r.message;
    EXPECT_TRUE(fs::exists(stopped / "spread" / "checkpoint.h5"));
    clearStopRequest();
  }
  const RunResult r = runIn(spec, stopped, 2, true);
  ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
  EXPECT_FALSE(fs::exists(stopped / "spread" / "checkpoint.h5"));
  expectSameBeds(straight / "spread" / "bed_final.h5", stopped / "spread" / "bed_final.h5");
  EXPECT_EQ(slurp(straight / "spread" / "timeseries.csv"), slurp(series));
  EXPECT_EQ(metricLines(straight), metricLines(stopped));
  // The run log tells each resume where it went on from.
  const std::string log = slurp(stopped / "run.log");
  std::size_t resumes = 0;
  for (std::size_t at = log.find("going on from checkpoint"); at != std::string::npos;
       at = log.find("going on from checkpoint", at + 1))
    ++resumes;
  EXPECT_EQ(resumes, 3u);
}

TEST(Resume, DemStoppedMidIntervalGoesOnBitForBitAndADamagedCheckpointIsRefused) {
  clearStopRequest();
  TempDir tmp("resume");
  const PipelineSpec spec = parse(tmp, "dem.yaml", kDem);
  const auto [straight, stopped] = straightRun(tmp, spec, 2);
  const fs::path series = stopped / "drop" / "timeseries.csv";
  {
    std::atomic<bool> armed{true};
    // Stop four rows in, anywhere in the fifth interval.
    std::thread stopper = stopAfterRows(series, 5, armed);
    const RunResult r = runIn(spec, stopped, 1, false);
    armed = false;
    stopper.join();
    ASSERT_EQ(r.status, RunResult::Status::kInterrupted) << r.message;
    clearStopRequest();
  }
  const fs::path ck = stopped / "drop" / "checkpoint.h5";
  ASSERT_TRUE(fs::exists(ck));
  // A truncated copy: refused by name, as bad input, with the way to start over.
  const fs::path keep = tmp.path() / "checkpoint.h5";
  fs::copy_file(ck, keep);
  fs::resize_file(ck, fs::file_size(ck) / 2);
  RunResult bad = runIn(spec, stopped, 1, true);
  EXPECT_EQ(bad.status, RunResult::Status::kFailed);
  EXPECT_TRUE(bad.bad_input);
  EXPECT_NE(bad.message.find(ck.string()), std::string::npos) << bad.message;
  EXPECT_NE(bad.message.find("--restart-unfinished"), std::string::npos) << bad.message;
  // The good checkpoint goes on bit for bit, on two threads.
  fs::copy_file(keep, ck, fs::copy_options::overwrite_existing);
  const RunResult r = runIn(spec, stopped, 2, true);
  ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
  expectSameBeds(straight / "drop" / "bed_final.h5", stopped / "drop" / "bed_final.h5");
  EXPECT_EQ(slurp(straight / "drop" / "timeseries.csv"), slurp(series));
  EXPECT_EQ(metricLines(straight), metricLines(stopped));
}

TEST(Resume, ADamagedCheckpointStartsOverWhenAsked) {
  clearStopRequest();
  TempDir tmp("resume");
  const PipelineSpec spec = parse(tmp, "dem.yaml", kDem);
  const auto [straight, stopped] = straightRun(tmp, spec, 1);
  // Stop once two rows are there, then spoil the checkpoint entirely.
  std::atomic<bool> armed{true};
  std::thread stopper = stopAfterRows(stopped / "drop" / "timeseries.csv", 3, armed);
  ASSERT_EQ(runIn(spec, stopped, 1, false).status, RunResult::Status::kInterrupted);
  armed = false;
  stopper.join();
  clearStopRequest();
  std::ofstream(stopped / "drop" / "checkpoint.h5", std::ios::trunc) << "not HDF5";
  EXPECT_TRUE(runIn(spec, stopped, 1, true).bad_input);
  const RunResult r = runIn(spec, stopped, 1, true, true);
  ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
  expectSameBeds(straight / "drop" / "bed_final.h5", stopped / "drop" / "bed_final.h5");
  EXPECT_EQ(slurp(straight / "drop" / "timeseries.csv"),
            slurp(stopped / "drop" / "timeseries.csv"));
}
