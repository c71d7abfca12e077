// `powderbed view` (render any saved bed, off-screen or in a window), `powderbed animate`
// (frames and an MP4 from a run's bed snapshots) and `powderbed report` (rewrite a run's or
// a sweep's report.html). Registered as commands of the powderbed application.
#include "bed_viewer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <stdexcept>

#include "bed_io/bed_io.hpp"
#include "render/animation.hpp"
#include "render/bed_view.hpp"
#include "render/report.hpp"

namespace powderbed {

namespace fs = std::filesystem;

namespace {

// A command's arguments, walked once: options take the next word as their value.
class ArgWalker {
 public:
  explicit ArgWalker(const std::vector<std::string>& args) : args_(args) {}
  bool next() { return ++i_ < args_.size(); }
  const std::string& word() const { return args_[i_]; }
  std::string value() {
    if (i_ + 1 >= args_.size()) throw std::invalid_argument(word() + " needs a value");
    return args_[++i_];
  }
  /// The option's value as a number at least `min`; one sentence naming the option if not.
  double number(double min) {
    const std::string flag = word(), v = value();
    std::size_t used = 0;
    double d = 0.0;
    try {
      d = std::stod(v, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != v.size() || !std::isfinite(d) || d < min) {
      char lim[32];
      std::snprintf(lim, sizeof lim, "%g", min);
      throw std::invalid_argument(flag + " takes a number of at least " + lim + ", not '" + v +
                                  "'");
    }
    return d;
  }

 private:
  const std::vector<std::string>& args_;
  std::size_t i_ = static_cast<std::size_t>(-1);
};

// `view` names one of the views the command can draw (not `porosity`: it needs the
// analyser's grids, which a bed file does not hold).
void checkView(const std::string& view) {
  const auto known = render::viewNames();
  if (std::find(known.begin(), known.end(), view) == known.end() || view == "porosity")
    throw std::invalid_argument("unknown view '" + view +
                                "' (views: 3d, top, side, slab, fibres, vectors, forces)");
}

int viewCommand(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  std::string bed_file, view = "3d", png;
  render::ViewOptions o;
  ArgWalker w(args);
  while (w.next()) {
    const std::string& a = w.word();
    auto value = [&] { return w.value(); };
    if (a == "--help" || a == "-h") {
      out << "usage: powderbed view BED_FILE [--view 3d|top|side|slab|fibres|vectors|forces] "
             "[--png OUT] [--size WxH] [--slab Y0,Y1 (um)] [--color velocity|height|material] "
             "[--close-after S]\n"
             "Renders a saved bed (HDF5, docs/bed-file.md). With --png, or without a display, "
             "it writes the image (default BED_FILE with .png); with a display and no --png it "
             "opens an interactive window (--close-after S closes it after S seconds).\n";
      return 0;
    }
    if (a == "--view")
      view = value();
    else if (a == "--png")
      png = value();
    else if (a == "--color")
      o.color_by = value();
    else if (a == "--close-after")
      o.close_after_s = w.number(0.0);
    else if (a == "--size") {
      const std::string v = value();
      char rest = 0;
      if (std::sscanf(v.c_str(), "%dx%d%c", &o.width, &o.height, &rest) != 2)
        throw std::invalid_argument("--size takes WxH, e.g. 1600x1000");
      // The render module's limits: larger windows end in an X error from the server.
      if (o.width < 64 || o.width > 8192 || o.height < 64 || o.height > 8192)
        throw std::invalid_argument("--size " + v + ": width and height must be 64 to 8192 pixels");
    } else if (a == "--slab") {
      const std::string v = value();
      double y0, y1;
      if (std::sscanf(v.c_str(), "%lf,%lf", &y0, &y1) != 2 || !(y1 > y0))
        throw std::invalid_argument("--slab takes Y0,Y1 in um with Y0 < Y1");
      o.slab_auto = false;
      o.slab_y = {y0 * 1e-6, y1 * 1e-6};
    } else if (!a.empty() && a[0] == '-') {
      throw std::invalid_argument("unknown option " + a);
    } else if (bed_file.empty()) {
      bed_file = a;
    } else {
      throw std::invalid_argument("one bed file at a time ('" + a + "' is extra)");
    }
  }
  if (bed_file.empty()) throw std::invalid_argument("which bed file? (powderbed view BED_FILE)");
  checkView(view);
  if (!fs::exists(bed_file)) throw std::invalid_argument(bed_file + ": no such file");
  MaterialTable mats;
  const BedProduct bed = readBedFile(bed_file, mats);
  o.view = view;
  o.title = fs::path(bed_file).filename().string() + ": " + view + " view";
  const char* display = std::getenv("DISPLAY");
  if (png.empty() && display && *display) {
    const auto r = render::showBedInteractive(bed, o);
    out << "closed the window (" << r.spheres << " spheres)\n";
    return 0;
  }
  if (png.empty()) png = fs::path(bed_file).replace_extension("").string() + "_" + view + ".png";
  const auto r = render::renderBedView(bed, o, png);
  out << "wrote " << png << " (" << r.spheres << " spheres, " << r.fibre_segments
      << " fibre segments" << render::removedNote(r) << ")\n";
  (void)err;
  return 0;
}

int reportCommand(const std::vector<std::string>& args, std::ostream& out, std::ostream&) {
  if (args.size() != 1 || args[0] == "--help")
    throw std::invalid_argument("usage: powderbed report RUN_DIR (rewrites its report.html)");
  const fs::path d = args[0];
  const std::string page = fs::exists(d / "calibration.csv") ? render::writeCalibrationReport(d)
                           : fs::exists(d / "summary.csv")   ? render::writeSweepReport(d)
                                                             : render::writeRunReport(d);
  out << "wrote " << page << "\n";
  return 0;
}

int animateCommand(const std::vector<std::string>& args, std::ostream& out, std::ostream&) {
  std::string dir, view = "slab", out_dir;
  int fps = 10;
  ArgWalker w(args);
  while (w.next()) {
    const std::string& a = w.word();
    auto value = [&] { return w.value(); };
    if (a == "--help" || a == "-h") {
      out << "usage: powderbed animate NODE_DIR [--view slab|3d|top|side|fibres|vectors] "
             "[--fps N] [--out DIR]\n"
             "Renders every bed_*.h5 snapshot in NODE_DIR (a spread or dem node folder run with "
             "snapshots: true) and joins the frames into spreading.mp4 when ffmpeg is "
             "installed.\n";
      return 0;
    }
    if (a == "--view")
      view = value();
    else if (a == "--fps")
      fps = static_cast<int>(w.number(1.0));
    else if (a == "--out")
      out_dir = value();
    else if (!a.empty() && a[0] == '-')
      throw std::invalid_argument("unknown option " + a);
    else
      dir = a;
  }
  if (dir.empty()) throw std::invalid_argument("which folder? (powderbed animate NODE_DIR)");
  checkView(view);
  const auto beds = render::snapshotFiles(dir);
  if (beds.empty()) throw std::invalid_argument(dir + ": no bed_*.h5 snapshots");
  render::ViewOptions o;
  o.view = view;
  o.title = view + " view,";
  const auto a = render::animateBeds(
      beds, o, out_dir.empty() ? fs::path(dir) / "frames" : fs::path(out_dir), "spreading", fps);
  out << a.frames.size() << " frames; " << (a.movie.empty() ? a.note : "wrote " + a.movie) << "\n";
  return 0;
}

}  // namespace

void registerViewerCommands(ModuleRegistry& registry) {
  registry.addCommand("view", {"view BED_FILE [--view V] [--png OUT]\n"
                               "                  render a saved bed (off-screen, or a window)",
                               viewCommand});
  registry.addCommand("animate", {"animate NODE_DIR [--view V]\n"
                                  "                  frames (and an MP4) from bed snapshots",
                                  animateCommand});
  registry.addCommand("report",
                      {"report RUN_DIR  rewrite a run's or a sweep's report.html", reportCommand});
}

}  // namespace powderbed
