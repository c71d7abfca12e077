#include "lattice/lattice.hpp"

#include "powderbed/output_file.hpp"
#include "powderbed/param_table.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <vector>

namespace powderbed {

double touchingLatticeConstant(LatticeType t, double r) {
  switch (t) {
    case LatticeType::kSimpleCubic:
      return 2.0 * r;
    case LatticeType::kBodyCentredCubic:
      return 4.0 * r / std::sqrt(3.0);
    case LatticeType::kFaceCentredCubic:
      return 2.0 * std::sqrt(2.0) * r;
  }
  return 0.0;
}

namespace {
std::vector<std::array<double, 3>> basis(LatticeType t) {
  switch (t) {
    case LatticeType::kSimpleCubic:
      return {{0, 0, 0}};
    case LatticeType::kBodyCentredCubic:
      return {{0, 0, 0}, {0.5, 0.5, 0.5}};
    case LatticeType::kFaceCentredCubic:
      return {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  }
  return {};
}
}  // namespace

double latticeSolidFraction(LatticeType t, double r, double a) {
  return static_cast<double>(basis(t).size()) * 4.0 / 3.0 * M_PI * r * r * r / (a * a * a);
}

double latticeJitterLimit(LatticeType t, double r, double a) {
  const auto b = basis(t);
  double limit = std::numeric_limits<double>::infinity();
  // Every vector between two sites within two cells: farther ones allow more.
  for (const auto& p : b)
    for (const auto& q : b)
      for (int i = -2; i <= 2; ++i)
        for (int j = -2; j <= 2; ++j)
          for (int k = -2; k <= 2; ++k) {
            const double v[3] = {(q[0] - p[0] + i) * a, (q[1] - p[1] + j) * a,
                                 (q[2] - p[2] + k) * a};
            const double d = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            if (d < 1e-9 * a) continue;
            const double l1 = (std::abs(v[0]) + std::abs(v[1]) + std::abs(v[2])) / d;
            limit = std::min(limit, (d - 2.0 * r) / (2.0 * l1));
          }
  return std::max(0.0, limit);
}

void buildLattice(const LatticeSpec& s, std::int32_t material, double density, BodyStore& bodies,
                  std::mt19937_64* rng) {
  const double a =
      s.lattice_constant > 0 ? s.lattice_constant : touchingLatticeConstant(s.type, s.radius);
  const auto b = basis(s.type);
  const double amplitude = s.jitter * latticeJitterLimit(s.type, s.radius, a);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto shake = [&]() { return (rng && amplitude > 0) ? amplitude * u(*rng) : 0.0; };
  // Sites are offset by half a spacing so that the first sphere sits on the origin
  // plane instead of crossing it.
  for (long long k = 0; k < s.cells[2]; ++k)
    for (long long j = 0; j < s.cells[1]; ++j)
      for (long long i = 0; i < s.cells[0]; ++i)
        for (const auto& f : b)
          bodies.addSphere({s.origin[0] + (static_cast<double>(i) + f[0]) * a + s.radius + shake(),
                            s.origin[1] + (static_cast<double>(j) + f[1]) * a + s.radius + shake(),
                            s.origin[2] + (static_cast<double>(k) + f[2]) * a + s.radius + shake()},
                           s.radius, material, density);
}

namespace {

class LatticeModule final : public Module {
 public:
  LatticeModule(LatticeSpec spec, std::string material)
      : spec_(spec), material_(std::move(material)) {}

  void run(RunContext& ctx, PortData& io) override {
    auto out = std::make_shared<ParticlesProduct>();
    if (auto base = io.input<ParticlesProduct>("base")) out->bodies = base->bodies;
    const std::int32_t mat = ctx.materials().find(material_);
    if (mat < 0) throw std::runtime_error("unknown material '" + material_ + "'");
    const std::size_t before = out->bodies.size();
    buildLattice(spec_, mat, ctx.materials()[mat].density, out->bodies, &ctx.rng());
    out->bodies.validate();
    const double a = spec_.lattice_constant > 0 ? spec_.lattice_constant
                                                : touchingLatticeConstant(spec_.type, spec_.radius);
    ctx.info("placed " + std::to_string(out->bodies.size() - before) + " spheres (" +
             std::to_string(out->bodies.size()) + " in all), lattice constant " +
             formatQuantity(a, UnitKind::kLength));
    ctx.metric("particle_count", static_cast<double>(out->bodies.size()), "1");
    ctx.metric("lattice_solid_fraction", latticeSolidFraction(spec_.type, spec_.radius, a), "1");
    OutputFile csv(ctx.nodeDir() / "particles.csv");
    csv << "# x y z r in m\nid,x,y,z,r\n";
    csv.precision(17);
    const BodyStore& bs = out->bodies;
    for (std::size_t i = 0; i < bs.size(); ++i)
      csv << bs.id[i] << ',' << bs.px[i] << ',' << bs.py[i] << ',' << bs.pz[i] << ','
          << bs.radius[i] << '\n';
    csv.commit();
    io.setOutput("particles", out);
  }

 private:
  LatticeSpec spec_;
  std::string material_;
};

}  // namespace

void registerLatticeModule(ModuleRegistry& registry) {
  ModuleInfo m;
  m.name = "lattice";
  m.summary = "spheres on a cubic lattice (sc, bcc, fcc), a packing of known solid fraction";
  m.inputs = {{"base", {product::kParticles}, false, "bodies to add the lattice to"}};
  m.outputs = {{"particles", {product::kParticles}, true, "the base bodies plus the lattice"}};
  struct Settings {
    LatticeSpec spec;
    std::string material;
  };
  auto spec = [](auto member) {
    return [member](Settings & s) -> auto& {
      return std::invoke(member, s.spec);
    };
  };
  ParamTable<Settings> t;
  t.add(
      param::choice("lattice", {"sc", "bcc", "fcc"}, "lattice type").def("fcc"),
      spec(&LatticeSpec::type),
      {LatticeType::kSimpleCubic, LatticeType::kBodyCentredCubic, LatticeType::kFaceCentredCubic});
  t.add(param::real("radius", UnitKind::kLength, "sphere radius").def("25 um").positive(),
        spec(&LatticeSpec::radius));
  t.addAuto(param::real("lattice_constant", UnitKind::kLength,
                        "cubic cell edge; auto makes nearest neighbours touch")
                .def("auto")
                .allowAuto()
                .positive(),
            spec(&LatticeSpec::lattice_constant), 0.0);
  t.check([](const Settings& st) {
    const LatticeSpec& s = st.spec;
    if (s.lattice_constant > 0 && s.lattice_constant < touchingLatticeConstant(s.type, s.radius))
      throw ParamError(
          "lattice_constant",
          "lattice constant " + formatQuantity(s.lattice_constant, UnitKind::kLength) +
              " makes the spheres overlap (touching at " +
              formatQuantity(touchingLatticeConstant(s.type, s.radius), UnitKind::kLength) + ")");
  });
  for (int k = 0; k < 3; ++k)
    t.add(param::integer(std::string("cells_") + "xyz"[k],
                         std::string("unit cells along ") + "xyz"[k])
              .def("4")
              .min(1)
              .max(1000),
          [k](Settings& s) -> long long& { return s.spec.cells[static_cast<std::size_t>(k)]; });
  t.add(param::vector3("origin", UnitKind::kLength, "lower corner of the lattice")
            .def("[0 um, 0 um, 0 um]"),
        spec(&LatticeSpec::origin));
  t.add(param::string("material", "material name (a Table 1 preset or one from 'materials')")
            .def("PA12")
            .material(),
        &Settings::material);
  t.add(param::real("jitter", UnitKind::kFraction,
                    "random shift of every sphere along each axis (seeded), as a fraction of "
                    "the largest that cannot make two spheres overlap (simple cubic: half the "
                    "gap between neighbours)")
            .def("0 %")
            .min(0)
            .max(1),
        spec(&LatticeSpec::jitter));
  t.check([](const Settings& s) {
    if (s.spec.cells[0] * s.spec.cells[1] * s.spec.cells[2] > 20'000'000)
      throw ParamError("cells_x", "more than 20 million unit cells");
  });
  m.params = t.specs();
  m.make = [t](const Params& p) -> std::unique_ptr<Module> {
    Settings s = t.read(p);
    return std::make_unique<LatticeModule>(s.spec, std::move(s.material));
  };
  m.facts = [t](const Params& p, const PortFacts& in) {
    ProductFacts out{{facts::kMaxContactRadius, t.read(p).spec.radius}};
    if (const auto base = in.find("base"); base != in.end()) {
      const auto b = base->second.find(facts::kMaxContactRadius);
      if (b == base->second.end()) return PortFacts{{"particles", {}}};
      out[facts::kMaxContactRadius] = std::max(out[facts::kMaxContactRadius], b->second);
    }
    return PortFacts{{"particles", out}};
  };
  registry.add(std::move(m));
}

}  // namespace powderbed
