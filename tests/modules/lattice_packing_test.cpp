#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <sstream>

#include "lattice/lattice.hpp"
#include "packing_density/packing_density.hpp"
#include "powderbed/builtin_modules.hpp"
#include "powderbed/calibrator.hpp"
#include "powderbed/pipeline.hpp"
#include "run_node.hpp"
#include "test_util.hpp"
#ifdef POWDERBED_HAVE_BED_IO
#include "bed_io/bed_io.hpp"
#endif

using namespace powderbed;

namespace {

// A box of whole unit cells, shifted off the lattice by an arbitrary offset: whatever the
// offset, it holds exactly the lattice's solid fraction.
double measuredFraction(LatticeType t, double r, double offset) {
  LatticeSpec s;
  s.type = t;
  s.radius = r;
  s.cells = {6, 6, 6};
  BodyStore b;
  buildLattice(s, 0, 1000.0, b);
  const double a = touchingLatticeConstant(t, r);
  const double lo = a + offset;
  const Box box{{lo, lo, lo}, {lo + 3 * a, lo + 3 * a, lo + 3 * a}};
  return spherePackingDensity(b, box).packing_density;
}

}  // namespace

TEST(LatticePacking, ExactClippingGivesTheLatticeSolidFractions) {
  const double r = 25e-6;
  for (double offset : {0.0, 0.37 * r, 1.91 * r}) {
    EXPECT_NEAR(measuredFraction(LatticeType::kFaceCentredCubic, r, offset),
                M_PI / (3 * std::sqrt(2.0)), 1e-9)
        << offset;
    EXPECT_NEAR(measuredFraction(LatticeType::kBodyCentredCubic, r, offset),
                M_PI * std::sqrt(3.0) / 8, 1e-9)
        << offset;
    EXPECT_NEAR(measuredFraction(LatticeType::kSimpleCubic, r, offset), M_PI / 6, 1e-9) << offset;
  }
}

// A periodic simple cubic lattice whose spheres straddle the periodic faces (centres on
// x, y = 0, a, 2a, ...): only with the images counted does the box hold pi / 6 (issue 22).
TEST(LatticePacking, PeriodicImagesAreCountedExactly) {
  const double r = 25e-6, a = 2 * r;
  const int n = 6;
  const double L = n * a;
  BodyStore b;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        b.addSphere({i * a, j * a, r + k * a}, r, 0, 1000.0);
  const Box box{{0, 0, 0}, {L, L, n * a}};
  Periodicity per;
  per.periodic = {true, true, false};
  per.period = {L, L, 0};
  EXPECT_NEAR(spherePackingDensity(b, box, per).packing_density, M_PI / 6.0, 1e-12);
  // Without them: the spheres on x = 0 and y = 0 are cut in half and a quarter.
  const double plain = spherePackingDensity(b, box).packing_density;
  EXPECT_NEAR(plain, M_PI / 6.0 * (1.0 - 1.0 / (2 * n)) * (1.0 - 1.0 / (2 * n)), 1e-12);
  // A box wider than the period counts the repeated material again, as the infinite bed has.
  const Box wide{{-0.5 * L, 0, 0}, {1.5 * L, L, n * a}};
  EXPECT_NEAR(spherePackingDensity(b, wide, per).packing_density, M_PI / 6.0, 1e-12);
}

TEST(LatticePacking, RejectsNonSpheres) {
  BodyStore b;
  b.addClump({0, 0, 0}, {1, 0, 0, 0}, {{{0, 0, 0}, 1e-6}}, {1e-12, {1e-24, 1e-24, 1e-24}}, 0);
  EXPECT_THROW(spherePackingDensity(b, {{-1, -1, -1}, {1, 1, 1}}), std::runtime_error);
}

TEST(LatticePacking, OverlappingLatticeConstantIsABadParameter) {
  ModuleRegistry reg;
  initialize(reg);
  initialize(reg);  // idempotent
  const PipelineSpec s = powderbed::testing::pipelineFromText(
      "nodes:\n  l: {module: lattice, params: {lattice: sc, radius: 10 um, lattice_constant: 15 "
      "um}}\n",
      "lat.yaml");
  const auto d = validatePipeline(s, reg);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NE(
      d[0].str().find("lat.yaml:2:79: node 'l', key 'lattice_constant': lattice constant 15 um "
                      "makes the spheres overlap"),
      std::string::npos)
      << d[0].str();
}

TEST(LatticePacking, StackedFccLayersThroughTheRealBinary) {
  powderbed::testing::TempDir tmp("lattice");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string pipeline =
      std::string(POWDERBED_SOURCE_DIR) + "/pipelines/lattice_packing.yaml";
  const std::string out = (tmp.path() / "run").string();
  const int rc =
      std::system((bin + " run " + pipeline + " --out " + out + " --log-level warn").c_str());
  ASSERT_EQ(WEXITSTATUS(rc), 0);
  const YAML::Node j = YAML::LoadFile(out + "/metrics.json");
  EXPECT_EQ(j["status"].as<std::string>(), "ok");
  // Whole FCC cells: pi / (3 sqrt 2).
  EXPECT_NEAR(j["metrics"]["packing"]["packing_density"]["value"].as<double>(),
              M_PI / (3 * std::sqrt(2.0)), 1e-9);
  // The same box through the voxel analyser: exact clipping and the 1.5 um grid.
  EXPECT_NEAR(j["metrics"]["voxels"]["packing_density"]["value"].as<double>(),
              M_PI / (3 * std::sqrt(2.0)), 1e-9);
  EXPECT_NEAR(j["metrics"]["voxels"]["packing_density_voxel"]["value"].as<double>() /
                  (M_PI / (3 * std::sqrt(2.0))),
              1.0, 0.005);
  EXPECT_EQ(j["metrics"]["layers[2].recoat"]["particle_count"]["value"].as<int>(), 4 * 288);
  for (int layer = 0; layer < 3; ++layer)
    EXPECT_TRUE(std::filesystem::exists(tmp.path() / "run" / "layers" /
                                        ("00" + std::to_string(layer)) / "recoat" /
                                        "particles.csv"));
  // The repeat's table: a row per layer with its count (288 more each), and the same
  // table in the report.
  {
    std::ifstream csv(out + "/layers/iterations.csv");
    std::string line;
    ASSERT_TRUE(std::getline(csv, line));
    EXPECT_EQ(line, "iteration,recoat.particle_count [1],recoat.lattice_solid_fraction [1]");
    for (int layer = 0; layer < 3; ++layer) {
      ASSERT_TRUE(std::getline(csv, line));
      EXPECT_EQ(
          line.rfind(std::to_string(layer) + "," + std::to_string(288 * (layer + 2)) + ",", 0), 0u)
          << line;
    }
    EXPECT_FALSE(std::getline(csv, line));
    std::ifstream html(out + "/report.html");
    const std::string page((std::istreambuf_iterator<char>(html)),
                           std::istreambuf_iterator<char>());
    EXPECT_NE(page.find("<h2>Per iteration: layers</h2>"), std::string::npos);
  }
  // Again into the same folder: refused with exit code 2, nothing lost.
  const int again = std::system(
      (bin + " run " + pipeline + " --out " + out + " --log-level off 2>/dev/null").c_str());
  EXPECT_EQ(WEXITSTATUS(again), 2);
  EXPECT_TRUE(std::filesystem::exists(out + "/metrics.json"));
}

TEST(Quickstart, SpreadsALayerEndToEndThroughTheRealBinary) {
  powderbed::testing::TempDir tmp("quickstart");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string pipeline = std::string(POWDERBED_SOURCE_DIR) + "/pipelines/quickstart.yaml";
  const std::string out = (tmp.path() / "run").string();
  const int rc =
      std::system((bin + " run " + pipeline + " --out " + out + " --log-level warn").c_str());
  ASSERT_EQ(WEXITSTATUS(rc), 0);
  const YAML::Node j = YAML::LoadFile(out + "/metrics.json");
  EXPECT_EQ(j["status"].as<std::string>(), "ok");
  const auto m = j["metrics"]["spread"];
  EXPECT_EQ(m["bodies_in"]["value"].as<int>(), 480);
  EXPECT_EQ(m["bodies_in_bed"]["value"].as<int>() + m["bodies_left_domain"]["value"].as<int>(),
            480);
  EXPECT_GT(m["bodies_in_bed"]["value"].as<int>(), 200);
  EXPECT_EQ(m["bodies_lost_behind"]["value"].as<int>(), 0);  // the back wall holds the rear
  // A steady layer where it is analysed (x = 1000-2750 um, past the pile's start-up): every
  // 250 um window of substrate holds powder (solid volume = mass / density, by centre)
  // within half of the range's mean, and the range's mean fills more than a fifth of
  // H x width. The quickstart before issue 21 left a layer of 0.41 H on 0.6 mm of
  // substrate, with windows nearly empty.
#ifdef POWDERBED_HAVE_BED_IO
  {
    MaterialTable mats;
    const BedProduct bed = readBedFile(out + "/spread/bed_final.h5", mats);
    const double H = 120e-6, width = 200e-6, x0 = 1000e-6, win = 250e-6;
    std::vector<double> fill(7, 0.0);
    for (std::size_t i = 0; i < bed.bodies.size(); ++i) {
      const double x = bed.bodies.px[i];
      if (x < x0 || x >= x0 + 7 * win || bed.bodies.pz[i] < 0.0) continue;
      fill[static_cast<std::size_t>((x - x0) / win)] +=
          bed.bodies.mass[i] / mats[bed.bodies.material[i]].density / (win * width * H);
    }
    double mean = 0.0;
    for (double f : fill)
      mean += f / 7.0;
    EXPECT_GT(mean, 0.2);
    for (std::size_t k = 0; k < fill.size(); ++k)
      EXPECT_NEAR(fill[k] / mean, 1.0, 0.5) << "window " << k << " of 250 um from x = 1 mm";
  }
#endif
  EXPECT_GT(m["recoater_force_peak"]["value"].as<double>(), 0.0);
  EXPECT_TRUE(std::filesystem::exists(out + "/spread/bed_final.h5"));
  EXPECT_TRUE(std::filesystem::exists(out + "/spread/timeseries.csv"));
  EXPECT_TRUE(std::filesystem::exists(out + "/pile/shapes.csv"));
  // The analyser: both packing densities agree (voxel error well below 1 %), and every
  // metric the sweep summary gathers is there.
  const auto a = j["metrics"]["analyse"];
  const double phi = a["packing_density"]["value"].as<double>();
  EXPECT_GT(phi, 0.05);
  EXPECT_LT(phi, 0.7);
  EXPECT_NEAR(a["packing_density_voxel"]["value"].as<double>() / phi, 1.0, 0.01);
  for (const char* key : {"surface_roughness_um", "sa_um", "sq_um", "coordination_number",
                          "porosity_mean", "void_count", "porosity_layer_0"})
    EXPECT_TRUE(a[key]) << key;
  // The whole bed's Eq. (19) is the engine's; the node's own is over the analysis box.
  EXPECT_NEAR(a["coordination_number_bed"]["value"].as<double>(),
              m["coordination_number"]["value"].as<double>(), 1e-12);
  EXPECT_GT(a["particles_in_box"]["value"].as<double>(), 0.0);
  for (const char* f :
       {"analyse/height_profile.csv", "analyse/height_map.csv", "analyse/porosity_profile.csv",
        "analyse/voids.csv", "export/bed.vdb", "export/bed_grids.h5", "export/bed_grids.xdmf",
        "export/bed_grids.vti", "export/bed_porosity.vti", "export/bed_particles.vtp",
        "export/bed.liggghts", "export/bed_particles.csv", "render/view_3d.png",
        "render/view_slab.png", "render/chart_recoater_force.png",
        "render/chart_height_profile.png", "report.html"})
    EXPECT_TRUE(std::filesystem::exists(out + "/" + f)) << f;
}

TEST(Quickstart, EveryShippedPipelineValidates) {
  ModuleRegistry reg;
  initialize(reg);
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(POWDERBED_SOURCE_DIR) + "/pipelines")) {
    if (entry.path().extension() != ".yaml") continue;
    const std::string f = entry.path().string();
    const PipelineSpec s = parsePipeline(loadConfigFile(f), f);
    const auto cases = expandSweep(s);
    if (cases.empty()) {
      const auto d = validatePipeline(s, reg);
      EXPECT_TRUE(d.empty()) << f << ": " << (d.empty() ? "" : d[0].str());
    }
    if (s.calibrate) {
      const auto d = validateCalibration(s, reg);
      EXPECT_TRUE(d.empty()) << f << ": " << (d.empty() ? "" : d[0].str());
    }
    for (const auto& c : cases) {
      const auto d = validatePipeline(c.spec, reg);
      EXPECT_TRUE(d.empty()) << f << " " << c.name << ": " << (d.empty() ? "" : d[0].str());
    }
  }
}

TEST(LatticePacking, JitterIsSeededAndNeverMakesOverlaps) {
  for (LatticeType type : {LatticeType::kSimpleCubic, LatticeType::kFaceCentredCubic}) {
    LatticeSpec s;
    s.type = type;
    s.radius = 10e-6;
    s.lattice_constant = 1.3 * touchingLatticeConstant(type, s.radius);
    s.cells = {4, 4, 4};
    s.jitter = 0.99;
    std::mt19937_64 rng1(5), rng2(5);
    BodyStore a, b, perfect;
    buildLattice(s, 0, 1000, a, &rng1);
    buildLattice(s, 0, 1000, b, &rng2);
    buildLattice(s, 0, 1000, perfect);
    EXPECT_EQ(a.px, b.px);
    EXPECT_NE(a.px, perfect.px);
    double closest = 1e9, moved = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      moved = std::max(moved, std::abs(a.px[i] - perfect.px[i]));
      for (std::size_t j = i + 1; j < a.size(); ++j) {
        const double dx = a.px[i] - a.px[j], dy = a.py[i] - a.py[j], dz = a.pz[i] - a.pz[j];
        closest = std::min(closest, std::sqrt(dx * dx + dy * dy + dz * dz));
      }
    }
    EXPECT_GT(closest, 2 * s.radius);
    EXPECT_GT(moved, 0.1 * (1.3 - 1.0) * 2 * s.radius / std::sqrt(3.0));
  }
}

// The jitter limit is the real gap: +-5 um on a 60 um simple cubic lattice of 50 um
// spheres (issue 22), and the closed forms for the nearest neighbours of bcc and fcc.
TEST(LatticePacking, JitterReachesTheGapBetweenNeighbours) {
  const double r = 25e-6, a = 60e-6;
  EXPECT_NEAR(latticeJitterLimit(LatticeType::kSimpleCubic, r, a), 5e-6, 1e-15);
  const double ab = 1.2 * touchingLatticeConstant(LatticeType::kBodyCentredCubic, r);
  EXPECT_NEAR(latticeJitterLimit(LatticeType::kBodyCentredCubic, r, ab),
              (ab * std::sqrt(3.0) / 2 - 2 * r) / (2 * std::sqrt(3.0)), 1e-15);
  const double af = 1.2 * touchingLatticeConstant(LatticeType::kFaceCentredCubic, r);
  EXPECT_NEAR(latticeJitterLimit(LatticeType::kFaceCentredCubic, r, af),
              (af / std::sqrt(2.0) - 2 * r) / (2 * std::sqrt(2.0)), 1e-15);
  EXPECT_EQ(latticeJitterLimit(LatticeType::kSimpleCubic, r, 2 * r), 0.0);  // touching

  LatticeSpec s;
  s.type = LatticeType::kSimpleCubic;
  s.radius = r;
  s.lattice_constant = a;
  s.cells = {7, 7, 7};
  s.jitter = 1.0;
  std::mt19937_64 rng(9);
  BodyStore jittered, perfect;
  buildLattice(s, 0, 1000, jittered, &rng);
  buildLattice(s, 0, 1000, perfect);
  double moved = 0, closest = 1e9;
  for (std::size_t i = 0; i < jittered.size(); ++i) {
    moved = std::max({moved, std::abs(jittered.px[i] - perfect.px[i]),
                      std::abs(jittered.py[i] - perfect.py[i]),
                      std::abs(jittered.pz[i] - perfect.pz[i])});
    for (std::size_t j = i + 1; j < jittered.size(); ++j) {
      const double dx = jittered.px[i] - jittered.px[j], dy = jittered.py[i] - jittered.py[j],
                   dz = jittered.pz[i] - jittered.pz[j];
      closest = std::min(closest, std::sqrt(dx * dx + dy * dy + dz * dz));
    }
  }
  EXPECT_GT(moved, 4.95e-6);  // 1,029 draws of three shifts each reach the +-5 um limit
  EXPECT_LE(moved, 5e-6 + 1e-15);
  EXPECT_GE(closest, 2 * r * (1 - 1e-12));
}

TEST(BedAnalyser, BadBoxParametersNameTheFileLineAndKey) {
  powderbed::testing::TempDir tmp("analyser_bad");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  auto validate = [&](const std::string& params, std::string& err) {
    const std::string file = tmp.write("bad.yaml",
                                       "nodes:\n"
                                       "  lat:\n"
                                       "    module: lattice\n"
                                       "  an:\n"
                                       "    module: bed_analyser\n"
                                       "    inputs:\n"
                                       "      bed: lat.particles\n"
                                       "    params:\n" +
                                           params);
    const std::string errf = (tmp.path() / "err.txt").string();
    const int rc = std::system((bin + " validate " + file + " 2>" + errf + " >/dev/null").c_str());
    err = powderbed::testing::readFile(errf);
    return WEXITSTATUS(rc);
  };
  std::string err;
  EXPECT_EQ(validate("      layer_thickness: 100 um\n      top: 200 um\n", err), 2);
  EXPECT_NE(err.find("bad.yaml:"), std::string::npos) << err;
  EXPECT_NE(err.find("exactly one of layer_thickness and top"), std::string::npos) << err;
  EXPECT_EQ(validate("      top: 200 um\n      x_range: [300 um, 100 um]\n", err), 2);
  EXPECT_NE(err.find("x_range"), std::string::npos) << err;
  EXPECT_EQ(validate("      top: 200 um\n      voxel_size: -1 um\n", err), 2);
  EXPECT_NE(err.find("voxel_size"), std::string::npos) << err;
  EXPECT_EQ(validate("      top: 200 um\n      voxel_size: 2 s\n", err), 2);
  EXPECT_NE(err.find("voxel_size"), std::string::npos) << err;
  EXPECT_EQ(validate("      top: 200 um\n", err), 0) << err;
}

TEST(Report, SweepThroughTheRealBinaryGetsAComparisonPage) {
  // Two lattice radii, analysed and rendered: each case has its report, the sweep folder a
  // page with packing density against the swept radius.
  powderbed::testing::TempDir tmp("sweep_report");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string file = tmp.write("sw.yaml",
                                     "pipeline: {name: sw}\n"
                                     "variables: {r: 20 um}\n"
                                     "nodes:\n"
                                     "  lat:\n"
                                     "    module: lattice\n"
                                     "    params: {lattice: fcc, radius: r, cells_x: 3, "
                                     "cells_y: 3, cells_z: 2}\n"
                                     "  an:\n"
                                     "    module: bed_analyser\n"
                                     "    inputs: {bed: lat.particles}\n"
                                     "    params: {top: 100 um, voids: false}\n"
                                     "  pic:\n"
                                     "    module: render\n"
                                     "    inputs: {bed: lat.particles}\n"
                                     "    params: {views: top, width: 320, height: 200}\n"
                                     "sweep:\n"
                                     "  mode: grid\n"
                                     "  parameters: {r: [20 um, 24 um]}\n");
  const std::string out = (tmp.path() / "run").string();
  const int rc =
      std::system((bin + " run " + file + " --out " + out + " --log-level warn").c_str());
  ASSERT_EQ(WEXITSTATUS(rc), 0);
  EXPECT_TRUE(std::filesystem::exists(out + "/case_000/report.html"));
  EXPECT_TRUE(std::filesystem::exists(out + "/case_001/pic/view_top.png"));
  EXPECT_TRUE(std::filesystem::exists(out + "/report.html"));
  EXPECT_TRUE(std::filesystem::exists(out + "/report/an.packing_density_vs_r.png"));
  const std::string page = powderbed::testing::readFile(out + "/report.html");
  EXPECT_NE(page.find("case_001/report.html"), std::string::npos);
}

TEST(BedAnalyser, NanInTheStateIsOneSentenceNamingTheBody) {
  ModuleRegistry reg;
  initialize(reg);
  powderbed::testing::TempDir tmp("analyser_nan");
  const PipelineSpec spec = powderbed::testing::pipelineFromText(
      "nodes:\n  lat:\n    module: lattice\n  an:\n    module: bed_analyser\n"
      "    inputs: {bed: lat.particles}\n    params: {top: 100 um}\n"
      "  ex:\n    module: export\n    inputs: {bed: lat.particles}\n");
  auto particles = std::make_shared<ParticlesProduct>();
  particles->bodies.addSphere({0, 0, 1e-5}, 1e-5, 0, 1000);
  particles->bodies.addSphere({3e-5, 0, 1e-5}, 1e-5, 0, 1000);
  particles->bodies.pz[1] = std::nan("");
  MaterialTable mats;
  for (const char* node : {"an", "ex"}) {
    try {
      powderbed::testing::runNodeByHand(reg, spec, node, mats, tmp.path(), 1, {{"bed", particles}});
      ADD_FAILURE() << node << ": a NaN position was accepted";
    } catch (const std::exception& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("id 1"), std::string::npos) << node << ": " << what;
    }
  }
}

TEST(Viewer, BadOptionValuesAreOneSentenceAndExitTwo) {
  powderbed::testing::TempDir tmp("viewer_bad");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  auto run = [&](const std::string& args, std::string& err) {
    const std::string errf = (tmp.path() / "err.txt").string();
    const int rc = std::system((bin + " " + args + " 2>" + errf + " >/dev/null").c_str());
    err = powderbed::testing::readFile(errf);
    return WEXITSTATUS(rc);
  };
  std::string err;
  EXPECT_EQ(run("view bed.h5 --close-after soon", err), 2);
  EXPECT_NE(err.find("--close-after takes a number of at least 0, not 'soon'"), std::string::npos)
      << err;
  EXPECT_EQ(run("animate frames --fps 0", err), 2);
  EXPECT_NE(err.find("--fps takes a number of at least 1, not '0'"), std::string::npos) << err;
  EXPECT_EQ(run("view bed.h5 --view sideways", err), 2);
  EXPECT_NE(err.find("unknown view 'sideways'"), std::string::npos) << err;
  EXPECT_EQ(run("view " + (tmp.path() / "missing.h5").string(), err), 2);
  EXPECT_NE(err.find("missing.h5: no such file"), std::string::npos) << err;
}

// One validate names every problem of a file at once: a bad sweep key, an unknown
// parameter, a reversed range in the same node (the module's own check of its values),
// and settle_min > settle_max in another node.
TEST(Validate, ReportsEveryProblemAtOnce) {
  ModuleRegistry reg;
  initialize(reg);
  powderbed::testing::TempDir tmp("validate_all");
  const std::string file = tmp.write("bad.yaml", R"(nodes:
  gen:
    module: powder_generator
    params:
      polymer_count: 100
      bogus_key: 3
      region_x: [1 mm, 0 mm]
      region_y: [0 mm, 1 mm]
  spread:
    module: spread
    inputs: {powder: gen.particles}
    params:
      domain_x: [0 mm, 2 mm]
      settle_min: 20 ms
      settle_max: 5 ms
sweep:
  parameters:
    gen.polymer_count: [10, 20]
    nonode.x: [1, 2]
)");
  std::ostringstream out, err;
  EXPECT_EQ(powderbed::testing::runCliWith(reg, {"validate", file}, out, err), 2);
  const std::string said = err.str();
  for (const char* what :
       {"bad.yaml:19:5: key 'nonode.x': the pipeline has no node 'nonode'",
        "bad.yaml:6:7: node 'gen', key 'bogus_key': unknown parameter",
        "node 'gen', key 'region_x'", "node 'spread', key 'settle_min': settle_min is longer than"})
    EXPECT_NE(said.find(what), std::string::npos) << what << "\n" << said;
  EXPECT_EQ(std::count(said.begin(), said.end(), '\n'), 4) << said;
}

// A size-distribution table with a bad row is refused by validate, naming the table's
// file and line, before anything runs (it was found only at run time, with exit 1).
TEST(Validate, ReadsTheSizeTableItNames) {
  ModuleRegistry reg;
  initialize(reg);
  powderbed::testing::TempDir tmp("validate_sizes");
  tmp.write("sizes.csv", "size [um], cumulative [%]\n20, 0\n40, 50\n60, lots\n");
  const std::string file = tmp.write("p.yaml", R"(nodes:
  gen:
    module: powder_generator
    params:
      polymer_count: 10
      size_distribution: table
      size_file: sizes.csv
      region_x: [0 mm, 1 mm]
      region_y: [0 mm, 1 mm]
)");
  std::ostringstream out, err;
  EXPECT_EQ(powderbed::testing::runCliWith(reg, {"validate", file}, out, err), 2);
  EXPECT_NE(err.str().find("key 'size_file': "), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("sizes.csv:4"), std::string::npos) << err.str();
  tmp.write("sizes.csv", "size [um], cumulative [%]\n20, 0\n40, 50\n60, 100\n");
  EXPECT_EQ(powderbed::testing::runCliWith(reg, {"validate", file}, out, err), 0) << err.str();
}
