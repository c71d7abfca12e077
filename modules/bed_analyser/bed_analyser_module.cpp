// The `bed_analyser` module: a bed on OpenVDB grids and the numbers of Section 3.3.
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "bed_analyser/bed_analyser.hpp"
#include "bed_analyser/bed_analysis.hpp"
#include "bed_analyser/bed_grids.hpp"
#include "bed_analyser/overlap_contacts.hpp"
#include "powderbed/module.hpp"
#include "powderbed/output_file.hpp"
#include "powderbed/param_table.hpp"

namespace powderbed {

namespace {

constexpr double kUm = 1e6;

struct AnalyserConfig {
  vdb::VoxelOptions voxel;
  bool x_auto = true, y_auto = true;
  std::array<double, 2> x{}, y{};  // m
  double z_bottom = 0.0;
  bool use_top = false;
  double top = 0.0, layer_thickness = 0.0;
  bool profile_auto = true;
  std::array<double, 2> profile_y{};
  double ray_spacing = 0.0;  // 0: the voxel size
  double porosity_window = 15e-6;
  double packing_window = 250e-6;  // m: the packing profile along x
  double void_min_diameter = 30e-6;
  double void_voxel = 0.0;  // 0: auto
  double void_min_volume = 0.0;
  bool voids = true;
  bool grid_all = false;
  double contact_gap = 0.0;  // m: particles without a contact list touch within this gap
};

class BedAnalyserModule final : public Module {
 public:
  explicit BedAnalyserModule(AnalyserConfig c) : c_(std::move(c)) {}

  // TBB (and OpenVDB's tools on it) would take every core of the machine; the run's
  // --threads, or a sweep case's share of them, is the budget (issue 20).
  void run(RunContext& ctx, PortData& io) override {
    tbb::task_arena arena(std::max(1, ctx.threads()));
    arena.execute([&] { runInArena(ctx, io); });
  }

  void runInArena(RunContext& ctx, PortData& io) {
    // A bed, or particles (a generator's or a list's: layer 0, periodic where a list was
    // wrapped into a box, no contact list: their contacts are their overlaps).
    const auto bed = io.bedInput("bed");
    const BodyStore& b = bed->bodies;
    // A NaN or a negative radius stops here with the body's id, not deep in a grid.
    bed->bodies.validate();
    vdb::PeriodicFrame frame;
    frame.periodic = bed->periodic;
    frame.lo = bed->domain_min;
    frame.hi = bed->domain_max;
    ContactList overlaps;
    const bool by_overlap = io.holdsParticles("bed");
    if (by_overlap) {
      overlaps = vdb::contactsByOverlap(b, frame, c_.contact_gap);
      ctx.info(
          "particles without a contact list: " + std::to_string(overlaps.size()) +
          " contacts from their overlaps (contact_gap " + std::to_string(c_.contact_gap * kUm) +
          " um" +
          (frame.periodic[0] || frame.periodic[1] || frame.periodic[2] ? ", periodic images" : "") +
          ")");
    }
    const ContactList& contacts = by_overlap ? overlaps : bed->contacts;
    const auto t0 = std::chrono::steady_clock::now();

    // The analysis box: x, y given or from the periodic domain / the bodies; z from the
    // substrate to the layer top.
    std::array<double, 3> blo{1e300, 1e300, 1e300}, bhi{-1e300, -1e300, -1e300};
    for (std::size_t i = 0; i < b.size(); ++i) {
      if (b.flags[i] & kBodyRemoved) continue;
      const double p[3] = {b.px[i], b.py[i], b.pz[i]};
      for (int k = 0; k < 3; ++k) {
        blo[k] = std::min(blo[k], p[k] - b.radius[i]);
        bhi[k] = std::max(bhi[k], p[k] + b.radius[i]);
      }
    }
    if (blo[0] > bhi[0]) throw std::runtime_error("the bed holds no bodies to analyse");
    vdb::BoxUm box;
    auto range = [&](int k, bool is_auto, const std::array<double, 2>& given) {
      if (!is_auto) return given;
      if (bed->periodic[k] && bed->domain_max[k] > bed->domain_min[k])
        return std::array<double, 2>{bed->domain_min[k], bed->domain_max[k]};
      return std::array<double, 2>{blo[k], bhi[k]};
    };
    const auto xr = range(0, c_.x_auto, c_.x), yr = range(1, c_.y_auto, c_.y);
    const double top = c_.use_top ? c_.top : c_.z_bottom + (bed->layer + 1) * c_.layer_thickness;
    if (!(top > c_.z_bottom))
      throw std::runtime_error("the analysis box is empty: its top " + std::to_string(top * kUm) +
                               " um is not above z_bottom");
    box.lo = {xr[0] * kUm, yr[0] * kUm, c_.z_bottom * kUm};
    box.hi = {xr[1] * kUm, yr[1] * kUm, top * kUm};
    char line[320];
    std::snprintf(line, sizeof line,
                  "analysis box x [%.1f, %.1f] y [%.1f, %.1f] z [%.1f, %.1f] um, voxel %.3g um",
                  box.lo[0], box.hi[0], box.lo[1], box.hi[1], box.lo[2], box.hi[2],
                  c_.voxel.voxel_um);
    ctx.info(line);

    auto lap = [last = std::chrono::steady_clock::now()]() mutable {
      const auto now = std::chrono::steady_clock::now();
      const double s = std::chrono::duration<double>(now - last).count();
      last = now;
      return s;
    };
    double t_exact = 0, t_grid = 0, t_rays = 0, t_voids = 0;
    // Eq. (17) from particle volumes.
    const auto particles = vdb::particleSolids(b, ctx.materials(), frame);
    const auto exact = vdb::packingDensityExact(particles, frame, box);
    t_exact = lap();

    // Grids over the box (x-y widened by a margin, everything above its bottom so that no
    // overhang is missed by the rays), or over the whole bed.
    auto solid = vdb::solidPrimitives(b, frame);
    if (!c_.grid_all) {
      const double margin = 4.0 * c_.voxel.voxel_um + 2.0 * c_.porosity_window * kUm;
      solid.erase(std::remove_if(solid.begin(), solid.end(),
                                 [&](const vdb::SolidPrimitive& q) {
                                   for (int k = 0; k < 2; ++k)
                                     if (std::max(q.a[k], q.b[k]) + q.r < box.lo[k] - margin ||
                                         std::min(q.a[k], q.b[k]) - q.r > box.hi[k] + margin)
                                       return true;
                                   return std::max(q.a[2], q.b[2]) + q.r < box.lo[2] - margin;
                                 }),
                  solid.end());
    }
    auto grids = std::make_shared<vdb::BedGrids>();
    {
      vdb::VoxelBed vb = vdb::voxelise(solid, c_.voxel);
      grids->sdf = vb.sdf;
      grids->fraction = vb.fraction;
    }
    grids->voxel_um = c_.voxel.voxel_um;
    grids->layer = bed->layer;
    grids->box = box;
    const int window =
        std::max(1, static_cast<int>(std::lround(c_.porosity_window * kUm / c_.voxel.voxel_um)));
    const auto por = vdb::porosityFields(*grids->fraction, c_.voxel.voxel_um, box, window);
    grids->porosity = por.porosity;
    grids->porosity_voxel_um = por.window_um;
    const auto along = vdb::packingProfileX(por, box, c_.packing_window * kUm);
    t_grid = lap();
    for (auto* g : {grids->sdf.get(), grids->fraction.get(), grids->porosity.get()}) {
      g->insertMeta("units", openvdb::StringMetadata("um"));
      g->insertMeta("layer_index", openvdb::Int32Metadata(bed->layer));
      // World position (um) of the centre of voxel (0, 0, 0): the grid's origin.
      g->insertMeta("origin_um", openvdb::Vec3DMetadata(
                                     g->transform().indexToWorld(openvdb::Vec3d(0.0, 0.0, 0.0))));
      g->insertMeta("bed_time_s", openvdb::DoubleMetadata(bed->time));
      g->insertMeta("analysis_box_min_um",
                    openvdb::Vec3DMetadata(openvdb::Vec3d(box.lo[0], box.lo[1], box.lo[2])));
      g->insertMeta("analysis_box_max_um",
                    openvdb::Vec3DMetadata(openvdb::Vec3d(box.hi[0], box.hi[1], box.hi[2])));
    }

    // Eq. (18): rays onto the level set.
    const double spacing = c_.ray_spacing > 0 ? c_.ray_spacing * kUm : c_.voxel.voxel_um;
    const auto map = vdb::rayCastHeightMap(*grids->sdf, box, spacing, box.lo[2]);
    const double py0 = c_.profile_auto ? box.lo[1] : c_.profile_y[0] * kUm;
    const double py1 = c_.profile_auto ? box.hi[1] : c_.profile_y[1] * kUm;
    const auto profile = vdb::slabProfile(map, py0, py1);
    const double rough = vdb::roughness(profile);
    const auto areal = vdb::arealRoughness(map.z);
    double mean_h = 0.0;
    for (double z : profile)
      mean_h += z / static_cast<double>(profile.size());

    t_rays = lap();
    // Eq. (19) over the particles whose centre is in the analysis box, as every other
    // metric of this node; the whole bed's as its own metric.
    const auto coord = vdb::coordinationNumberInBox(b, contacts, box, bed->periodic,
                                                    bed->domain_min, bed->domain_max);
    const auto coord_bed = vdb::coordinationNumber(b, contacts);

    // Voids, on their own level set with an outer band reaching r_void.
    std::vector<vdb::Void> voids;
    const double r_void = 0.5 * c_.void_min_diameter * kUm;
    if (c_.voids) {
      vdb::VoxelOptions vo;
      vo.voxel_um = c_.void_voxel > 0 ? c_.void_voxel * kUm : 2.0 * c_.voxel.voxel_um;
      vo.exterior_band_um = r_void + vo.voxel_um;
      vo.fraction = false;
      const auto vgrid = vdb::voxelise(solid, vo);
      voids = vdb::findVoids(*vgrid.sdf, vo.voxel_um, box, r_void, c_.void_min_volume * 1e18,
                             box.lo[2]);
    }
    double void_volume = 0.0;
    std::size_t enclosed = 0;
    for (const auto& v : voids)
      void_volume += v.volume_um3, enclosed += !v.touches_top;

    t_voids = lap();
    grids->voids = voids;
    const auto fib = vdb::fibreOrientation(b, frame, box);

    // Files.
    const auto dir = ctx.nodeDir();
    {
      OutputFile f(dir / "height_profile.csv");
      f << "# Eq. (18) profile: highest ray hit over y in [" << py0 << ", " << py1 << "] um\n";
      f << "x [um],z [um]\n";
      for (std::size_t i = 0; i < profile.size(); ++i)
        f << map.x0 + static_cast<double>(i) * map.dx << "," << profile[i] << "\n";
      f.commit();
    }
    {
      OutputFile f(dir / "height_map.csv");
      f << "# z [um] of the top surface; row j at y = " << map.y0 << " + j * " << map.dy
        << " um, column i at x = " << map.x0 << " + i * " << map.dx << " um\n";
      f.precision(7);
      for (int j = 0; j < map.ny; ++j)
        for (int i = 0; i < map.nx; ++i)
          f << map.at(i, j) << (i + 1 < map.nx ? "," : "\n");
      f.commit();
    }
    {
      OutputFile f(dir / "porosity_profile.csv");
      f << "z [um],porosity [1]\n";
      for (std::size_t k = 0; k < por.z_um.size(); ++k)
        f << por.z_um[k] << "," << por.porosity_z[k] << "\n";
      f.commit();
    }
    {
      OutputFile f(dir / "packing_profile.csv");
      f << "# Eq. (17) in windows along x over the box's y-z section, from the voxel solid "
           "fraction\n";
      f << "x_from [um],x_to [um],packing_density [1]\n";
      f.precision(10);
      for (std::size_t k = 0; k < along.packing.size(); ++k)
        f << along.x0_um[k] << "," << along.x1_um[k] << "," << along.packing[k] << "\n";
      f.commit();
    }
    {
      OutputFile f(dir / "voids.csv");
      f << "# empty regions a sphere of diameter " << 2 * r_void << " um can occupy, in the box\n";
      f << "volume [um^3],equivalent_diameter [um],centroid_x [um],centroid_y [um],centroid_z "
           "[um],min_x [um],min_y [um],min_z [um],max_x [um],max_y [um],max_z "
           "[um],touches_top,touches_bottom\n";
      for (const auto& v : voids)
        f << v.volume_um3 << "," << std::cbrt(6.0 * v.volume_um3 / M_PI) << "," << v.centroid[0]
          << "," << v.centroid[1] << "," << v.centroid[2] << "," << v.lo[0] << "," << v.lo[1] << ","
          << v.lo[2] << "," << v.hi[0] << "," << v.hi[1] << "," << v.hi[2] << "," << v.touches_top
          << "," << v.touches_bottom << "\n";
      f.commit();
    }
    if (fib.fibres > 0) {
      OutputFile f(dir / "fibre_angles.csv");
      f << "# tip-to-tip angle of each fibre to the spreading direction x, 10-degree bins\n";
      f << "angle_from [deg],angle_to [deg],fibres,fraction\n";
      for (int k = 0; k < 9; ++k) {
        std::size_t n = 0;
        for (double a : fib.angle_to_x_deg)
          n += a >= 10.0 * k && (a < 10.0 * (k + 1) || (k == 8 && a <= 90.0));
        f << 10 * k << "," << 10 * (k + 1) << "," << n << ","
          << static_cast<double>(n) / static_cast<double>(fib.angle_to_x_deg.size()) << "\n";
      }
      f.commit();
    }

    // Metrics.
    ctx.metric("packing_density", exact.packing_density, "1");
    ctx.metric("packing_density_voxel", por.packing_density, "1");
    // Along x (packing_profile.csv): the thinnest and the densest window, and their spread.
    ctx.metric("packing_density_window_min", along.min, "1");
    ctx.metric("packing_density_window_max", along.max, "1");
    ctx.metric("packing_density_window_cv", along.cv, "1");
    if (along.thin >= 0) {
      const auto k = static_cast<std::size_t>(along.thin);
      std::snprintf(line, sizeof line,
                    "the packing density along x falls to %.3f at x = %.0f-%.0f um, under half "
                    "the median window's %.3f: the bed thins out or breaks inside the analysis "
                    "box (packing_profile.csv); a fixed dose may have run out before its end",
                    along.min, along.x0_um[k], along.x1_um[k], along.median);
      ctx.warn(line);
    }
    ctx.metric("surface_roughness_um", rough, "um");
    ctx.metric("mean_height_um", mean_h - box.lo[2], "um");
    ctx.metric("sa_um", areal[0], "um");
    ctx.metric("sq_um", areal[1], "um");
    ctx.metric("coordination_number", coord.coordination_number, "1");
    ctx.metric("coordination_number_bed", coord_bed.coordination_number, "1");
    ctx.metric("particles_in_box", static_cast<double>(coord.particles), "1");
    ctx.metric("porosity_mean", 1.0 - por.packing_density, "1");
    const int layers = c_.use_top ? 1 : bed->layer + 1;
    for (int L = 0; L < layers && !c_.use_top; ++L) {
      const double z0 = c_.z_bottom * kUm + L * c_.layer_thickness * kUm;
      const double z1 = z0 + c_.layer_thickness * kUm;
      double s = 0, n = 0;
      for (std::size_t k = 0; k < por.z_um.size(); ++k)
        if (por.z_um[k] >= z0 && por.z_um[k] < z1) s += por.porosity_z[k], n += 1;
      if (n > 0) ctx.metric("porosity_layer_" + std::to_string(L), s / n, "1");
    }
    ctx.metric("void_count", static_cast<double>(voids.size()), "1");
    ctx.metric("void_count_enclosed", static_cast<double>(enclosed), "1");
    ctx.metric("void_volume_fraction", void_volume / box.volume(), "1");
    ctx.metric("particles_analysed", static_cast<double>(particles.size()), "1");
    if (fib.fibres > 0) {
      double m = 0;
      for (double a : fib.angle_to_x_deg)
        m += a / static_cast<double>(fib.angle_to_x_deg.size());
      ctx.metric("fibre_count", static_cast<double>(fib.fibres), "1");
      ctx.metric("fibre_angle_to_x_mean_deg", m, "deg");
      ctx.metric("fibre_orientation_xx", fib.tensor[0], "1");
      ctx.metric("fibre_orientation_yy", fib.tensor[4], "1");
      ctx.metric("fibre_orientation_zz", fib.tensor[8], "1");
      ctx.metric("fibre_orientation_xy", fib.tensor[1], "1");
      ctx.metric("fibre_orientation_xz", fib.tensor[2], "1");
      ctx.metric("fibre_orientation_yz", fib.tensor[5], "1");
    }
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::snprintf(line, sizeof line,
                  "packing density %.4f (particle volumes) / %.4f (voxels); roughness %.2f um, "
                  "Sa %.2f um, Sq %.2f um; Z = %.3f; %zu voids; %.1f s",
                  exact.packing_density, por.packing_density, rough, areal[0], areal[1],
                  coord.coordination_number, voids.size(), secs);
    ctx.info(line);
    std::snprintf(line, sizeof line,
                  "times: particle volumes %.1f s, grids %.1f s (%.3g M active level-set voxels), "
                  "rays %.1f s, voids %.1f s",
                  t_exact, t_grid, static_cast<double>(grids->sdf->activeVoxelCount()) * 1e-6,
                  t_rays, t_voids);
    ctx.info(line);

    auto metrics = std::make_shared<MetricsProduct>();
    metrics->metrics = {{"packing_density", exact.packing_density, "1"},
                        {"packing_density_voxel", por.packing_density, "1"},
                        {"surface_roughness_um", rough, "um"},
                        {"sa_um", areal[0], "um"},
                        {"sq_um", areal[1], "um"},
                        {"coordination_number", coord.coordination_number, "1"},
                        {"porosity_mean", 1.0 - por.packing_density, "1"},
                        {"void_count", static_cast<double>(voids.size()), "1"}};
    io.setOutput("metrics", metrics);
    auto vg = std::make_shared<VoxelGridProduct>();
    vg->voxel_size = c_.voxel.voxel_um * 1e-6;
    vg->origin = {box.lo[0] * 1e-6, box.lo[1] * 1e-6, box.lo[2] * 1e-6};
    vg->grids = grids;
    io.setOutput("grids", vg);
    auto prof = std::make_shared<TimeSeriesProduct>();
    prof->names = {"x", "z"};
    prof->units = {"um", "um"};
    prof->columns.assign(2, {});
    for (std::size_t i = 0; i < profile.size(); ++i) {
      prof->columns[0].push_back(map.x0 + static_cast<double>(i) * map.dx);
      prof->columns[1].push_back(profile[i]);
    }
    io.setOutput("profile", prof);
  }

 private:
  AnalyserConfig c_;
};

// An optional [lo, hi] range: `set` false when it is left unset.
auto rangeKey(bool AnalyserConfig::*is_auto, std::array<double, 2> AnalyserConfig::*range) {
  return [is_auto, range](AnalyserConfig& c, const Params& p, const std::string& key) {
    c.*is_auto = !p.isSet(key);
    if (c.*is_auto) return;
    const auto& v = p.realList(key);
    if (v.size() != 2 || !(v[1] > v[0]))
      throw ParamError(key, key + " must be [lo, hi] with lo < hi");
    c.*range = {v[0], v[1]};
  };
}

}  // namespace

void registerBedAnalyserModule(ModuleRegistry& registry) {
  ModuleInfo m;
  m.name = "bed_analyser";
  m.summary =
      "the bed on OpenVDB grids: packing density (Eq. 17), ray-traced height profile and "
      "roughness (Eq. 18), coordination number (Eq. 19), porosity, voids, fibre orientation";
  m.inputs = {{"bed",
               {product::kBed, product::kParticles},
               true,
               "the bed to measure (or particles: their overlaps are their contacts)"}};
  m.outputs = {
      {"metrics", {product::kMetrics}, true, "the bed-quality numbers"},
      {"grids",
       {product::kVoxelGrid},
       true,
       "level set, solid fraction and porosity grids (for `export`)"},
      {"profile", {product::kTimeSeries}, true, "the Eq. (18) height profile: x [um], z [um]"}};
  using C = AnalyserConfig;
  ParamTable<C> t;
  t.addWith(param::real("voxel_size", UnitKind::kLength, "voxel edge of the solid grids")
                .def("1.5 um")
                .positive(),
            [](C& c, const Params& p, const std::string& name) {
              c.voxel.voxel_um = p.real(name) * kUm;  // the grids are in micrometres
            });
  t.add(param::integer("supersample", "voxels cut by the surface are sampled at n^3 points")
            .def("4")
            .min(1)
            .max(16),
        [](C& c) -> int& { return c.voxel.supersample; });
  t.addWith(param::realList("x_range", UnitKind::kLength,
                            "[x0, x1] of the analysis box; unset: the extent of the bodies")
                .optional(),
            rangeKey(&C::x_auto, &C::x));
  t.addWith(param::realList("y_range", UnitKind::kLength,
                            "[y0, y1]; unset: the periodic width, or the extent of the bodies")
                .optional(),
            rangeKey(&C::y_auto, &C::y));
  t.add(param::real("z_bottom", UnitKind::kLength, "bottom of the box (the substrate top)")
            .def("0 um"),
        &C::z_bottom);
  t.addAuto(param::real("layer_thickness", UnitKind::kLength,
                        "H: the box top is z_bottom + (layer + 1) H, layer from the bed")
                .optional()
                .positive(),
            &C::layer_thickness, 0.0);
  t.addWith(
      param::real("top", UnitKind::kLength, "the box top, instead of layer_thickness").optional(),
      [](C& c, const Params& p, const std::string& name) {
        c.use_top = p.isSet(name);
        const bool has_h = c.layer_thickness > 0;
        if (has_h == c.use_top)
          throw ParamError(has_h ? name : "layer_thickness",
                           "give exactly one of layer_thickness and top (the analysis "
                           "box top)");
        if (c.use_top) c.top = p.real(name);
      });
  t.check([](const C& c) {
    if (c.use_top && !(c.top > c.z_bottom)) throw ParamError("top", "top must be above z_bottom");
  });
  t.addWith(param::realList("profile_y", UnitKind::kLength,
                            "[y0, y1] of the slab whose profile gives Eq. (18); unset: y_range")
                .optional(),
            rangeKey(&C::profile_auto, &C::profile_y));
  t.addAuto(
      param::real("ray_spacing", UnitKind::kLength, "spacing of the rays; auto: the voxel size")
          .def("auto")
          .allowAuto()
          .positive(),
      &C::ray_spacing, 0.0);
  t.add(param::real("contact_gap", UnitKind::kLength,
                    "particles without a contact list (not a bed): surfaces within this gap "
                    "touch (0: overlapping or touching)")
            .def("0 um")
            .nonNegative(),
        &C::contact_gap);
  t.add(param::real("porosity_window", UnitKind::kLength,
                    "edge of the window the local porosity is averaged over (whole voxels)")
            .def("15 um")
            .positive(),
        &C::porosity_window);
  t.add(param::real("packing_window", UnitKind::kLength,
                    "window of the packing density profile along x (packing_profile.csv; the "
                    "box's length cut into equal windows of about this, whole voxels)")
            .def("250 um")
            .positive(),
        &C::packing_window);
  t.add(param::choice("grid_region", {"box", "all"},
                      "voxelise the solid near the analysis box (x-y plus a margin, all heights "
                      "above its bottom), or the whole bed")
            .def("box"),
        &C::grid_all, {false, true});
  t.add(param::boolean("voids", "find voids").def("true"), &C::voids);
  t.add(param::real("void_min_diameter", UnitKind::kLength,
                    "a void is an empty region a sphere of this diameter can occupy")
            .def("30 um")
            .positive(),
        &C::void_min_diameter);
  t.addAuto(param::real("void_voxel_size", UnitKind::kLength,
                        "voxel of the void search; auto: 2 x voxel_size")
                .def("auto")
                .allowAuto()
                .positive(),
            &C::void_voxel, 0.0);
  t.add(
      param::real("void_min_volume", UnitKind::kVolume, "voids smaller than this are not reported")
          .def("0 m^3")
          .nonNegative(),
      &C::void_min_volume);
  t.check([](const C& c) {
    if (c.voxel.voxel_um < 0.1)
      throw ParamError("voxel_size", "voxel_size below 0.1 um is not supported");
  });
  m.params = t.specs();
  m.make = [t](const Params& p) -> std::unique_ptr<Module> {
    return std::make_unique<BedAnalyserModule>(t.read(p));
  };
  registry.add(std::move(m));
}

}  // namespace powderbed
