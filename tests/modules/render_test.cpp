// The renderer off-screen (under its own Xvfb when there is no display): a known scene's
// PNG has its particles where and in the colour they must be; charts hold their series;
// reports reference only files that exist.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkPointData.h>
#include <vtkUnsignedCharArray.h>

#include "bed_io/bed_io.hpp"
#include "powderbed/builtin_modules.hpp"
#include "powderbed/pipeline.hpp"
#include "render/animation.hpp"
#include "render/bed_view.hpp"
#include "render/charts.hpp"
#include "render/display.hpp"
#include "render/report.hpp"
#include "render/seed_statistics.hpp"
#include "render/sweep_series.hpp"
#include "run_node.hpp"
#include "test_util.hpp"

namespace powderbed::render {
namespace {

namespace fs = std::filesystem;

struct Png {
  int w = 0, h = 0;
  std::vector<unsigned char> rgb;  // row 0 at the bottom (VTK's order)
  std::array<int, 3> at(int x, int y) const {
    const std::size_t i = 3 * (static_cast<std::size_t>(y) * w + x);
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

Png readPng(const std::string& f) {
  vtkNew<vtkPNGReader> r;
  r->SetFileName(f.c_str());
  r->Update();
  Png p;
  int d[3];
  r->GetOutput()->GetDimensions(d);
  p.w = d[0];
  p.h = d[1];
  auto* a = vtkUnsignedCharArray::SafeDownCast(r->GetOutput()->GetPointData()->GetScalars());
  const int nc = a->GetNumberOfComponents();
  for (vtkIdType i = 0; i < a->GetNumberOfTuples(); ++i)
    for (int c = 0; c < 3; ++c)
      p.rgb.push_back(static_cast<unsigned char>(a->GetComponent(i, c < nc ? c : 0)));
  return p;
}

TEST(RenderDisplay, MissingXvfbIsOneClearSentence) {
  EXPECT_EXIT(
      {
        unsetenv("DISPLAY");
        setenv("PATH", "/nonexistent", 1);
        try {
          ensureDisplay();
        } catch (const std::exception& e) {
          std::fprintf(stderr, "%s\n", e.what());
          std::fflush(stderr);
          _exit(3);  // not exit(): a library's exit handler waits on a thread the fork lost
        }
        _exit(0);
      },
      ::testing::ExitedWithCode(3), "Xvfb is not installed \\(Debian package xvfb\\)");
}

// The top view of a width x height image without walls.
ViewOptions topView(int width, int height) {
  ViewOptions o;
  o.view = "top";
  o.width = width;
  o.height = height;
  o.walls = false;
  return o;
}

// Coloured by height, a bed whose lowest sphere reaches below z = 0 (pressed into its
// substrate) gets the scale from that lowest point to its highest sphere centre, not one
// that ends at 0 (which drew every body in the top colour).
TEST(Render, HeightScaleOfABedBelowZeroRunsToItsTop) {
  BedProduct bed;
  bed.bodies.addSphere({-50e-6, 0, 19e-6}, 20e-6, 0, 1000);  // 1 um into the substrate
  bed.bodies.addSphere({50e-6, 0, 120e-6}, 20e-6, 0, 1000);
  const testing::TempDir tmp("render_height");
  ViewOptions o = topView(320, 200);
  o.color_by = "height";
  const auto r = renderBedView(bed, o, (tmp.path() / "top.png").string());
  EXPECT_NEAR(r.color_range[0], -1.0, 1e-9);
  EXPECT_NEAR(r.color_range[1], 120.0, 1e-9);
}

TEST(Render, KnownSceneHasItsParticlesWhereAndInTheColourTheyMustBe) {
  // Two spheres on the x axis seen from above: the slow one (0 m/s, the bottom of the
  // blue-to-red scale) at x = -50 um, the fast one (1 m/s, the top) at x = +50 um.
  BedProduct bed;
  bed.bodies.addSphere({-50e-6, 0, 20e-6}, 20e-6, 0, 1000);
  bed.bodies.addSphere({50e-6, 0, 20e-6}, 20e-6, 0, 1000);
  bed.bodies.vx[1] = 1.0;
  const testing::TempDir tmp("render_known");
  const ViewOptions o = topView(640, 400);
  const std::string png = (tmp.path() / "top.png").string();
  const auto r = renderBedView(bed, o, png);
  EXPECT_EQ(r.spheres, 2u);
  EXPECT_DOUBLE_EQ(r.color_range[1], 1.0);
  ASSERT_GT(r.px_per_um, 0.0);
  const Png img = readPng(png);
  ASSERT_EQ(img.w, 640);
  ASSERT_EQ(img.h, 400);
  // Not blank: a good share of the pixels is not the white background.
  std::size_t coloured = 0;
  for (int y = 0; y < img.h; ++y)
    for (int x = 0; x < img.w; ++x) {
      const auto c = img.at(x, y);
      coloured += c[0] + c[1] + c[2] < 600;
    }
  EXPECT_GT(coloured, 5000u);
  // Each sphere's centre pixel, from the camera's scale: blue for the slow one, red for the
  // fast one (lighting changes brightness, not which channel dominates).
  auto pixelOf = [&](double x_um, double y_um) {
    return std::array<int, 2>{
        static_cast<int>(std::lround(0.5 * o.width + (x_um - r.centre_um[0]) * r.px_per_um)),
        static_cast<int>(std::lround(0.5 * o.height + (y_um - r.centre_um[1]) * r.px_per_um))};
  };
  const auto pa = pixelOf(-50, 0), pb = pixelOf(50, 0);
  const auto ca = img.at(pa[0], pa[1]), cb = img.at(pb[0], pb[1]);
  EXPECT_GT(ca[2], ca[0] + 100) << "slow sphere " << ca[0] << "," << ca[1] << "," << ca[2];
  EXPECT_GT(ca[2], ca[1] + 100);
  EXPECT_GT(cb[0], cb[1] + 100) << "fast sphere " << cb[0] << "," << cb[1] << "," << cb[2];
  EXPECT_GT(cb[0], cb[2] + 100);
  // Between them (30 um from each surface) is background.
  const auto mid = pixelOf(0, 0);
  const auto cm = img.at(mid[0], mid[1]);
  EXPECT_GT(cm[0] + cm[1] + cm[2], 740);
  // A sphere's radius in pixels: its edge 18 um out is coloured, 22 um out is not.
  const auto in = pixelOf(-50, 18), out = pixelOf(-50, 22);
  const auto ci = img.at(in[0], in[1]), co = img.at(out[0], out[1]);
  EXPECT_LT(ci[0] + ci[1] + ci[2], 600);
  EXPECT_GT(co[0] + co[1] + co[2], 740);
  EXPECT_GT(r.scale_bar_um, 0.0);
}

// Bodies taken out of the domain (over the substrate's edge) are in the bed but not
// drawn, and the result says how many particles that is (a fibre once), so that they
// are not simply missing from the picture.
TEST(Render, ParticlesOutOfTheDomainAreNotDrawnAndAreCounted) {
  BedProduct bed;
  auto& b = bed.bodies;
  b.addSphere({-50e-6, 0, 20e-6}, 20e-6, 0, 1000);
  b.addSphere({50e-6, 0, 20e-6}, 20e-6, 0, 1000);
  b.addFibre({{0, 40e-6, 5e-6}, {40e-6, 40e-6, 5e-6}, {80e-6, 40e-6, 5e-6}}, 4e-6, 0,
             {1e-12, 1e-12, 1e-12}, {1e-24, 1e-24, 1e-24});
  const testing::TempDir tmp("render_removed");
  const std::string png = (tmp.path() / "top.png").string();
  ViewResult r = renderBedView(bed, topView(320, 200), png);
  EXPECT_EQ(r.removed, 0u);
  EXPECT_EQ(removedNote(r), "");
  for (std::size_t i = 1; i < b.size(); ++i)  // the second sphere and the fibre's nodes
    b.flags[i] |= kBodyRemoved;
  r = renderBedView(bed, topView(320, 200), png);
  EXPECT_EQ(r.spheres, 1u);
  EXPECT_EQ(r.fibre_segments, 0u);
  EXPECT_EQ(r.removed, 2u);
  EXPECT_EQ(removedNote(r), "; 2 particles out of the domain, not drawn");
}

TEST(Render, EveryViewOfAMixedBedRenders) {
  BedProduct bed;
  auto& b = bed.bodies;
  b.addSphere({0, 0, 20e-6}, 20e-6, 0, 1000);
  b.addSphere({40e-6, 0, 20e-6}, 20e-6, 0, 1000);
  const std::vector<ClumpMember> two{{{-6e-6, 0, 0}, 8e-6}, {{6e-6, 0, 0}, 7e-6}};
  b.addClump({80e-6, 10e-6, 10e-6}, {1, 0, 0, 0}, two, {1e-12, {1e-22, 1e-22, 1e-22}}, 0);
  b.addFibre({{0, 30e-6, 45e-6}, {50e-6, 30e-6, 45e-6}, {100e-6, 30e-6, 45e-6}}, 4e-6, 0,
             {1e-13, 1e-13, 1e-13}, {1e-25, 1e-25, 1e-25});
  b.vx = {0.1, 0.05, 0.02, 0.0, 0.01, 0.02};
  bed.contacts.body_a = {0};
  bed.contacts.body_b = {1};
  bed.contacts.point = {{20e-6, 0, 20e-6}};
  bed.contacts.normal_force = {{-1e-6, 0, 0}};
  bed.contacts.tangential_force = {{0, 0, 0}};
  WallState floor;
  floor.name = "substrate";
  floor.shape = "plane";
  floor.direction = {0, 0, 1};
  bed.walls.push_back(floor);
  WallState roller;
  roller.name = "roller";
  roller.shape = "cylinder";
  roller.position = {150e-6, 0, 10e-3 + 100e-6};
  roller.direction = {0, 1, 0};
  roller.radius = 10e-3;
  bed.walls.push_back(roller);
  const testing::TempDir tmp("render_views");
  for (const auto& v : viewNames()) {
    if (v == "porosity") continue;  // needs the analyser's grids
    ViewOptions o;
    o.view = v;
    o.width = 320;
    o.height = 200;
    const std::string png = (tmp.path() / (v + ".png")).string();
    const auto r = renderBedView(bed, o, png);
    EXPECT_TRUE(fs::exists(png)) << v;
    if (v == "fibres") {
      EXPECT_EQ(r.fibre_segments, 2u);
      EXPECT_EQ(r.spheres, 4u);  // the segments' end caps only: polymer hidden
    }
    if (v == "forces") {
      EXPECT_EQ(r.force_lines, 1u);
    }
    if (v == "vectors") {
      EXPECT_GT(r.arrows, 0u);
    }
  }
  ViewOptions bad;
  bad.view = "sideways";
  EXPECT_THROW(renderBedView(bed, bad, (tmp.path() / "x.png").string()), std::runtime_error);
  bad.view = "porosity";
  EXPECT_THROW(renderBedView(bed, bad, (tmp.path() / "x.png").string()), std::runtime_error);
}

// The spec's w = 0 case: a bed without fibres and a node that asks for the fibres view.
// The empty view is skipped (a metric and a log line), the others are drawn, the run goes on.
TEST(Render, AViewWithNothingToDrawIsSkippedNotAFailure) {
  const testing::TempDir tmp("render_skip");
  BedProduct bed;
  bed.bodies.addSphere({0, 0, 20e-6}, 20e-6, 0, 1000);
  bed.bodies.addSphere({40e-6, 0, 20e-6}, 20e-6, 0, 1000);
  ViewOptions o;
  o.view = "fibres";
  EXPECT_THROW(renderBedView(bed, o, (tmp.path() / "f.png").string()), NothingToDrawError);

  ModuleRegistry reg;
  initialize(reg);
  const std::string file =
      tmp.write("r.yaml",
                "nodes:\n  render:\n    module: render\n    params:\n"
                "      views: fibres, 3d\n      width: 320\n      height: 200\n");
  const PipelineSpec spec = parsePipeline(loadConfigFile(file), file);
  MaterialTable mats;
  const auto in = std::make_shared<BedProduct>(bed);
  const testing::NodeRun run =
      testing::runNodeByHand(reg, spec, "render", mats, tmp.path(), 1, {{"bed", in}});
  EXPECT_EQ(run.metrics.at("views_skipped"), 1.0);
  EXPECT_EQ(run.metrics.at("images"), 1.0);
  EXPECT_TRUE(fs::exists(tmp.path() / "render" / "view_3d.png"));
  EXPECT_FALSE(fs::exists(tmp.path() / "render" / "view_fibres.png"));
}

TEST(Render, AnimationRendersAFramePerSnapshot) {
  const testing::TempDir tmp("render_anim");
  MaterialTable mats;
  mats.find("PA12");
  for (int k = 0; k < 3; ++k) {
    BedProduct bed;
    bed.bodies.addSphere({k * 20e-6, 0, 20e-6}, 20e-6, 0, 1000);
    bed.bodies.addSphere({100e-6, 0, 20e-6}, 20e-6, 0, 1000);
    bed.bodies.vx[0] = 0.1;
    bed.time = k * 1e-3;
    char name[32];
    std::snprintf(name, sizeof name, "bed_%04d.h5", k);
    writeBedFile(bed, mats, (tmp.path() / name).string());
  }
  writeBedFile(BedProduct{}, mats, (tmp.path() / "bed_final.h5").string());  // not a frame
  const auto beds = snapshotFiles(tmp.path());
  ASSERT_EQ(beds.size(), 3u);
  ViewOptions o;
  o.view = "side";
  o.width = 320;
  o.height = 200;
  const auto a = animateBeds(beds, o, tmp.path() / "frames", "movie", 5);
  ASSERT_EQ(a.frames.size(), 3u);
  for (const auto& f : a.frames)
    EXPECT_EQ(readPng(f).w, 320);
  // With ffmpeg a movie, without it a note saying so (both are outcomes users see).
  if (std::system("command -v ffmpeg >/dev/null 2>&1") == 0) {
    EXPECT_TRUE(fs::exists(a.movie)) << a.note;
    EXPECT_GT(fs::file_size(a.movie), 1000u);
  } else {
    EXPECT_TRUE(a.movie.empty());
    EXPECT_NE(a.note.find("ffmpeg"), std::string::npos);
  }
}

TEST(Render, InteractiveWindowOpensOnADisplayAndCloses) {
  // On the renderer's own Xvfb (DISPLAY is set once it runs), as a user's X display.
  ensureDisplay();
  BedProduct bed;
  bed.bodies.addSphere({0, 0, 20e-6}, 20e-6, 0, 1000);
  bed.bodies.addSphere({50e-6, 0, 20e-6}, 20e-6, 0, 1000);
  ViewOptions o;
  o.view = "3d";
  o.width = 320;
  o.height = 200;
  o.close_after_s = 0.3;
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = showBedInteractive(bed, o);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.spheres, 2u);
  EXPECT_LT(s, 20.0);  // it returned: the event loop ended on the timer
}

TEST(Render, ChartHoldsItsSeriesAndWritesThePng) {
  ChartSpec s;
  s.title = "roller force";
  s.x_label = "travel [mm]";
  s.y_label = "force [N]";
  for (int k = 0; k < 3; ++k) {
    Series se;
    se.name = "H = " + std::to_string(100 + 20 * k) + " um";
    for (int i = 0; i < 50; ++i)
      se.x.push_back(0.1 * i), se.y.push_back(std::sin(0.1 * i + k));
    s.series.push_back(se);
  }
  auto chart = makeChart(s);
  EXPECT_EQ(chart->GetNumberOfPlots(), 3);
  const testing::TempDir tmp("render_chart");
  const std::string png = (tmp.path() / "c.png").string();
  writeChartPng(chart, 500, 300, png);
  const Png img = readPng(png);
  EXPECT_EQ(img.w, 500);
  EXPECT_EQ(img.h, 300);
  s.series[0].y.pop_back();
  EXPECT_THROW(makeChart(s), std::invalid_argument);
}

TEST(Report, RunAndSweepPagesReferenceOnlyFilesThatExist) {
  const testing::TempDir tmp("report");
  const fs::path run = tmp.path() / "sweep";
  for (const char* c : {"case_000", "case_001", "case_002"}) {
    fs::create_directories(run / c / "render");
    std::ofstream(run / c / "metrics.json")
        << R"({"pipeline": "t", "status": "ok", "seed": 1, "metrics": {"analyse": )"
        << R"({"packing_density": {"value": 0.5, "unit": "1"}}}, "wall_time_s": {"analyse": 0.1}})";
    std::ofstream(run / c / "config.resolved.yaml") << "nodes: {a: <b>}\n";
    ChartSpec s{"t", "x", "y", {{"a", {0, 1}, {0, 1}}}};
    writeChartPng(makeChart(s), 200, 120, (run / c / "render" / "chart.png").string());
  }
  std::ofstream(run / "summary.csv")
      << "case,status,H,analyse.packing_density [1],analyse.surface_roughness_um [um]\n"
      << "case_000,ok,100 um,0.41,12.5\ncase_001,ok,120 um,0.45,11.0\n"
      << "case_002,ok,150 um,0.48,9.5\n";
  for (const char* c : {"case_000", "case_001", "case_002"})
    writeRunReport(run / c);
  const std::string sweep = writeSweepReport(run);
  auto check = [](const fs::path& page) {
    const std::string text = testing::readFile(page);
    const auto refs = referencedFiles(text);
    EXPECT_FALSE(refs.empty()) << page;
    for (const auto& f : refs)
      EXPECT_TRUE(fs::exists(page.parent_path() / f)) << page << ": " << f;
    return text;
  };
  const std::string one = check(run / "case_000" / "report.html");
  EXPECT_NE(one.find("data:image/png;base64,"), std::string::npos);  // self-contained
  EXPECT_NE(one.find("packing_density"), std::string::npos);
  EXPECT_NE(one.find("&lt;b&gt;"), std::string::npos);  // the config, escaped
  EXPECT_EQ(one.find("<b>}"), std::string::npos);
  const std::string all = check(sweep);
  // Two trend charts (packing density and roughness against H), each embedded.
  EXPECT_TRUE(fs::exists(run / "report" / "analyse.packing_density_vs_H.png"));
  EXPECT_TRUE(fs::exists(run / "report" / "analyse.surface_roughness_um_vs_H.png"));
  EXPECT_NE(all.find("case_002/report.html"), std::string::npos);
  // No case drew a view: no gallery.
  EXPECT_EQ(all.find("<h2>Beds</h2>"), std::string::npos);
  // With views, one bed per setting (Figures 10, 12, 14), the top view where there is one.
  for (const char* c : {"case_000", "case_001", "case_002"}) {
    ChartSpec v{"t", "x", "y", {{"a", {0, 1}, {0, 1}}}};
    writeChartPng(makeChart(v), 120, 80, (run / c / "render" / "view_3d.png").string());
    if (std::string(c) != "case_001")
      writeChartPng(makeChart(v), 120, 80, (run / c / "render" / "view_top.png").string());
  }
  const std::string beds = check(writeSweepReport(run));
  const auto gallery = beds.find("<h2>Beds</h2>");
  ASSERT_NE(gallery, std::string::npos);
  EXPECT_NE(beds.find("<h3>H = 100 um (case_000)</h3>", gallery), std::string::npos);
  EXPECT_NE(beds.find("case_000/render/view_top.png", gallery), std::string::npos);
  EXPECT_NE(beds.find("case_001/render/view_3d.png", gallery), std::string::npos);
  EXPECT_NE(beds.find("case_002/render/view_top.png", gallery), std::string::npos);
}

// A sweep with a seed axis (issue 17: seed-to-seed error bars): the cases that differ only in
// the seed are grouped, and each setting's statistics are the textbook ones of its values
// (here 20, 22, 27: mean 23, sample sd sqrt(13), sem sqrt(13/3)); a failed case is left
// out; a setting with one seed has no sd; the report charts the means with error bars.
TEST(Report, ASettingIsLabelledByItsParametersButTheSeed) {
  const testing::TempDir tmp("report_setting_label");
  std::ofstream(tmp.path() / "summary.csv")
      << "case,status,H,pipeline.seed,v,spread.packing_density [1],wall_time [s],commit\n"
      << "case_000,ok,100 um,1,0.1 m/s,0.4,10,abc\n"
      << "case_001,ok,100 um,2,0.1 m/s,0.5,10,abc\n";
  const SummaryTable t = readSummary((tmp.path() / "summary.csv").string());
  const std::size_t seed = *seedColumn(t);
  const auto groups = groupOverSeeds(t, seed);
  ASSERT_EQ(groups.size(), 1U);
  EXPECT_EQ(settingLabel(t, seed, groups[0]), "H = 100 um, v = 0.1 m/s");
  EXPECT_EQ(settingLabel(t, seed, groups[0], 2), "v = 0.1 m/s");  // H on the chart's x axis
  EXPECT_EQ(settingLabel(t, seed, groups[0], 4), "H = 100 um");
}

TEST(Report, SweepOverSeedsGivesMeansAndSeedToSeedScatter) {
  const testing::TempDir tmp("report_seeds");
  const fs::path run = tmp.path() / "sweep";
  fs::create_directories(run);
  std::ofstream(run / "summary.csv")
      << "case,status,w,pipeline.seed,aor.angle_of_repose_deg [1],aor.pile_radius [m],"
         "wall_time [s],commit\n"
      << "case_000,ok,0 %,1,20,0.0003,10,abc\n"
      << "case_001,ok,0 %,2,22,0.0004,10,abc\n"
      << "case_002,ok,0 %,3,27,0.0005,10,abc\n"
      << "case_003,ok,10 %,1,30,0.0004,10,abc\n"
      << "case_004,failed,10 %,2,,,10,abc\n"
      << "case_005,ok,10 %,3,34,0.0006,10,abc\n"
      << "case_006,ok,20 %,1,40,0.0005,10,abc\n";
  const SummaryTable t = readSummary((run / "summary.csv").string());
  const auto seed = seedColumn(t);
  ASSERT_TRUE(seed.has_value());
  EXPECT_EQ(t.header[*seed], "pipeline.seed");
  const auto groups = groupOverSeeds(t, *seed);
  ASSERT_EQ(groups.size(), 3U);
  EXPECT_EQ(groups[0].setting, std::vector<std::string>{"0 %"});
  EXPECT_EQ(groups[1].rows, (std::vector<std::size_t>{3, 5}));  // the failed case left out
  const SeedStats s0 = seedStats(groupValues(t, groups[0], 4));
  EXPECT_EQ(s0.n, 3U);
  EXPECT_DOUBLE_EQ(s0.mean, 23.0);
  EXPECT_DOUBLE_EQ(s0.sd, std::sqrt(13.0));  // ((-3)^2 + (-1)^2 + 4^2) / 2 = 13
  EXPECT_DOUBLE_EQ(s0.sem, std::sqrt(13.0 / 3.0));
  EXPECT_DOUBLE_EQ(s0.min, 20.0);
  EXPECT_DOUBLE_EQ(s0.max, 27.0);
  const SeedStats s1 = seedStats(groupValues(t, groups[1], 4));
  EXPECT_DOUBLE_EQ(s1.mean, 32.0);
  EXPECT_DOUBLE_EQ(s1.sd, std::sqrt(8.0));
  const SeedStats s2 = seedStats(groupValues(t, groups[2], 4));
  EXPECT_EQ(s2.n, 1U);
  EXPECT_TRUE(std::isnan(s2.sd));

  const std::string page = testing::readFile(writeSweepReport(run));
  const std::string stats = testing::readFile(run / "report" / "seed_statistics.csv");
  EXPECT_EQ(stats.substr(0, stats.find('\n')), "w,metric,unit,n,mean,sd,sem,min,max");
  EXPECT_NE(stats.find("\n0 %,aor.angle_of_repose_deg,1,3,23,3.605551275,2.081665999,20,27\n"),
            std::string::npos)
      << stats;
  EXPECT_NE(stats.find("\n20 %,aor.angle_of_repose_deg,1,1,40,,,40,40\n"), std::string::npos)
      << stats;
  // Only the charted metric (the angle), against w over the seeds; none against the seed.
  EXPECT_TRUE(fs::exists(run / "report" / "aor.angle_of_repose_deg_vs_w_over_seeds.png"));
  EXPECT_FALSE(fs::exists(run / "report" / "aor.angle_of_repose_deg_vs_pipeline.seed.png"));
  EXPECT_FALSE(fs::exists(run / "report" / "aor.angle_of_repose_deg_vs_w.png"));
  EXPECT_NE(page.find("seed_statistics.csv"), std::string::npos);
  EXPECT_NE(page.find("sample standard deviation"), std::string::npos);
}

// The roller force against travel per setting, the seeds averaged (Figures 11(c), 13(c),
// 15(c)): only the spreading rows (phase 1) count; seed 2's series starts 0.5 mm later, so
// the mean is taken on seed 1's points where both have data (1-4 mm), seed 2 interpolated
// there. Seed 1's force is 1 N + travel/mm, seed 2's 3 N + travel/mm: mean 2 N + travel/mm,
// sample sd sqrt(2) N, whatever the interpolation (both are linear in the travel).
TEST(Report, SweepChartsTheRollerForcePerSettingOverTheSeeds) {
  const testing::TempDir tmp("report_series");
  const fs::path run = tmp.path() / "sweep";
  const char* cases[] = {"case_000", "case_001", "case_002", "case_003"};
  for (int k = 0; k < 4; ++k) {
    const int seed = k % 2 + 1, h = k < 2 ? 100 : 150;
    fs::create_directories(run / cases[k] / "spread");
    std::ofstream ts(run / cases[k] / "spread" / "timeseries.csv");
    ts << "# phase: 0 settling the pile, 1 spreading, 2 settling the layer\n"
       << "time [s],phase [1],recoater_travel [m],force [N],coordination_number [1]\n"
       << "0.0,0,0,99,1\n";  // settling: left out
    for (int i = 0; i <= 4; ++i) {
      const double mm = i + (seed == 2 ? 0.5 : 0.0);
      ts << 0.001 * (i + 1) << ",1," << mm * 1e-3 << "," << (seed == 1 ? 1 : 3) + mm + h / 1000.0
         << "," << 4 + 0.1 * mm << "\n";
    }
    ts << "0.01,2,0.0045,77,5\n";  // the layer's settle: left out
  }
  std::ofstream(run / "summary.csv") << "case,status,H,pipeline.seed,analyse.packing_density [1]\n"
                                     << "case_000,ok,100 um,1,0.4\ncase_001,ok,100 um,2,0.42\n"
                                     << "case_002,ok,150 um,1,0.45\ncase_003,ok,150 um,2,0.47\n";
  const auto s1 =
      readCaseSeries(run / "case_000" / "spread" / "timeseries.csv", "recoater_travel", "force", 1);
  ASSERT_TRUE(s1.has_value());
  EXPECT_EQ(s1->x.size(), 5U);
  EXPECT_FALSE(readCaseSeries(run / "case_000" / "spread" / "timeseries.csv", "recoater_travel",
                              "torque", 1));

  const std::string page = testing::readFile(writeSweepReport(run));
  EXPECT_TRUE(fs::exists(run / "report" / "spread.force_vs_travel.png"));
  EXPECT_TRUE(fs::exists(run / "report" / "spread.coordination_number_vs_travel.png"));
  EXPECT_NE(page.find("spread.force_vs_travel.png"), std::string::npos);
  std::ifstream table(run / "report" / "spread.force_vs_travel.csv");
  std::string line;
  std::getline(table, line);
  EXPECT_EQ(line, "H,recoater_travel [m],n,force mean,force sd");
  int rows = 0;
  while (std::getline(table, line)) {
    const auto f = [&] {
      std::vector<std::string> out;
      std::stringstream ss(line);
      for (std::string x; std::getline(ss, x, ',');)
        out.push_back(x);
      return out;
    }();
    ASSERT_EQ(f.size(), 5U) << line;
    const double mm = std::stod(f[1]) * 1e3, h = std::stod(f[0]);
    EXPECT_GE(mm, 1.0 - 1e-9);
    EXPECT_LE(mm, 4.0 + 1e-9);
    EXPECT_EQ(f[2], "2");
    EXPECT_NEAR(std::stod(f[3]), 2.0 + mm + h / 1000.0, 1e-8) << line;
    EXPECT_NEAR(std::stod(f[4]), std::sqrt(2.0), 1e-8) << line;
    ++rows;
  }
  EXPECT_EQ(rows, 8);  // 1, 2, 3, 4 mm for each H
}

// An error bar per point or none: a chart with bars for some of its points is refused.
TEST(Charts, ErrorBarsMustMatchThePoints) {
  ChartSpec s{"t", "x", "y", {{"a", {0, 1, 2}, {0, 1, 2}, false, {0.1, 0.2}}}};
  EXPECT_THROW(makeChart(s), std::invalid_argument);
  s.series[0].err = {0.1, std::nan(""), 0.3};
  EXPECT_NO_THROW(makeChart(s));
}

// Images are embedded as RFC 4648 base64 (its test vectors): at most two '=' of padding,
// whatever the file's size modulo 3 (VTK's end mark made "====", which browsers refuse).
// A truncated metrics.json gets one sentence naming the file (issue 19).
TEST(Report, ATruncatedMetricsFileIsNamed) {
  const testing::TempDir tmp("report_truncated");
  std::ofstream(tmp.path() / "metrics.json") << R"({"pipeline": "t", "status": "ok", "met)";
  try {
    writeRunReport(tmp.path());
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_EQ(
        m.rfind((tmp.path() / "metrics.json").string() + ": cannot be read as the run's metrics (",
                0),
        0u)
        << m;
    EXPECT_NE(m.find("it may be truncated"), std::string::npos) << m;
  }
}

TEST(Report, EmbeddedImagesAreStrictBase64ForEverySizeModuloThree) {
  const testing::TempDir tmp("report_b64");
  const fs::path run = tmp.path() / "run";
  fs::create_directories(run / "render");
  std::ofstream(run / "metrics.json")
      << R"({"pipeline": "t", "status": "ok", "seed": 1, "metrics": {}, "wall_time_s": {}})";
  std::ofstream(run / "config.resolved.yaml") << "nodes: {}\n";
  const std::pair<const char*, const char*> cases[] = {
      {"foo", "Zm9v"}, {"foob", "Zm9vYg=="}, {"fooba", "Zm9vYmE="}, {"foobar", "Zm9vYmFy"}};
  for (const auto& [bytes, _] : cases)
    std::ofstream(run / "render" / (std::string(bytes) + ".png"), std::ios::binary) << bytes;
  std::ofstream(run / "run.log")
      << "[    0.001 s] info  powderbed: version 0.1.0\n"
      << "[    2.500 s] warn  render: view 'fibres' has nothing to draw (no fibres); skipped\n";
  const std::string page = testing::readFile(writeRunReport(run));
  // The run's warnings are on the page, its info lines are not.
  EXPECT_NE(page.find("<h2>Warnings</h2>"), std::string::npos);
  EXPECT_NE(page.find("view 'fibres' has nothing to draw"), std::string::npos) << page;
  EXPECT_EQ(page.find("version 0.1.0"), std::string::npos);
  for (const auto& [bytes, encoded] : cases)
    EXPECT_NE(page.find(std::string("base64,") + encoded + "\""), std::string::npos)
        << bytes << " should be embedded as " << encoded;
  EXPECT_EQ(page.find("==="), std::string::npos);
}

}  // namespace
}  // namespace powderbed::render

// Issue 19: `powderbed view --size 100000x100000` ended in an X error from the server.
TEST(Viewer, AWindowLargerThanTheRendererTakesIsRefusedFirst) {
  powderbed::testing::TempDir tmp("viewsize");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string log = (tmp.path() / "err.txt").string();
  const int rc = std::system((bin + " view nothing.h5 --size 100000x100000 2> " + log).c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  EXPECT_NE(powderbed::testing::readFile(log).find(
                "--size 100000x100000: width and height must be 64 to 8192 pixels"),
            std::string::npos)
      << powderbed::testing::readFile(log);
}
