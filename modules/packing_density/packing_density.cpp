#include "packing_density/packing_density.hpp"

#include "powderbed/param_table.hpp"

#include <cmath>

namespace powderbed {

PackingResult spherePackingDensity(const BodyStore& b, const Box& box, const Periodicity& per) {
  PackingResult r;
  // Image shifts n * period along an axis that bring [c - r, c + r] into the box.
  auto images = [&](int k, double c, double rad, int& n0, int& n1) {
    n0 = n1 = 0;
    if (!per.periodic[k] || !(per.period[k] > 0)) return;
    const double L = per.period[k];
    n0 = static_cast<int>(std::floor((box.lo[k] - (c + rad)) / L));
    n1 = static_cast<int>(std::ceil((box.hi[k] - (c - rad)) / L));
  };
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (b.kind[i] != BodyKind::kSphere)
      throw std::runtime_error(std::string("body id ") + std::to_string(b.id[i]) + " is a " +
                               std::string(bodyKindName(b.kind[i])) +
                               "; packing_density handles spheres only");
    const double c[3] = {b.px[i], b.py[i], b.pz[i]}, rad = b.radius[i];
    int lo[3], hi[3];
    for (int k = 0; k < 3; ++k)
      images(k, c[k], rad, lo[k], hi[k]);
    double v = 0.0;
    for (int ix = lo[0]; ix <= hi[0]; ++ix)
      for (int iy = lo[1]; iy <= hi[1]; ++iy)
        for (int iz = lo[2]; iz <= hi[2]; ++iz)
          v += sphereBoxVolume(
              {c[0] + ix * per.period[0], c[1] + iy * per.period[1], c[2] + iz * per.period[2]},
              rad, box);
    if (v > 0.0) {
      r.solid_volume += v;
      ++r.bodies_touching;
    }
  }
  r.packing_density = r.solid_volume / box.volume();
  return r;
}

namespace {

class PackingDensityModule final : public Module {
 public:
  explicit PackingDensityModule(Box box) : box_(box) {}
  void run(RunContext& ctx, PortData& io) override {
    // A bed from the engine says which axes are periodic and over what period.
    const auto bed = io.bedInput("particles");
    Periodicity per;
    for (int k = 0; k < 3; ++k) {
      per.periodic[k] = bed->periodic[k];
      per.period[k] = bed->domain_max[k] - bed->domain_min[k];
    }
    const PackingResult r = spherePackingDensity(bed->bodies, box_, per);
    char line[160];
    std::snprintf(line, sizeof line, "packing density %.6f (%zu spheres touch the box, %.4g um^3)",
                  r.packing_density, r.bodies_touching, r.solid_volume * 1e18);
    ctx.info(line);
    ctx.metric("packing_density", r.packing_density, "1");
    ctx.metric("solid_volume", r.solid_volume, "m^3");
    ctx.metric("bodies_in_box", static_cast<double>(r.bodies_touching), "1");
    auto m = std::make_shared<MetricsProduct>();
    m->metrics = {{"packing_density", r.packing_density, "1"},
                  {"solid_volume", r.solid_volume, "m^3"}};
    io.setOutput("metrics", m);
  }

 private:
  Box box_;
};

}  // namespace

void registerPackingDensityModule(ModuleRegistry& registry) {
  ModuleInfo m;
  m.name = "packing_density";
  m.summary =
      "Eq. (17): solid volume fraction of spheres in a box, volumes clipped exactly, periodic "
      "images of a bed counted";
  m.inputs = {{"particles", {product::kParticles, product::kBed}, true, "the spheres to measure"}};
  m.outputs = {{"metrics", {product::kMetrics}, true, "packing_density and solid_volume"}};
  ParamTable<Box> t;
  t.add(param::vector3("box_min", UnitKind::kLength, "lower corner of the analysis box"), &Box::lo);
  t.add(param::vector3("box_max", UnitKind::kLength, "upper corner of the analysis box"), &Box::hi);
  t.check([](const Box& b) {
    for (int k = 0; k < 3; ++k)
      if (!(b.hi[k] > b.lo[k]))
        throw ParamError("box_max", "box_max must exceed box_min along every axis");
  });
  m.params = t.specs();
  m.make = [t](const Params& p) -> std::unique_ptr<Module> {
    return std::make_unique<PackingDensityModule>(t.read(p));
  };
  registry.add(std::move(m));
}

}  // namespace powderbed
