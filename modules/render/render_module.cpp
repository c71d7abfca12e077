// The `render` module (off-screen views and charts of a bed, animations) and the run and
// sweep reports written after every run.
#include "render/render.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>

#include "bed_analyser/bed_grids.hpp"
#include "bed_io/bed_io.hpp"
#include "charts.hpp"
#include "powderbed/param_table.hpp"
#include "render/animation.hpp"
#include "render/bed_view.hpp"
#include "render/report.hpp"
#include "web_view.hpp"

namespace powderbed {

namespace fs = std::filesystem;

namespace {

struct RenderConfig {
  std::vector<std::string> views;  // empty: auto
  render::ViewOptions opt;
  bool charts = true;
  bool web_view = true;
  std::string animation_from;  // node folder (relative to the run) with bed_*.h5
  std::string animation_view = "slab";
  int fps = 10;
};

std::vector<std::string> splitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

const std::vector<double>* column(const TimeSeriesProduct& t, const std::string& name) {
  for (std::size_t i = 0; i < t.names.size(); ++i)
    if (t.names[i] == name) return &t.columns[i];
  return nullptr;
}

class RenderModule final : public Module {
 public:
  explicit RenderModule(RenderConfig c) : c_(std::move(c)) {}

  void run(RunContext& ctx, PortData& io) override {
    const auto bed = io.bedInput("bed");
    // A NaN or a negative radius stops here with the body's id, not deep in a grid.
    bed->bodies.validate();
    std::shared_ptr<const vdb::BedGrids> grids;
    if (const auto g = io.input<VoxelGridProduct>("grids")) grids = g->grids;
    std::vector<std::string> views = c_.views;
    if (views.empty()) {
      views = {"3d", "top", "slab", "vectors"};
      if (bed->bodies.fibreCount() > 0) views.push_back("fibres");
      if (bed->contacts.size() > 0) views.push_back("forces");
      if (grids && grids->porosity) views.push_back("porosity");
    }
    auto images = std::make_shared<ImagesProduct>();
    const auto dir = ctx.nodeDir();
    int skipped = 0;
    for (const auto& v : views) {
      if (ctx.stopRequested()) break;
      render::ViewOptions o = c_.opt;
      o.view = v;
      if (o.title.empty())
        o.title = v + " view, layer " + std::to_string(bed->layer) +
                  ", t = " + std::to_string(bed->time * 1e3).substr(0, 6) + " ms";
      const std::string png = (dir / ("view_" + v + ".png")).string();
      render::ViewResult r;
      try {
        r = render::renderBedView(*bed, o, png, grids.get());
      } catch (const render::NothingToDrawError& e) {
        // The spec's own w = 0 case has no fibres: a view with nothing in it is no failure.
        ctx.warn(std::string(e.what()) + "; skipped");
        ++skipped;
        continue;
      }
      images->files.push_back(png);
      ctx.info("rendered " + png + " (" + std::to_string(r.spheres) + " spheres, " +
               std::to_string(r.fibre_segments) + " fibre segments" + removedNote(r) + ")");
    }
    if (c_.web_view) {
      const std::size_t n = render::writeWebViewPoints(*bed, (dir / "bed_3d.f32").string());
      ctx.info("3-D view for the report: " + std::to_string(n) + " spheres in bed_3d.f32");
    }
    if (c_.charts) {
      if (const auto ts = io.input<TimeSeriesProduct>("timeseries"))
        chartsOf(*ts, dir, *images, ctx);
      if (const auto pr = io.input<TimeSeriesProduct>("profile")) {
        const auto* x = column(*pr, "x");
        const auto* z = column(*pr, "z");
        if (x && z) {
          render::ChartSpec s{
              "height profile along x (Eq. 18)", "x [um]", "z [um]", {{"height", *x, *z}}};
          writeChart(s, dir / "chart_height_profile.png", *images);
        }
      }
    }
    if (!c_.animation_from.empty() && !ctx.stopRequested()) {
      const auto beds = render::snapshotFiles(ctx.runDir() / c_.animation_from);
      if (beds.empty())
        throw std::runtime_error("animation_from: no bed_*.h5 snapshots in " +
                                 (ctx.runDir() / c_.animation_from).string() +
                                 " (set `snapshots: true` on that node)");
      render::ViewOptions o = c_.opt;
      o.view = c_.animation_view;
      o.title = c_.animation_view + " view,";
      Progress progress(ctx.progress(), ctx.nodePath() + " animation", beds.size(), "frames");
      const auto a =
          render::animateBeds(beds, o, dir / "frames", "spreading", c_.fps, [&](std::size_t done) {
            progress.update(done);
            return !ctx.stopRequested();
          });
      ctx.info("animation: " + std::to_string(a.frames.size()) + " frames" +
               (a.movie.empty() ? "; " + a.note : ", " + a.movie));
      if (!a.movie.empty()) images->files.push_back(a.movie);
      ctx.metric("animation_frames", static_cast<double>(a.frames.size()), "1");
    }
    ctx.metric("images", static_cast<double>(images->files.size()), "1");
    ctx.metric("views_skipped", skipped, "1");
    io.setOutput("images", images);
  }

 private:
  void writeChart(const render::ChartSpec& s, const fs::path& png, ImagesProduct& images) {
    auto chart = render::makeChart(s);
    render::writeChartPng(chart, 1000, 620, png.string());
    images.files.push_back(png.string());
  }

  void chartsOf(const TimeSeriesProduct& t, const fs::path& dir, ImagesProduct& images,
                RunContext& ctx) {
    const auto* travel = column(t, "recoater_travel");
    const auto* time = column(t, "time");
    auto scaled = [](const std::vector<double>& v, double f) {
      std::vector<double> o(v);
      for (auto& x : o)
        x *= f;
      return o;
    };
    if (travel) {
      // Against roller travel, as Figures 8(f), 11(c, d), 13(c, d), 15(c, d).
      const auto mm = scaled(*travel, 1e3);
      if (const auto* f = column(t, "force")) {
        // The interval mean of |F| over every step, with the interval's peak beside it.
        render::ChartSpec c{"recoater contact force (per output interval)",
                            "recoater travel [mm]",
                            "force [N]",
                            {{"mean over the interval", mm, *f}}};
        if (const auto* pk = column(t, "force_peak"))
          c.series.push_back({"peak in the interval", mm, *pk});
        writeChart(c, dir / "chart_recoater_force.png", images);
      }
      if (const auto* z = column(t, "coordination_number"))
        writeChart({"coordination number (Eq. 19)",
                    "recoater travel [mm]",
                    "Z [1]",
                    {{"coordination number", mm, *z}}},
                   dir / "chart_coordination_number.png", images);
    }
    if (time)
      if (const auto* ke = column(t, "kinetic_energy"))
        writeChart({"kinetic energy",
                    "time [ms]",
                    "kinetic energy [J]",
                    {{"kinetic energy", scaled(*time, 1e3), *ke}}},
                   dir / "chart_kinetic_energy.png", images);
    if (!travel && time)
      if (const auto* z = column(t, "coordination_number"))
        writeChart({"coordination number (Eq. 19)",
                    "time [ms]",
                    "Z [1]",
                    {{"coordination number", scaled(*time, 1e3), *z}}},
                   dir / "chart_coordination_number.png", images);
    (void)ctx;
  }

  RenderConfig c_;
};

}  // namespace

void registerRenderModule(ModuleRegistry& registry) {
  ModuleInfo m;
  m.name = "render";
  m.summary =
      "off-screen VTK views of a bed (3-D, top, slab, fibres, velocity vectors, force network, "
      "porosity) and charts of its time series, as PNG files (Xvfb when there is no display)";
  m.inputs = {
      {"bed", {product::kBed, product::kParticles}, true, "the bed to draw"},
      {"grids", {product::kVoxelGrid}, false, "bed_analyser.grids: porosity slice and voids"},
      {"timeseries",
       {product::kTimeSeries},
       false,
       "spread/dem time series: recoater force, coordination number, kinetic energy"},
      {"profile", {product::kTimeSeries}, false, "bed_analyser.profile: the height profile"},
  };
  m.outputs = {{"images", {product::kImages}, true, "the PNG files"}};
  using C = RenderConfig;
  auto opt = [](auto member) {
    return [member](C & c) -> auto& {
      return std::invoke(member, c.opt);
    };
  };
  ParamTable<C> t;
  t.addWith(param::string("views",
                          "comma-separated views: 3d, top, side, slab, fibres, vectors, forces, "
                          "porosity; auto: 3d, top, slab, vectors, and fibres / forces / "
                          "porosity when the bed has them")
                .def("auto"),
            [](C& c, const Params& p, const std::string& name) {
              const std::string& text = p.string(name);
              if (text == "auto") return;
              c.views = splitList(text);
              const auto known = render::viewNames();
              for (const auto& v : c.views)
                if (std::find(known.begin(), known.end(), v) == known.end())
                  throw ParamError(name, "unknown view '" + v +
                                             "' (views: 3d, top, side, slab, fibres, vectors, "
                                             "forces, porosity)");
              if (c.views.empty()) throw ParamError(name, "no view named");
            });
  t.add(param::integer("width", "image width in pixels").def("1600").min(64).max(8192),
        opt(&render::ViewOptions::width));
  t.add(param::integer("height", "image height in pixels").def("1000").min(64).max(8192),
        opt(&render::ViewOptions::height));
  t.addWith(param::realList("slab_y", UnitKind::kLength,
                            "[y0, y1] of the x-z slab views; unset: the middle fifth of the bed")
                .optional(),
            [](C& c, const Params& p, const std::string& name) {
              if (!p.isSet(name)) return;
              const auto& v = p.realList(name);
              if (v.size() != 2 || !(v[1] > v[0]))
                throw ParamError(name, "slab_y must be [y0, y1], y0 < y1");
              c.opt.slab_auto = false;
              c.opt.slab_y = {v[0], v[1]};
            });
  t.add(param::choice("color_by", {"velocity", "height", "material"}, "what the colours show")
            .def("velocity"),
        opt(&render::ViewOptions::color_by));
  t.addAuto(param::real("color_max", UnitKind::kVelocity,
                        "top of the velocity colour scale; auto: the fastest body")
                .def("auto")
                .allowAuto()
                .positive(),
            opt(&render::ViewOptions::color_max), 0.0);
  t.add(param::boolean("walls", "draw the recoater, substrate and other walls").def("true"),
        opt(&render::ViewOptions::walls));
  t.add(param::boolean("charts", "charts of the connected time series and profile").def("true"),
        &C::charts);
  t.add(param::boolean("web_view",
                       "an interactive 3-D view of the bed in report.html (WebGL; bed_3d.f32)")
            .def("true"),
        &C::web_view);
  t.addAuto(param::string("animation_from",
                          "a node folder of this run holding bed_*.h5 snapshots (e.g. spread, "
                          "with snapshots: true): frames are rendered, and joined into "
                          "spreading.mp4 when ffmpeg is installed; unset: no animation")
                .optional(),
            &C::animation_from, std::string());
  t.add(param::choice("animation_view", {"3d", "top", "side", "slab", "fibres", "vectors"},
                      "the view of the animation frames")
            .def("slab"),
        &C::animation_view);
  t.add(param::integer("fps", "frames per second of the animation").def("10").min(1).max(120),
        &C::fps);
  t.check([](const C& c) {
    if (c.animation_from.find("..") != std::string::npos ||
        (!c.animation_from.empty() && c.animation_from[0] == '/'))
      throw ParamError("animation_from", "animation_from is a folder inside the run (e.g. spread)");
  });
  m.params = t.specs();
  m.make = [t](const Params& p) -> std::unique_ptr<Module> {
    return std::make_unique<RenderModule>(t.read(p));
  };
  registry.add(std::move(m));

  registry.addRunFinisher("report", [](const fs::path& dir, bool sweep) {
    if (sweep && fs::exists(dir / "calibration.csv"))
      render::writeCalibrationReport(dir);
    else if (sweep)
      render::writeSweepReport(dir);
    else
      render::writeRunReport(dir);
  });
}

}  // namespace powderbed
