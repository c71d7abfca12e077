// The dem module on the graph: configuration, outputs, bed files, restart, bad input.
#include <gtest/gtest.h>

#include <hdf5.h>

#include <fstream>
#include <map>

#include "bed_io/bed_io.hpp"
#include "powderbed/builtin_modules.hpp"
#include "powderbed/interrupt.hpp"
#include "powderbed/runner.hpp"
#include "test_util.hpp"

using namespace powderbed;
namespace fs = std::filesystem;

namespace {

class DemModule : public ::testing::Test {
 protected:
  void SetUp() override {
    initialize(registry);
    clearStopRequest();
    logger.setStderrLevel(LogLevel::kWarn);
  }
  RunResult run(const std::string& yaml, const fs::path& dir) {
    const PipelineSpec s = powderbed::testing::pipelineFromText(yaml, "dem.yaml");
    const auto errors = validatePipeline(s, registry);
    EXPECT_TRUE(errors.empty()) << (errors.empty() ? "" : errors[0].str());
    prepareRunFolder(dir, false);
    return runPipeline(s, registry, {dir, 2, &logger, nullptr, {}});
  }
  // A dem node `node` run on the bed file `file`, its params `params` (a flow map's inside).
  RunResult runOn(const std::string& file, const std::string& node, const std::string& params,
                  const fs::path& dir) {
    return run("nodes:\n  old: {module: load_bed, params: {file: " + file + "}}\n  " + node +
                   ":\n    module: dem\n    inputs: {particles: old.bed}\n    params: {" + params +
                   "}\n",
               dir);
  }
  // When runOn's node stopped (its simulated time; NaN where the run failed).
  double stopTime(const std::string& file, const std::string& node, const std::string& params,
                  const fs::path& dir) {
    const RunResult r = runOn(file, node, params, dir);
    EXPECT_EQ(r.status, RunResult::Status::kOk) << r.message;
    return r.status == RunResult::Status::kOk ? metric(r, node, "simulated_time") : NAN;
  }
  double metric(const RunResult& r, const std::string& node, const std::string& name) {
    for (const auto& m : r.metrics)
      if (m.node == node && m.metric.name == name) return m.metric.value;
    ADD_FAILURE() << "no metric " << node << "." << name;
    return NAN;
  }
  ModuleRegistry registry;
  Logger logger;
  powderbed::testing::TempDir tmp{"dem"};
};

// A loose simple-cubic block of PA12 spheres dropped onto a steel floor in a periodic box.
const char* kDrop = R"(
nodes:
  gen:
    module: lattice
    params: {lattice: sc, radius: 20 um, lattice_constant: 44 um, cells_x: 5, cells_y: 5,
             cells_z: 3, origin: [0 um, 0 um, 10 um]}
  settle:
    module: dem
    inputs: {particles: gen.particles}
    params:
      duration: 6 ms
      output_interval: 1 ms
      periodic_x: true
      periodic_y: true
      domain_max: [220 um, 220 um, 0 um]
      walls:
        - {name: floor, shape: plane, material: steel_316L}
)";

}  // namespace

TEST_F(DemModule, SettlesALatticeAndWritesSeriesAndBeds) {
  const fs::path dir = tmp.path() / "drop";
  const RunResult r = run(kDrop, dir);
  ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
  const fs::path node = dir / "settle";
  for (const char* f : {"timeseries.csv", "bed_0000.h5", "bed_0006.h5", "bed_final.h5"})
    EXPECT_TRUE(fs::exists(node / f)) << f;
  std::ifstream csv(node / "timeseries.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind(
                "time [s],kinetic_energy [J],coordination_number [1],contacts [1],floor_fx [N]", 0),
            0u)
      << header;
  int rows = 0;
  for (std::string l; std::getline(csv, l);)
    ++rows;
  EXPECT_EQ(rows, 7);  // t = 0 and every millisecond
  // At rest on the floor: the floor carries the weight of all 75 spheres.
  const double m = 1020.0 * 4.0 / 3.0 * M_PI * 20e-6 * 20e-6 * 20e-6;
  MaterialTable mats;
  const BedProduct bed = readBedFile((node / "bed_final.h5").string(), mats);
  ASSERT_EQ(bed.bodies.size(), 75u);
  ASSERT_EQ(bed.walls.size(), 1u);
  EXPECT_EQ(bed.walls[0].name, "floor");
  EXPECT_NEAR(bed.walls[0].force[2], -75 * m * 9.81, 0.02 * 75 * m * 9.81);
  // The columns of the simple cubic block settle straight down (nothing breaks the
  // symmetry): 25 columns of 3 spheres, 2 contacts each, so Nc = 2 x 50 / 75 (Eq. 19).
  EXPECT_NEAR(metric(r, "settle", "coordination_number"), 4.0 / 3.0, 1e-12);
  EXPECT_LT(metric(r, "settle", "kinetic_energy"), 1e-3 * 75 * m * 9.81 * 100e-6);
  EXPECT_EQ(bed.contacts.size(), static_cast<std::size_t>(metric(r, "settle", "contact_count")));
  EXPECT_TRUE(bed.periodic[0] && bed.periodic[1] && !bed.periodic[2]);
  EXPECT_EQ(mats[bed.bodies.material[0]].name, "PA12");
}

TEST_F(DemModule, BedFilesRoundTripExactly) {
  MaterialTable mats;
  const auto pa12 = mats.find("PA12");
  BedProduct bed;
  bed.bodies.addSphere({1e-5, 2e-5, 3e-5}, 1.5e-5, pa12, 1020);
  bed.bodies.addClump({0, 1e-4, 0}, {0.5, 0.5, 0.5, 0.5},
                      {{{1e-6, 0, 0}, 1e-5}, {{-1e-6, 0, 0}, 9e-6}}, {1e-12, {1e-22, 2e-22, 3e-22}},
                      pa12);
  bed.bodies.addFibre({{0, 0, 0}, {5e-5, 0, 0}}, 4e-6, mats.find("glass_fibre"), {1e-13, 1e-13},
                      {1e-25, 1e-25});
  bed.bodies.vx[0] = 0.123456789012345;
  bed.contacts.body_a = {0};
  bed.contacts.body_b = {1};
  bed.contacts.point = {{1, 2, 3}};
  bed.contacts.normal_force = {{0, 0, -1e-9}};
  bed.contacts.tangential_force = {{1e-10, 0, 0}};
  WallState roller;
  roller.name = "roller";
  roller.shape = "cylinder";
  roller.position = {0, 0, 1e-2};
  roller.force = {1, 2, 3};
  roller.torque = {4, 5, 6};
  roller.direction = {0, 1, 0};
  roller.radius = 1e-2;
  roller.half_length = 3e-4;
  bed.walls.push_back(roller);
  bed.time = 0.0123;
  bed.layer = 2;
  const std::string f = (tmp.path() / "b.h5").string();
  writeBedFile(bed, mats, f);
  MaterialTable other;
  other.find("steel_316L");  // different ids in the reading run
  const BedProduct back = readBedFile(f, other);
  EXPECT_EQ(back.bodies.id, bed.bodies.id);
  EXPECT_EQ(back.bodies.px, bed.bodies.px);
  EXPECT_EQ(back.bodies.vx, bed.bodies.vx);
  EXPECT_EQ(back.bodies.qy, bed.bodies.qy);
  EXPECT_EQ(back.bodies.member_oy, bed.bodies.member_oy);
  EXPECT_EQ(back.bodies.bond_rest_length, bed.bodies.bond_rest_length);
  EXPECT_EQ(other[back.bodies.material[0]].name, "PA12");
  EXPECT_EQ(other[back.bodies.fibre_material[0]].name, "glass_fibre");
  EXPECT_EQ(back.contacts.tangential_force[0][0], 1e-10);
  EXPECT_EQ(back.walls[0].name, "roller");
  EXPECT_EQ(back.walls[0].torque[2], 6.0);
  EXPECT_EQ(back.walls[0].direction[1], 1.0);
  EXPECT_EQ(back.walls[0].radius, 1e-2);
  EXPECT_EQ(back.walls[0].half_length, 3e-4);
  EXPECT_FALSE(back.walls[0].inside);
  EXPECT_EQ(back.time, 0.0123);
  EXPECT_EQ(back.layer, 2);
  EXPECT_EQ(back.bodies.nextId(), bed.bodies.nextId());
  EXPECT_FALSE(fs::exists(f + ".part"));
  // Not a bed file: one sentence naming the file.
  std::ofstream(tmp.path() / "junk.h5") << "not hdf5";
  try {
    readBedFile((tmp.path() / "junk.h5").string(), other);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("junk.h5: not an HDF5 file"), std::string::npos);
  }
  EXPECT_THROW(readBedFile((tmp.path() / "missing.h5").string(), other), std::runtime_error);
}

// A bed file carries the engine's state (issue 22, item 4): dem for 2 ms, then load_bed
// and dem for 1 ms more, ends bit for bit where dem for 3 ms straight does.
TEST_F(DemModule, ChainingThroughABedFileGoesOnBitForBit) {
  auto drop = [](const char* duration) {
    std::string y = kDrop;
    y.replace(y.find("duration: 6 ms"), 14,
              std::string("duration: ") + duration + "\n      dt: 50 ns");
    return y;
  };
  ASSERT_EQ(run(drop("2 ms"), tmp.path() / "first").status, RunResult::Status::kOk);
  ASSERT_EQ(run(drop("3 ms"), tmp.path() / "straight").status, RunResult::Status::kOk);
  const std::string again = "nodes:\n  old: {module: load_bed, params: {file: " +
                            (tmp.path() / "first" / "settle" / "bed_final.h5").string() +
                            "}}\n  settle:\n    module: dem\n    inputs: {particles: old.bed}\n"
                            "    params: {duration: 1 ms, dt: 50 ns, periodic_x: true, "
                            "periodic_y: true,\n"
                            "             domain_max: [220 um, 220 um, 0 um],\n"
                            "             walls: [{name: floor, shape: plane, material: "
                            "steel_316L}]}\n";
  const RunResult r = run(again, tmp.path() / "second");
  ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
  MaterialTable mats;
  const BedProduct x = readBedFile((tmp.path() / "straight/settle/bed_final.h5").string(), mats);
  const BedProduct y = readBedFile((tmp.path() / "second/settle/bed_final.h5").string(), mats);
  ASSERT_TRUE(x.engine_state && y.engine_state);
  EXPECT_EQ(x.engine_state->steps, 60000);
  EXPECT_EQ(y.engine_state->steps, 60000);
  EXPECT_EQ(x.time, y.time);
  EXPECT_EQ(x.bodies.px, y.bodies.px);
  EXPECT_EQ(x.bodies.pz, y.bodies.pz);
  EXPECT_EQ(x.bodies.vz, y.bodies.vz);
  EXPECT_EQ(x.bodies.wx, y.bodies.wx);
  EXPECT_EQ(x.engine_state->pair_history, y.engine_state->pair_history);
  EXPECT_EQ(x.engine_state->wall_history, y.engine_state->wall_history);
  EXPECT_GT(std::count(x.engine_state->pair_touch.begin(), x.engine_state->pair_touch.end(), 1),
            20);
}

TEST_F(DemModule, RestartFromASavedBedContinues) {
  const fs::path first = tmp.path() / "first";
  ASSERT_EQ(run(kDrop, first).status, RunResult::Status::kOk);
  const std::string again = "nodes:\n  old: {module: load_bed, params: {file: " +
                            (first / "settle" / "bed_final.h5").string() +
                            "}}\n  more:\n    module: dem\n    inputs: {particles: old.bed}\n"
                            "    params: {duration: 1 ms, periodic_x: true, periodic_y: true,\n"
                            "             domain_max: [220 um, 220 um, 0 um],\n"
                            "             walls: [{name: floor}]}\n";
  const RunResult r = run(again, tmp.path() / "second");
  ASSERT_EQ(r.status, RunResult::Status::kOk) << r.message;
  // Still at rest: the restart kept the settled state.
  EXPECT_LT(metric(r, "more", "kinetic_energy"), 1e-15);
}

// A sphere spinning in place without gravity keeps all its energy as rotation: the
// translational criterion (LIGGGHTS' ke) calls it settled at min_duration, the total one
// runs the whole duration (issue 22, item 5).
TEST_F(DemModule, TranslationalEnergyCriterionIgnoresSpin) {
  MaterialTable mats;
  BedProduct bed;
  const double r = 20e-6, m = 1020.0 * 4.0 / 3.0 * M_PI * r * r * r;
  bed.bodies.addSphere({0, 0, 0}, r, mats.find("PA12"), 1020.0);
  bed.bodies.wz[0] = 100.0;
  bed.bodies.vx[0] = 1e-9;  // all but still: 1/2 m v^2 = 1.7e-29 J
  const std::string file = (tmp.path() / "spin.h5").string();
  writeBedFile(bed, mats, file);
  auto params = [&](const char* kind) {
    return "duration: 4 ms, output_interval: 1 ms, gravity: [0, 0, 0], ke_threshold: 1e-25 J, "
           "min_duration: 1 ms, ke_energy: " +
           std::string(kind);
  };
  EXPECT_NEAR(stopTime(file, "spin", params("translational"), tmp.path() / "trans"), 1e-3, 1e-6);
  const RunResult total = runOn(file, "spin", params("total"), tmp.path() / "total");
  ASSERT_EQ(total.status, RunResult::Status::kOk) << total.message;
  EXPECT_NEAR(metric(total, "spin", "simulated_time"), 4e-3, 1e-6);
  // The spin's energy, 1/2 (2/5 m r^2) w^2, is what the total criterion saw.
  EXPECT_NEAR(metric(total, "spin", "kinetic_energy"), 0.2 * m * r * r * 1e4,
              1e-9 * 0.2 * m * r * r * 1e4);
}

// A sphere sliding without gravity or friction keeps its speed: speed_threshold above
// it stops the run at min_duration, below it the run goes the whole duration; mean and
// max agree for one particle (issue 15, item 4).
TEST_F(DemModule, SpeedCriterionStopsOnTheParticleSpeed) {
  MaterialTable mats;
  BedProduct bed;
  bed.bodies.addSphere({0, 0, 0}, 20e-6, mats.find("PA12"), 1020.0);
  bed.bodies.vx[0] = 3e-3;
  const std::string file = (tmp.path() / "slide.h5").string();
  writeBedFile(bed, mats, file);
  auto params = [&](const char* threshold, const char* measure) {
    return "duration: 4 ms, output_interval: 1 ms, gravity: [0, 0, 0], speed_threshold: " +
           std::string(threshold) + ", speed_measure: " + measure + ", min_duration: 2 ms";
  };
  for (const char* measure : {"max", "mean"}) {
    EXPECT_NEAR(stopTime(file, "slide", params("4 mm/s", measure), tmp.path() / "above" / measure),
                2e-3, 1e-6);
    EXPECT_NEAR(stopTime(file, "slide", params("2 mm/s", measure), tmp.path() / "below" / measure),
                4e-3, 1e-6);
  }
}

// A sphere rolling on a plate without slipping (no rolling resistance) rolls on at its
// speed for ever: speed_rolling: leave_out (the default) stops the run at min_duration
// although it rolls faster than the threshold; count runs the whole duration.
TEST_F(DemModule, SpeedCriterionLeavesOutASphereRollingOnThePlate) {
  MaterialTable mats;
  BedProduct bed;
  constexpr double r = 20e-6, v = 3e-3;
  bed.bodies.addSphere({0, 0, r}, r, mats.find("PA12"), 1020.0);
  bed.bodies.vx[0] = v;
  bed.bodies.wy[0] = v / r;  // the contact point at rest on the plate
  const std::string file = (tmp.path() / "roll.h5").string();
  writeBedFile(bed, mats, file);
  auto params = [&](const char* rolling) {
    return "duration: 4 ms, output_interval: 1 ms, cohesion: false, walls: [{name: floor, "
           "shape: plane, material: steel_316L}], speed_threshold: 2 mm/s, speed_rolling: " +
           std::string(rolling) + ", min_duration: 2 ms";
  };
  EXPECT_NEAR(stopTime(file, "roll", params("leave_out"), tmp.path() / "leave_out"), 2e-3, 1e-6);
  EXPECT_NEAR(stopTime(file, "roll", params("count"), tmp.path() / "count"), 4e-3, 1e-6);
}

// A duration of 1e13 s used to overflow the step count and stop at t = 0 with status ok.
TEST_F(DemModule, ADurationNoRunCouldReachIsRefused) {
  const RunResult r = run(R"(
nodes:
  gen: {module: lattice, params: {radius: 10 um, cells_x: 1, cells_y: 1, cells_z: 1}}
  d: {module: dem, inputs: {particles: gen.particles}, params: {duration: 1e13 s}}
)",
                          tmp.path() / "long");
  EXPECT_EQ(r.status, RunResult::Status::kFailed);
  EXPECT_NE(r.message.find("key 'duration': 1e+13 s is"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("more than 1e15 steps cannot be run"), std::string::npos) << r.message;
}

TEST_F(DemModule, BadConfigurationsAreCaughtBeforeOrDuringTheRun) {
  const PipelineSpec s = powderbed::testing::pipelineFromText(R"(
nodes:
  gen: {module: lattice}
  d:
    module: dem
    inputs: {particles: gen.particles}
    params:
      duration: 1 ms
      periodic_x: true
      walls:
        - {shape: box}
        - {shape: blob}
)",
                                                              "bad.yaml");
  const auto errors = validatePipeline(s, registry);
  std::string all;
  for (const auto& d : errors)
    all += d.str() + "\n";
  EXPECT_NE(all.find("node 'd.walls[1]', key 'shape': 'blob' is not one of plane, box, cylinder"),
            std::string::npos)
      << all;
  // A missing bed file is bad input, found before anything runs.
  const auto missing = validatePipeline(
      powderbed::testing::pipelineFromText(
          "nodes:\n  old: {module: load_bed, params: {file: /nonexistent/bed.h5}}\n", "lb.yaml"),
      registry);
  ASSERT_EQ(missing.size(), 1u);
  EXPECT_EQ(missing[0].str(),
            "lb.yaml:2:42: node 'old', key 'file': no bed file at '/nonexistent/bed.h5'");
  // A time step above the stable limit fails the run with the reason, as bad input on the
  // node's dt key (the CLI's exit 2: DemModuleCli.ATimeStepAboveTheStableEstimate...).
  const fs::path dir = tmp.path() / "dt";
  const RunResult r = run(R"(
nodes:
  gen: {module: lattice, params: {radius: 10 um, cells_x: 1, cells_y: 1, cells_z: 1}}
  d: {module: dem, inputs: {particles: gen.particles}, params: {duration: 1 ms, dt: 1 us}}
)",
                          dir);
  EXPECT_EQ(r.status, RunResult::Status::kFailed);
  EXPECT_TRUE(r.bad_input);
  EXPECT_NE(r.message.find("node 'd', key 'dt': time step 1e-06 s is above the stable estimate"),
            std::string::npos)
      << r.message;
}

TEST(DemModuleCli, SigintStopsTheRunAndKeepsItsOutput) {
  powderbed::testing::TempDir tmp("sigint");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string pipeline = std::string(POWDERBED_SOURCE_DIR) + "/pipelines/settle.yaml";
  const std::string out = (tmp.path() / "run").string();
  // settle.yaml runs for many seconds; SIGINT after 3 s lands in the middle of the DEM.
  // timeout signals powderbed and then its own process group, so powderbed gets SIGINT
  // twice at once: that is still one request to stop and save (a second Ctrl-C a second
  // or more later aborts at once, by design).
  const int rc = std::system(("timeout --preserve-status -s INT 3 " + bin + " run " + pipeline +
                              " --out " + out + " --threads 1 --log-level off")
                                 .c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 1);
  const std::string metrics = powderbed::testing::readFile(out + "/metrics.json");
  EXPECT_NE(metrics.find("\"status\": \"interrupted\""), std::string::npos) << metrics;
  EXPECT_TRUE(fs::exists(out + "/settle/bed_final.h5"));
  EXPECT_TRUE(fs::exists(out + "/settle/timeseries.csv"));
  MaterialTable mats;
  EXPECT_EQ(readBedFile(out + "/settle/bed_final.h5", mats).bodies.size(), 800u);
  EXPECT_FALSE(fs::exists(out + "/packing"));  // the node after it never ran
}

// A closed terminal (SIGHUP) and Slurm's warning before the time limit (SIGUSR1) stop the
// run as Ctrl-C does: status interrupted, the bed and series kept (issue 19).
TEST(DemModuleCli, HangupAndUsr1StopTheRunAndKeepItsOutput) {
  for (const char* sig : {"HUP", "USR1"}) {
    powderbed::testing::TempDir tmp(std::string("sig") + sig);
    const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
    const std::string pipeline = std::string(POWDERBED_SOURCE_DIR) + "/pipelines/settle.yaml";
    const std::string out = (tmp.path() / "run").string();
    const int rc =
        std::system(("timeout --preserve-status -s " + std::string(sig) + " 3 " + bin + " run " +
                     pipeline + " --out " + out + " --threads 1 --log-level off")
                        .c_str());
    ASSERT_TRUE(WIFEXITED(rc)) << sig;
    EXPECT_EQ(WEXITSTATUS(rc), 1) << sig;
    const std::string metrics = powderbed::testing::readFile(out + "/metrics.json");
    EXPECT_NE(metrics.find("\"status\": \"interrupted\""), std::string::npos) << sig;
    EXPECT_TRUE(fs::exists(out + "/settle/bed_final.h5")) << sig;
  }
}

namespace {
// Two loaded spheres settled by a dem node with `params` (its lines after `params:`): a
// problem only the run can see. Expects validate to pass, and the run to be bad input
// (exit 2) with `said` after the pipeline's path on stderr and metrics.json (status
// failed, the loader's node kept).
void expectBadInputFoundByTheRun(const char* name, const std::string& params,
                                 const std::string& said) {
  powderbed::testing::TempDir tmp(name);
  const std::string list = tmp.write("spheres.txt", "0 0 40e-6 30e-6\n70e-6 0 40e-6 30e-6\n");
  const std::string pipeline = tmp.write("p.yaml", R"(
nodes:
  spheres: {module: load_particles, params: {file: ')" +
                                                       list + R"('}}
  settle:
    module: dem
    inputs: {particles: spheres.particles}
    params:
      duration: 0.1 ms
)" + params);
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string out = (tmp.path() / "run").string();
  const std::string err = (tmp.path() / "err.txt").string();
  ASSERT_EQ(std::system((bin + " validate " + pipeline + " > /dev/null").c_str()), 0);
  const int rc = std::system(
      (bin + " run " + pipeline + " --out " + out + " --log-level off 2> " + err).c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  const std::string text = powderbed::testing::readFile(err);
  EXPECT_NE(text.find(pipeline + said), std::string::npos) << text;
  const std::string metrics = powderbed::testing::readFile(out + "/metrics.json");
  EXPECT_NE(metrics.find("\"status\": \"failed\""), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("\"spheres\""), std::string::npos) << metrics;  // what ran before
}
}  // namespace

// A periodic box too narrow for bodies whose size validate cannot bound (a particle
// list) is found when the engine starts: bad input all the same, exit 2 and file:line:key,
// with metrics.json (status failed) written, not a node failure (issue 19).
TEST(DemModuleCli, APeriodicBoxTooNarrowForLoadedParticlesIsBadInput) {
  expectBadInputFoundByTheRun("narrowbox",
                              "      periodic_x: true\n      domain_max: [110 um, 0 um, 0 um]\n",
                              ":10:19: node 'settle', key 'domain_max': periodic box along x "
                              "(110.000000 um) is under 2 neighbour cells");
}

// An explicit dt above the stable estimate is known only once the bodies are (the
// smallest contact sphere sets it): bad input all the same, on the node's `dt` key with its
// file:line, exit 2 and metrics.json written, not a node failure.
TEST(DemModuleCli, ATimeStepAboveTheStableEstimateIsBadInputOnTheDtKey) {
  expectBadInputFoundByTheRun("bigdt", "      dt: 1 ms\n",
                              ":9:11: node 'settle', key 'dt': time step 0.001 s is above the "
                              "stable estimate");
}

// A bed file from a newer format is refused with the file and the versions, not read as
// if it were this one (issue 19).
namespace {
// Rewrites a bed file's format_version attribute.
void setFormatVersion(const std::string& path, double v) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hid_t a = H5Aopen(file, "format_version", H5P_DEFAULT);
  H5Awrite(a, H5T_NATIVE_DOUBLE, &v);
  H5Aclose(a);
  H5Fclose(file);
}
// Replaces the one-column dataset `name` of doubles with one of `rows` zeros (a file
// whose datasets disagree, as a damaged or hand-edited one may).
void resizeDoubles(const std::string& path, const char* name, hsize_t rows) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  H5Ldelete(file, name, H5P_DEFAULT);
  const hid_t space = H5Screate_simple(1, &rows, nullptr);
  const hid_t ds =
      H5Dcreate2(file, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const std::vector<double> zeros(rows, 0.0);
  H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, zeros.data());
  H5Dclose(ds);
  H5Sclose(space);
  H5Fclose(file);
}
}  // namespace

TEST(BedFile, ANewerFormatVersionIsRefused) {
  powderbed::testing::TempDir tmp("bedversion");
  MaterialTable mats;
  BedProduct bed;
  bed.bodies.addSphere({0, 0, 0}, 10e-6, mats.find("PA12"), 1020.0);
  const std::string f = (tmp.path() / "new.h5").string();
  writeBedFile(bed, mats, f);
  setFormatVersion(f, 999);
  try {
    readBedFile(f, mats);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), f + ": bed file format version 999 is not one this build "
                                         "reads (1 to 1); use a newer powderbed");
  }
}

// load_bed's file is checked by validate: a newer format version, or a file that is not
// a bed at all, is refused by key before anything runs (they failed at run time).
TEST(BedFile, LoadBedChecksItsFileAtValidate) {
  powderbed::testing::TempDir tmp("bedvalidate");
  MaterialTable mats;
  BedProduct bed;
  bed.bodies.addSphere({0, 0, 0}, 10e-6, mats.find("PA12"), 1020.0);
  const std::string good = (tmp.path() / "good.h5").string();
  const std::string newer = (tmp.path() / "newer.h5").string();
  writeBedFile(bed, mats, good);
  writeBedFile(bed, mats, newer);
  setFormatVersion(newer, 999);
  const std::string text = tmp.write("notes.h5", "not an HDF5 file\n");
  ModuleRegistry reg;
  initialize(reg);
  auto problems = [&](const std::string& f) {
    const PipelineSpec spec = powderbed::testing::pipelineFromText(
        "nodes:\n  old: {module: load_bed, params: {file: '" + f + "'}}\n");
    std::string out;
    for (const auto& d : validatePipeline(spec, reg))
      out += d.str() + "\n";
    return out;
  };
  EXPECT_EQ(problems(good), "");
  const std::string v = problems(newer);
  EXPECT_NE(v.find("key 'file': " + newer + ": bed file format version 999"), std::string::npos)
      << v;
  const std::string n = problems(text);
  EXPECT_NE(n.find("key 'file': " + text + ": not an HDF5 file"), std::string::npos) << n;
  // The structure too: datasets of a group that disagree in length, and headers that
  // claim more rows than the file holds, are named before anything runs.
  const std::string uneven = (tmp.path() / "uneven.h5").string();
  writeBedFile(bed, mats, uneven);
  resizeDoubles(uneven, "bodies/radius", 3);
  const std::string u = problems(uneven);
  EXPECT_NE(u.find("key 'file': " + uneven +
                   ": the body datasets differ in length (bodies/id and bodies/radius)"),
            std::string::npos)
      << u;
  for (const auto& [name, what] : std::map<std::string, std::string>{
           {"huge_orientation_rows.h5", "dataset bodies/orientation claims 1086626725638 rows"},
           {"huge_member_rows.h5", "dataset members/offset claims 1099511628376 rows"},
           {"huge_body_count.h5", "dataset bodies/id claims 587202810 rows"},
           {"oversized_attribute.h5", "attribute format_version has the wrong size"}}) {
    const std::string f = std::string(POWDERBED_SOURCE_DIR) + "/tests/data/fuzz/bed/" + name;
    const std::string d = problems(f);
    EXPECT_NE(d.find("key 'file': " + f + ": " + what), std::string::npos) << d;
  }
}

// Contact indices out of range are named as read, not as 18446744073709551609 later.
TEST(BedFile, AContactNamingAMissingBodyIsRefused) {
  powderbed::testing::TempDir tmp("bedcontact");
  MaterialTable mats;
  BedProduct bed;
  bed.bodies.addSphere({0, 0, 0}, 10e-6, mats.find("PA12"), 1020.0);
  bed.bodies.addSphere({20e-6, 0, 0}, 10e-6, mats.find("PA12"), 1020.0);
  bed.contacts.body_a = {0};
  bed.contacts.body_b = {-7};
  bed.contacts.point = {{0, 0, 0}};
  bed.contacts.normal_force = {{0, 0, 0}};
  bed.contacts.tangential_force = {{0, 0, 0}};
  const std::string f = (tmp.path() / "bad.h5").string();
  writeBedFile(bed, mats, f);
  try {
    readBedFile(f, mats);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              f + ": contact 0 names body index -7, but the file has 2 bodies");
  }
}

// Damaged bed files that fuzz/run.sh bed found (tests/data/fuzz/bed/): headers claiming
// billions of rows made the reader allocate them (std::bad_alloc, or ASan's "requested
// allocation size exceeds maximum"), an attribute larger than expected overflowed the
// reader's buffer, and a material column shorter than the names was read past its end.
// Each is now one sentence naming the file and what is wrong.
TEST(BedFile, DamagedFilesFoundByFuzzingAreRefusedWithOneSentence) {
  const std::map<std::string, std::string> expect = {
      {"huge_orientation_rows.h5", "dataset bodies/orientation claims 1086626725638 rows"},
      {"huge_material_rows.h5", "dataset materials/youngs_modulus claims"},
      {"huge_member_rows.h5", "dataset members/offset claims 1099511628376 rows"},
      {"huge_body_count.h5", "dataset bodies/id claims 587202810 rows"},
      {"oversized_attribute.h5", "attribute format_version has the wrong size"},
      {"short_material_column.h5", "material names and properties differ in count"},
      // The second 30-minute run: undefined behaviour (UBSan) on an id at the top of its
      // range and a member range whose end overflowed an int; refused by the checks of
      // BodyStore::validate, which now run before the id counters are restored.
      {"largest_body_id.h5", "clump id 4 has a non-finite position, velocity or spin"},
      {"member_range_overflow.h5", "clump id 1 has an invalid member range"},
  };
  for (const auto& [name, what] : expect) {
    const std::string f = std::string(POWDERBED_SOURCE_DIR) + "/tests/data/fuzz/bed/" + name;
    MaterialTable mats;
    try {
      readBedFile(f, mats);
      ADD_FAILURE() << name << " was read";
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()).rfind(f + ": " + what, 0), 0u) << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << name << ": " << e.what();
    }
  }
}

// The parameter groups the three process modules share are one declaration each: the
// same keys with the same type, default, range and doc in dem, spread and aor.
TEST(ProcessModules, ShareTheirEngineParameterGroups) {
  ModuleRegistry reg;
  initialize(reg);
  auto spec = [&](const std::string& module, const std::string& key) -> const ParamSpec* {
    const ModuleInfo* info = reg.find(module);
    if (!info) return nullptr;
    for (const ParamSpec& p : info->params)
      if (p.name == key) return &p;
    return nullptr;
  };
  for (const char* key : {"cohesion", "bond_damping", "dt", "dt_rule", "dt_fraction", "force_dt",
                          "checkpoint_interval"}) {
    const ParamSpec* d = spec("dem", key);
    ASSERT_NE(d, nullptr) << key;
    for (const char* module : {"spread", "aor"}) {
      const ParamSpec* o = spec(module, key);
      ASSERT_NE(o, nullptr) << module << " lacks " << key;
      EXPECT_EQ(o->type, d->type) << module << "." << key;
      EXPECT_EQ(o->default_text, d->default_text) << module << "." << key;
      EXPECT_EQ(o->rangeText(), d->rangeText()) << module << "." << key;
      EXPECT_EQ(o->doc, d->doc) << module << "." << key;
    }
  }
  for (const char* key :
       {"settle_on", "settle_speed", "settle_ke", "settle_energy", "settle_min", "settle_max"}) {
    const ParamSpec* s = spec("spread", key);
    const ParamSpec* a = spec("aor", key);
    ASSERT_NE(s, nullptr) << key;
    ASSERT_NE(a, nullptr) << key;
    EXPECT_EQ(s->doc, a->doc) << key;
    EXPECT_EQ(s->default_text, a->default_text) << key;
  }
}
