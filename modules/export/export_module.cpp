// The `export` module: writes a bed (and the analyser's grids) for ParaView, OpenVDB
// tools and melt-pool codes.
#include <tbb/task_arena.h>

#include <algorithm>
#include <filesystem>

#include "export/export.hpp"
#include "powderbed/param_table.hpp"

namespace powderbed {

namespace {

struct ExportConfig {
  bool vdb = true, hdf5 = true, vti = true, vtp = true, liggghts = true, csv = true, gltf = true;
  double fibre_spacing = 0.5;  // fibre radii
  double list_scale = 1.0;     // 1: m, 1e6: um
  double voxel_um = 1.5;       // when no grids come in
  std::string prefix = "bed";
};

class ExportModule final : public Module {
 public:
  explicit ExportModule(ExportConfig c) : c_(std::move(c)) {}

  // TBB (and OpenVDB's tools on it) would take every core of the machine; the run's
  // --threads, or a sweep case's share of them, is the budget (issue 20).
  void run(RunContext& ctx, PortData& io) override {
    tbb::task_arena arena(std::max(1, ctx.threads()));
    arena.execute([&] { runInArena(ctx, io); });
  }

  void runInArena(RunContext& ctx, PortData& io) {
    const auto bed = io.bedInput("bed");
    // A NaN or a negative radius stops here with the body's id, not deep in a grid.
    bed->bodies.validate();
    vdb::PeriodicFrame frame;
    frame.periodic = bed->periodic;
    frame.lo = bed->domain_min;
    frame.hi = bed->domain_max;
    const auto dir = ctx.nodeDir();
    const std::string base = (dir / c_.prefix).string();
    std::vector<std::string> written;

    const auto spheres = exporter::expandToSpheres(bed->bodies, frame, c_.fibre_spacing);
    if (c_.liggghts) {
      exporter::writeLiggghtsDump(spheres, *bed, c_.list_scale, base + ".liggghts");
      written.push_back(base + ".liggghts");
    }
    if (c_.csv) {
      exporter::writeParticleCsv(spheres, c_.list_scale, base + "_particles.csv");
      written.push_back(base + "_particles.csv");
    }
    if (c_.vtp) {
      exporter::writeParticlesVtp(spheres, base + "_particles.vtp");
      written.push_back(base + "_particles.vtp");
    }
    if (c_.gltf) {
      exporter::writeGltf(spheres, base + ".glb");
      written.push_back(base + ".glb");
    }

    if (c_.vdb || c_.hdf5 || c_.vti) {
      // The analyser's grids, or the bed voxelised here (no porosity: that needs the
      // analysis box) over the bodies' extent.
      std::shared_ptr<const vdb::BedGrids> grids;
      if (const auto g = io.input<VoxelGridProduct>("grids")) grids = g->grids;
      if (!grids) {
        vdb::VoxelOptions vo;
        vo.voxel_um = c_.voxel_um;
        const auto solid = vdb::solidPrimitives(bed->bodies, frame);
        if (solid.empty()) throw std::runtime_error("the bed holds no bodies to voxelise");
        auto g = std::make_shared<vdb::BedGrids>();
        auto vb = vdb::voxelise(solid, vo);
        g->sdf = vb.sdf;
        g->fraction = vb.fraction;
        g->voxel_um = vo.voxel_um;
        g->layer = bed->layer;
        const auto bb = g->fraction->evalActiveVoxelBoundingBox();
        for (int k = 0; k < 3; ++k) {
          g->box.lo[static_cast<std::size_t>(k)] = (bb.min()[k] - 0.5) * vo.voxel_um;
          g->box.hi[static_cast<std::size_t>(k)] = (bb.max()[k] + 0.5) * vo.voxel_um;
        }
        for (auto* p : {g->sdf.get(), g->fraction.get()}) {
          p->insertMeta("units", openvdb::StringMetadata("um"));
          p->insertMeta("layer_index", openvdb::Int32Metadata(bed->layer));
          p->insertMeta("origin_um", openvdb::Vec3DMetadata(openvdb::Vec3d(0.0, 0.0, 0.0)));
        }
        grids = g;
      }
      if (c_.vdb) {
        exporter::writeVdb(*grids, base + ".vdb");
        written.push_back(base + ".vdb");
      }
      if (c_.hdf5 || c_.vti) {
        std::vector<exporter::DenseBlock> fine{exporter::denseBlock(*grids->fraction, grids->box),
                                               exporter::denseBlock(*grids->sdf, grids->box)};
        std::vector<exporter::DenseBlock> all = fine;
        if (grids->porosity) all.push_back(exporter::denseBlock(*grids->porosity, grids->box));
        if (c_.hdf5) {
          exporter::writeHdf5WithXdmf(all, grids->layer, base + "_grids.h5", base + "_grids.xdmf");
          written.push_back(base + "_grids.h5");
          written.push_back(base + "_grids.xdmf");
        }
        if (c_.vti) {
          exporter::writeVti(fine, base + "_grids.vti");
          written.push_back(base + "_grids.vti");
          if (grids->porosity) {
            exporter::writeVti({all.back()}, base + "_porosity.vti");
            written.push_back(base + "_porosity.vti");
          }
        }
      }
    }
    ctx.info("wrote " + std::to_string(written.size()) + " files (" +
             std::to_string(spheres.size()) + " spheres in the particle lists) to " + dir.string());
    ctx.metric("exported_spheres", static_cast<double>(spheres.size()), "1");
  }

 private:
  ExportConfig c_;
};

}  // namespace

void registerExportModule(ModuleRegistry& registry) {
  ModuleInfo m;
  m.name = "export";
  m.summary =
      "writes the bed for downstream codes: OpenVDB (.vdb), HDF5 + XDMF, VTK (.vti, .vtp), a "
      "LIGGGHTS dump and a CSV particle list (docs/bed-export.md)";
  m.inputs = {{"bed", {product::kBed, product::kParticles}, true, "the bed (or particles)"},
              {"grids",
               {product::kVoxelGrid},
               false,
               "bed_analyser.grids (level set, solid fraction, porosity); unconnected: the bed "
               "is voxelised here (no porosity)"}};
  m.outputs = {};
  using C = ExportConfig;
  ParamTable<C> t;
  t.add(param::boolean("vdb", "OpenVDB file <prefix>.vdb (sdf, solid_fraction, porosity)")
            .def("true"),
        &C::vdb);
  t.add(
      param::boolean("hdf5", "<prefix>_grids.h5 with <prefix>_grids.xdmf for ParaView").def("true"),
      &C::hdf5);
  t.add(param::boolean("vti", "VTK image data <prefix>_grids.vti (+ _porosity.vti)").def("true"),
        &C::vti);
  t.add(param::boolean("vtp", "VTK poly data <prefix>_particles.vtp (sphere centres)").def("true"),
        &C::vtp);
  t.add(param::boolean("liggghts", "LIGGGHTS dump <prefix>.liggghts: x y z radius id type")
            .def("true"),
        &C::liggghts);
  t.add(param::boolean("csv", "CSV <prefix>_particles.csv: x,y,z,r").def("true"), &C::csv);
  t.add(param::boolean("gltf",
                       "glTF 2.0 <prefix>.glb: a sphere mesh per particle sphere, metres "
                       "(Blender, web viewers)")
            .def("true"),
        &C::gltf);
  t.add(param::choice("particle_units", {"m", "um"}, "units of the dump and the CSV").def("m"),
        &C::list_scale, {1.0, 1e6});
  t.add(param::real("fibre_sphere_spacing", UnitKind::kDimensionless,
                    "fibres become chains of spheres of their radius this many radii apart (0.5: "
                    "the chain holds 97.9 % of the fibre's volume)")
            .def("0.5")
            .positive()
            .max(2),
        &C::fibre_spacing);
  t.addWith(param::real("voxel_size", UnitKind::kLength, "voxel when no grids are connected")
                .def("1.5 um")
                .positive(),
            [](C& c, const Params& p, const std::string& name) {
              c.voxel_um = p.real(name) * 1e6;  // the grids are in micrometres
            });
  t.add(param::string("prefix", "file name prefix").def("bed"), &C::prefix);
  t.check([](const C& c) {
    if (c.prefix.empty() || c.prefix.find('/') != std::string::npos)
      throw ParamError("prefix", "prefix must be a plain file name (no '/')");
    if (c.voxel_um < 0.1)
      throw ParamError("voxel_size", "voxel_size below 0.1 um is not supported");
  });
  m.params = t.specs();
  m.make = [t](const Params& p) -> std::unique_ptr<Module> {
    return std::make_unique<ExportModule>(t.read(p));
  };
  registry.add(std::move(m));
}

}  // namespace powderbed
