// The `load_particles` module: a particle list from elsewhere onto the graph as spheres
// (particle_file.hpp), with a material per type, a shift, a box to keep and a periodic
// wrap.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <vector>

#include "close_pair.hpp"
#include "load_particles/load_particles.hpp"
#include "particle_io/particle_file.hpp"
#include "powderbed/config_tree.hpp"
#include "powderbed/param_table.hpp"
#include "powderbed/units.hpp"

namespace powderbed {
namespace {

struct TypeMaterial {
  int type = 0;
  std::string material;
};

struct LoadConfig {
  std::string file;
  ParticleFormat format = ParticleFormat::kAuto;
  double scale = 1.0;
  std::string material = "PA12";
  std::vector<TypeMaterial> types;
  std::map<int, std::string> type_material;  // from `types`
  std::array<double, 3> shift{};
  std::optional<std::array<double, 3>> box_min, box_max;
  bool box = false;  // both corners given: lo and hi
  std::array<double, 3> lo{}, hi{};
  std::array<bool, 3> periodic{};
};

class LoadParticlesModule final : public Module {
 public:
  explicit LoadParticlesModule(LoadConfig c) : c_(std::move(c)) {}

  void run(RunContext& ctx, PortData& io) override {
    // What is wrong inside the list (its own file:line) is bad input on `file`: exit 2.
    auto bad = [&](const std::string& what) { return ParamError("file", what); };
    ParticleFile f;
    try {
      f = readParticleFile(c_.file, c_.format, c_.scale);
    } catch (const std::exception& e) {
      throw bad(e.what());
    }
    const MaterialTable& mats = ctx.materials();
    auto out = std::make_shared<ParticlesProduct>();
    std::size_t outside = 0;
    std::vector<int> line;  // of each body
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
        throw bad(c_.file + ":" + std::to_string(row.line) + ": material '" + name +
                  "' is not in the run's material table");
      const std::size_t i = out->bodies.addSphere(p, row.r, m, mats[m].density);
      out->bodies.vx[i] = row.v[0], out->bodies.vy[i] = row.v[1], out->bodies.vz[i] = row.v[2];
      line.push_back(row.line);
    }
    // Centres closer than the smaller radius (after the shift and the wrap, nearest
    // periodic image): the engine would start from an overlap larger than a radius, or
    // from no contact normal at all.
    if (const auto pair = findClosePair(out->bodies, c_.periodic, c_.lo, c_.hi)) {
      const std::size_t a = pair->first, b = pair->second;
      const std::vector<double>& r = out->bodies.radius;
      const double overlap = r[a] + r[b] - pair->distance;
      throw bad(c_.file + ":" + std::to_string(line[b]) + ": this particle's centre is " +
                formatQuantity(pair->distance, UnitKind::kLength, 3) + " from that of line " +
                std::to_string(line[a]) + "'s, less than the smaller radius (" +
                formatQuantity(std::min(r[a], r[b]), UnitKind::kLength, 3) + "): they overlap by " +
                formatQuantity(overlap, UnitKind::kLength, 3) +
                ", more than a radius, which no contact starts from (a duplicated row? "
                "diameters read as radii?)");
    }
    ctx.info("read " + std::to_string(f.rows.size()) + " particles (" + formatName(f.format) +
             ") from " + c_.file +
             (c_.box ? ", " + std::to_string(outside) + " outside the box" : ""));
    // The wrap's box, for the readers that measure the particles (the analyser's periodic
    // images, its analysis box and contacts).
    if (c_.box)
      for (std::size_t a = 0; a < 3; ++a)
        out->periodic[a] = c_.periodic[a], out->domain_min[a] = c_.lo[a],
        out->domain_max[a] = c_.hi[a];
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
  using C = LoadConfig;
  ParamTable<TypeMaterial> type_table;
  type_table.add(param::integer("type", "atom type (LIGGGHTS) or the CSV's type column"),
                 &TypeMaterial::type);
  type_table.add(param::string("material", "its material").material(), &TypeMaterial::material);
  ParamTable<C> t;
  t.addWith(param::string("file",
                          "the particle file; a relative path from the pipeline file's folder, "
                          "else from the working folder"),
            [](C& c, const Params& p, const std::string& name) {
              c.file = p.string(name).empty() ? std::string() : inputPath(p, name).string();
            });
  t.check([](const C& c) {
    if (c.file.empty()) throw ParamError("file", "give the particle file to read");
    if (!std::filesystem::is_regular_file(c.file))
      throw ParamError("file", "no particle file at '" + c.file + "'");
  });
  t.add(param::choice("format", {"auto", "csv", "liggghts", "xyz"},
                      "auto: a LIGGGHTS dump starts with ITEM:, a CSV has commas, else x y z r")
            .def("auto"),
        &C::format,
        {ParticleFormat::kAuto, ParticleFormat::kCsv, ParticleFormat::kLiggghts,
         ParticleFormat::kXyz});
  t.add(param::choice("units", {"m", "mm", "um"},
                      "length unit of columns that name none (xyz text, CSV columns without "
                      "brackets, LIGGGHTS dumps)")
            .def("m"),
        &C::scale, {1.0, 1e-3, 1e-6});
  t.add(param::string("material", "material of every particle without a type mapping")
            .def("PA12")
            .material(),
        &C::material);
  t.addSections(param::sectionList("type_materials", {}, "material per type").def("[]"), &C::types,
                type_table);
  t.derive([](C& c) {
    for (const TypeMaterial& e : c.types)
      c.type_material[e.type] = e.material;
  });
  t.add(param::vector3("shift", UnitKind::kLength, "added to every position")
            .def("[0 um, 0 um, 0 um]"),
        &C::shift);
  t.add(param::vector3("box_min", UnitKind::kLength, "keep particles whose centre is in the box")
            .optional(),
        &C::box_min);
  t.add(param::vector3("box_max", UnitKind::kLength, "upper corner of the box").optional(),
        &C::box_max);
  const char* wrap_doc[3] = {"wrap x into the box before keeping", "wrap y into the box",
                             "wrap z into the box"};
  for (int k = 0; k < 3; ++k)
    t.add(param::boolean(std::string("periodic_") + "xyz"[k], wrap_doc[k]).def("false"),
          [k](C& c) -> bool& { return c.periodic[static_cast<std::size_t>(k)]; });
  t.derive([](C& c) {
    c.box = c.box_min || c.box_max;
    if (c.box != (c.box_min && c.box_max))
      throw ParamError(c.box_min ? "box_max" : "box_min", "give both box_min and box_max");
    if ((c.periodic[0] || c.periodic[1] || c.periodic[2]) && !c.box)
      throw ParamError("periodic_x", "a periodic wrap needs box_min and box_max");
    if (c.box) {
      c.lo = *c.box_min, c.hi = *c.box_max;
      for (int k = 0; k < 3; ++k)
        if (!(c.hi[static_cast<std::size_t>(k)] > c.lo[static_cast<std::size_t>(k)]))
          throw ParamError("box_max", std::string("box_max must exceed box_min along ") + "xyz"[k]);
    }
  });
  m.params = t.specs();
  m.make = [t](const Params& p) -> std::unique_ptr<Module> {
    LoadConfig c = t.read(p);
    return std::make_unique<LoadParticlesModule>(std::move(c));
  };
  registry.add(std::move(m));
}

}  // namespace powderbed
