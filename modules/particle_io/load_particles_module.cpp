// The `load_particles` module: a particle list from elsewhere onto the graph as spheres
// (particle_file.hpp), with a material per type, a shift, a box to keep and a periodic
// wrap.
#include <cmath>
#include <filesystem>
#include <map>

#include "particle_io/load_particles.hpp"
#include "particle_io/particle_file.hpp"

namespace powderbed {
namespace {

struct LoadConfig {
  std::string file;
  ParticleFormat format = ParticleFormat::kAuto;
  double scale = 1.0;
  std::string material = "PA12";
  std::map<int, std::string> type_material;
  std::array<double, 3> shift{};
  bool box = false;
  std::array<double, 3> lo{}, hi{};
  std::array<bool, 3> periodic{};
};

class LoadParticlesModule final : public Module {
 public:
  explicit LoadParticlesModule(LoadConfig c) : c_(std::move(c)) {}

  void run(RunContext& ctx, PortData& io) override {
    const ParticleFile f = readParticleFile(c_.file, c_.format, c_.scale);
    const MaterialTable& mats = ctx.materials();
    auto out = std::make_shared<ParticlesProduct>();
    std::size_t outside = 0;
    for (const auto& row : f.rows) {
      std::array<double, 3> p = row.p;
      for (int k = 0; k < 3; ++k) {
        const auto a = static_cast<std::size_t>(k);
        p[a] += c_.shift[a];
        if (c_.periodic[a]) {
          const double L = c_.hi[a] - c_.lo[a];
          p[a] -= L * std::floor((p[a] - c_.lo[a]) / L);
          if (p[a] >= c_.hi[a]) p[a] -= L;  // round-off at the upper edge
        }
      }
      if (c_.box) {
        bool in = true;
        for (std::size_t a = 0; a < 3; ++a)
          in = in && p[a] >= c_.lo[a] && p[a] < c_.hi[a];
        if (!in) {
          ++outside;
          continue;
        }
      }
      std::string name = row.material;
      if (name.empty()) {
        const auto it = c_.type_material.find(row.type);
        name = it != c_.type_material.end() ? it->second : c_.material;
      }
      const std::int32_t m = mats.find(name);
      if (m < 0)
        throw std::runtime_error(c_.file + ":" + std::to_string(row.line) + ": material '" + name +
                                 "' is not in the run's material table");
      const std::size_t i = out->bodies.addSphere(p, row.r, m, mats[m].density);
      out->bodies.vx[i] = row.v[0], out->bodies.vy[i] = row.v[1], out->bodies.vz[i] = row.v[2];
    }
    ctx.info("read " + std::to_string(f.rows.size()) + " particles (" + formatName(f.format) +
             ") from " + c_.file +
             (c_.box ? ", " + std::to_string(outside) + " outside the box" : ""));
    ctx.metric("particles_read", static_cast<double>(f.rows.size()), "1");
    ctx.metric("body_count", static_cast<double>(out->bodies.size()), "1");
    io.setOutput("particles", out);
  }

 private:
  LoadConfig c_;
};

}  // namespace

void registerLoadParticlesModule(ModuleRegistry& registry) {
  ModuleInfo m;
  m.name = "load_particles";
  m.summary =
      "reads a particle list (CSV with units in its header, LIGGGHTS dump custom, or x y z r "
      "text) as spheres";
  m.outputs = {{"particles", {product::kParticles}, true, "the spheres read"}};
  m.params = {
      param::string("file", "the particle file"),
      param::choice("format", {"auto", "csv", "liggghts", "xyz"},
                    "auto: a LIGGGHTS dump starts with ITEM:, a CSV has commas, else x y z r")
          .def("auto"),
      param::choice("units", {"m", "mm", "um"},
                    "length unit of columns that name none (xyz text, CSV columns without "
                    "brackets, LIGGGHTS dumps)")
          .def("m"),
      param::string("material", "material of every particle without a type mapping")
          .def("PA12")
          .material(),
      param::sectionList("type_materials",
                         {param::integer("type", "atom type (LIGGGHTS) or the CSV's type column"),
                          param::string("material", "its material").material()},
                         "material per type")
          .def("[]"),
      param::vector3("shift", UnitKind::kLength, "added to every position")
          .def("[0 um, 0 um, 0 um]"),
      param::vector3("box_min", UnitKind::kLength, "keep particles whose centre is in the box")
          .optional(),
      param::vector3("box_max", UnitKind::kLength, "upper corner of the box").optional(),
      param::boolean("periodic_x", "wrap x into the box before keeping").def("false"),
      param::boolean("periodic_y", "wrap y into the box").def("false"),
      param::boolean("periodic_z", "wrap z into the box").def("false"),
  };
  m.make = [](const Params& p) -> std::unique_ptr<Module> {
    LoadConfig c;
    c.file = p.string("file");
    if (c.file.empty()) throw ParamError("file", "give the particle file to read");
    if (!std::filesystem::is_regular_file(c.file))
      throw ParamError("file", "no particle file at '" + c.file + "'");
    const std::string& f = p.string("format");
    c.format = f == "csv"        ? ParticleFormat::kCsv
               : f == "liggghts" ? ParticleFormat::kLiggghts
               : f == "xyz"      ? ParticleFormat::kXyz
                                 : ParticleFormat::kAuto;
    const std::string& u = p.string("units");
    c.scale = u == "um" ? 1e-6 : u == "mm" ? 1e-3 : 1.0;
    c.material = p.string("material");
    for (const Params& t : p.sections("type_materials"))
      c.type_material[static_cast<int>(t.integer("type"))] = t.string("material");
    c.shift = p.vector3("shift");
    c.periodic = {p.boolean("periodic_x"), p.boolean("periodic_y"), p.boolean("periodic_z")};
    c.box = p.isSet("box_min") || p.isSet("box_max");
    if (c.box != (p.isSet("box_min") && p.isSet("box_max")))
      throw ParamError(p.isSet("box_min") ? "box_max" : "box_min", "give both box_min and box_max");
    if ((c.periodic[0] || c.periodic[1] || c.periodic[2]) && !c.box)
      throw ParamError("periodic_x", "a periodic wrap needs box_min and box_max");
    if (c.box) {
      c.lo = p.vector3("box_min"), c.hi = p.vector3("box_max");
      for (int k = 0; k < 3; ++k)
        if (!(c.hi[static_cast<std::size_t>(k)] > c.lo[static_cast<std::size_t>(k)]))
          throw ParamError("box_max", std::string("box_max must exceed box_min along ") + "xyz"[k]);
    }
    return std::make_unique<LoadParticlesModule>(std::move(c));
  };
  registry.add(std::move(m));
}

}  // namespace powderbed
