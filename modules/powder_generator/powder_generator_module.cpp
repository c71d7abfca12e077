#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>

#include "placement.hpp"
#include "powder_generator/powder_generator.hpp"
#include "powderbed/interrupt.hpp"
#include "powderbed/mass_properties.hpp"
#include "powderbed/output_file.hpp"
#include "powderbed/param_table.hpp"
#include "shape_library.hpp"
#include "size_distribution.hpp"

namespace powderbed {

std::filesystem::path dataDir() {
  if (const char* env = std::getenv("POWDERBED_DATA_DIR")) return env;
  return POWDERBED_DATA_DIR;
}

namespace {

using V3 = std::array<double, 3>;

// A shape entry as configured: a template file, a solid to fill, or the shipped library.
struct ShapeEntry {
  std::string name;
  std::filesystem::path file;  // empty for a solid
  std::optional<SuperquadricSpec> solid;
  double min_size = 0.0;
};

struct GeneratorSpec {
  // polymer
  std::string material;
  std::optional<long long> polymer_count;
  std::string distribution;  // table, lognormal, fixed
  std::filesystem::path size_file;
  SizeBasis basis = SizeBasis::kVolume;
  double median = 0, sigma = 0, size_lo = 0, size_hi = 0, fixed_size = 0;
  std::optional<double> table_max;  // table: sizes above it cut off (size_max)
  double table_scale = 1.0;         // table: every size times this (size_scale)
  double table_top = 0;             // table: its largest size, as read when validated
  bool equivalent_size = false;     // a drawn size is the volume-equivalent diameter
  bool default_shapes = true;
  std::vector<ShapeEntry> shapes;
  double small_size_limit = 35e-6;
  long long small_size_shapes = 5;
  double min_member_radius = 0;
  int shape_resolution = 96;
  // fibres
  double weight_fraction = 0;
  std::optional<long long> fibre_count;
  std::string fibre_material;
  double fibre_diameter = 8e-6, fibre_diameter_sd = 0;
  std::string length_distribution;
  double length_min = 80e-6, length_max = 120e-6, length_mean = 100e-6, length_sd = 10e-6;
  int segments = 1;
  // placement
  Region region;
  bool z_auto = true, height_auto = true;
  std::optional<double> powder_volume;
  double solid_fraction = 0.45;
  PlacementOptions placement;
};

// Next to the pipeline file (inputPath), then in powderbed's data folder (the shipped size
// tables and shapes), then from the working folder.
std::filesystem::path resolvePath(const Params& p, const std::string& key) {
  const std::filesystem::path f = p.string(key), near = inputPath(p, key);
  if (near != f) return near;
  if (f.is_relative() && std::filesystem::exists(dataDir() / f)) return dataDir() / f;
  return f;
}

std::array<double, 4> randomQuaternion(std::mt19937_64& rng) {
  // Shoemake (1992): uniform on SO(3).
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double u1 = u(rng), u2 = 2 * M_PI * u(rng), u3 = 2 * M_PI * u(rng);
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  return {b * std::cos(u3), a * std::sin(u2), a * std::cos(u2), b * std::sin(u3)};
}

// One body to make: what it is, and its primitives relative to its reference point.
struct Planned {
  enum Kind { kSphere, kClump, kFibre } kind = kSphere;
  double size = 0;  // polymer: enclosing diameter; fibre: tip-to-tip length
  int shape = -1;
  std::array<double, 4> q{1, 0, 0, 0};
  double fibre_diameter = 0;
  V3 axis{1, 0, 0};
  double volume = 0, mass = 0;
};

// Each template's enclosing diameter over the diameter of the sphere of its volume:
// (pi / 6 / V)^(1/3) at unit enclosing diameter; 1 for a sphere.
std::vector<double> enclosingPerEquivalentDiameter(const std::vector<ShapeTemplate>& shapes) {
  std::vector<double> r;
  r.reserve(shapes.size());
  for (const ShapeTemplate& t : shapes)
    r.push_back(t.isSphere() ? 1.0 : std::cbrt(M_PI / 6 / t.volume));
  return r;
}

// For size_measure: equivalent with the shipped library, over its shapes: the largest
// enclosing diameter and the largest member radius, each over the drawn (volume-
// equivalent) diameter (the sphere's are 1 and 1/2; a clump is drawn wider than the size,
// its members smaller against its enclosing diameter). Loaded once per resolution:
// `validate` asks for it for every case of a sweep.
struct EquivalentReach {
  double across = 0.0, member = 0.0;
};
EquivalentReach libraryReachPerEquivalentDiameter(int resolution) {
  static std::mutex mutex;
  static std::map<int, EquivalentReach> known;
  const std::lock_guard<std::mutex> lock(mutex);
  const auto it = known.find(resolution);
  if (it != known.end()) return it->second;
  const std::vector<ShapeTemplate> shapes =
      loadShapeLibrary(dataDir() / "shapes" / "pa12", resolution);
  const std::vector<double> stretch = enclosingPerEquivalentDiameter(shapes);
  EquivalentReach r;
  for (std::size_t k = 0; k < shapes.size(); ++k) {
    r.across = std::max(r.across, stretch[k]);
    for (const ClumpMember& m : shapes[k].members)
      r.member = std::max(r.member, m.radius * stretch[k]);
  }
  return known[resolution] = r;
}

class PowderGenerator final : public Module {
 public:
  explicit PowderGenerator(GeneratorSpec s) : s_(std::move(s)) {}
  void run(RunContext& ctx, PortData& io) override;

 private:
  GeneratorSpec s_;
};

double heapHeightForVolume(const Region& r, double volume) {
  Region t = r;
  const double w = r.hi[0] - r.lo[0];
  const double peak = std::tan(r.heap_angle) * 0.5 * w;
  t.hi[2] = r.lo[2] + peak;
  if (volume > t.volume() * (1 + 1e-12))
    throw std::runtime_error("a heap of this footprint and angle holds at most " +
                             formatQuantity(t.volume(), UnitKind::kVolume) + ", less than the " +
                             formatQuantity(volume, UnitKind::kVolume) + " asked for");
  double lo = 0, hi = peak;
  for (int i = 0; i < 100; ++i) {
    t.hi[2] = r.lo[2] + 0.5 * (lo + hi);
    (t.volume() < volume ? lo : hi) = 0.5 * (lo + hi);
  }
  return 0.5 * (lo + hi);
}

void PowderGenerator::run(RunContext& ctx, PortData& io) {
  auto out = std::make_shared<ParticlesProduct>();
  const BodyStore* base = io.bodiesInput("base");
  if (base) out->bodies = *base;
  MaterialTable& mats = ctx.materials();
  const std::int32_t pmat = mats.find(s_.material);
  if (pmat < 0) throw std::runtime_error("unknown material '" + s_.material + "'");
  const double rho_p = mats[pmat].density;
  const bool want_fibres = s_.weight_fraction > 0 || (s_.fibre_count && *s_.fibre_count > 0);
  const std::int32_t fmat = mats.find(s_.fibre_material);
  if (want_fibres && fmat < 0)
    throw std::runtime_error("unknown fibre material '" + s_.fibre_material + "'");
  const double rho_f = want_fibres ? mats[fmat].density : 1.0;
  std::mt19937_64& rng = ctx.rng();

  // ---- size distribution and shapes ------------------------------------------------
  std::optional<SizeDistribution> dist;
  if (s_.distribution == "table") {
    dist = SizeDistribution::fromCsv(s_.size_file, s_.basis);
    if (s_.table_scale != 1.0) dist = dist->scaled(s_.table_scale);
    if (s_.table_max) dist = dist->truncatedAbove(*s_.table_max);
  } else if (s_.distribution == "lognormal") {
    dist = SizeDistribution::lognormal(s_.median, s_.sigma, s_.basis, s_.size_lo, s_.size_hi);
  }
  std::vector<ShapeTemplate> shapes;
  std::vector<double> shape_min_size;
  std::vector<std::string> fill_notes;
  if (s_.default_shapes) {
    shapes = loadShapeLibrary(dataDir() / "shapes" / "pa12", s_.shape_resolution);
    for (std::size_t i = 0; i < shapes.size(); ++i)
      shape_min_size.push_back(
          static_cast<long long>(i) < s_.small_size_shapes ? 0.0 : s_.small_size_limit);
  } else {
    for (const auto& e : s_.shapes) {
      if (e.solid) {
        const SphereFillResult f = sphereFill(e.name, *e.solid);
        std::ostringstream note;
        note << "shape '" << e.name << "' filled with " << f.shape.members.size()
             << " spheres: volume error " << std::setprecision(3) << 100 * f.volume_error
             << " %, shape error (symmetric difference) " << 100 * f.shape_error << " %";
        fill_notes.push_back(note.str());
        shapes.push_back(f.shape);
      } else {
        shapes.push_back(loadShapeFile(e.file, s_.shape_resolution));
        if (!e.name.empty()) shapes.back().name = e.name;
      }
      shape_min_size.push_back(e.min_size);
    }
  }
  for (const auto& n : fill_notes)
    ctx.info(n);

  // ---- the amount of powder -----------------------------------------------------------
  Region region = s_.region;
  if (s_.z_auto) {
    // On top of the base bodies under the footprint, else on z = 0.
    double top = 0.0;
    if (base) {
      std::vector<Primitive> prims;
      std::vector<std::int32_t> owner;
      storePrimitives(*base, prims, owner);
      for (const auto& p : prims) {
        const double x = 0.5 * (p.a[0] + p.b[0]), y = 0.5 * (p.a[1] + p.b[1]);
        if (x >= region.lo[0] && x <= region.hi[0] && y >= region.lo[1] && y <= region.hi[1])
          top = std::max(top, std::max(p.a[2], p.b[2]) + p.r);
      }
    }
    region.lo[2] = top;
  }
  const double area = (region.hi[0] - region.lo[0]) * (region.hi[1] - region.lo[1]);
  std::optional<double> solid_target;  // polymer + fibre solid volume to reach
  if (s_.powder_volume) {
    solid_target = s_.solid_fraction * *s_.powder_volume;
  } else if (!s_.height_auto) {
    region.hi[2] = region.lo[2] + (s_.region.hi[2] - s_.region.lo[2]);
    solid_target = s_.solid_fraction * region.volume();
  }
  const double w = s_.weight_fraction;
  // Solid volume per kg of polymer, counting the fibres that go with it.
  const double vol_per_polymer_kg = 1.0 / rho_p + (w > 0 ? w / ((1 - w) * rho_f) : 0.0);

  // ---- fibres ----------------------------------------------------------------------------
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  auto sampleLength = [&]() {
    if (s_.length_distribution == "fixed") return s_.length_mean;
    if (s_.length_distribution == "uniform")
      return s_.length_min + uni(rng) * (s_.length_max - s_.length_min);
    for (int i = 0; i < 10000; ++i) {
      const double l = s_.length_mean + s_.length_sd * gauss(rng);
      if (l >= s_.length_min && l <= s_.length_max) return l;
    }
    throw std::runtime_error("fibre length distribution has almost no mass inside [min, max]");
  };
  auto makeFibre = [&]() {
    Planned f;
    f.kind = Planned::kFibre;
    f.size = sampleLength();
    f.fibre_diameter = s_.fibre_diameter;
    if (s_.fibre_diameter_sd > 0)
      for (int i = 0; i < 1000; ++i) {
        f.fibre_diameter = s_.fibre_diameter + s_.fibre_diameter_sd * gauss(rng);
        if (f.fibre_diameter > 0.2 * s_.fibre_diameter) break;
      }
    if (f.size <= f.fibre_diameter)
      throw std::runtime_error("a fibre " + formatQuantity(f.size, UnitKind::kLength) +
                               " long is not longer than its diameter " +
                               formatQuantity(f.fibre_diameter, UnitKind::kLength));
    // Uniform direction on the sphere.
    const double z = 2 * uni(rng) - 1, phi = 2 * M_PI * uni(rng), r = std::sqrt(1 - z * z);
    f.axis = {r * std::cos(phi), r * std::sin(phi), z};
    const double rf = 0.5 * f.fibre_diameter, l = f.size - f.fibre_diameter;
    f.volume = M_PI * rf * rf * l + 4.0 / 3.0 * M_PI * rf * rf * rf;
    f.mass = rho_f * f.volume;
    return f;
  };
  double fibre_mass = 0, fibre_volume = 0;
  long long fibres = 0;
  std::vector<Planned> plan;
  // Millions of particles take seconds to sample: Ctrl-C is heard here too.
  auto checkStop = [&]() {
    if ((plan.size() & 0xFFFF) == 0 && stopRequested())
      throw Interrupted{"while sampling particle sizes and shapes"};
  };
  if (s_.fibre_count) {
    for (long long i = 0; i < *s_.fibre_count; ++i) {
      checkStop();
      Planned f = makeFibre();
      fibre_mass += f.mass, fibre_volume += f.volume, ++fibres;
      plan.push_back(f);
    }
  }

  // ---- polymer particles ---------------------------------------------------------------
  // A drawn size d is the enclosing diameter, or (size_measure: equivalent) the diameter of
  // the sphere of the particle's volume: template k is then drawn d * stretch[k] across.
  const std::vector<double> stretch = s_.equivalent_size ? enclosingPerEquivalentDiameter(shapes)
                                                         : std::vector<double>(shapes.size(), 1.0);
  std::vector<double> sizes;  // as drawn, in the distribution's measure
  std::vector<long long> shape_count(shapes.size(), 0), fallback_count(1, 0);
  std::map<std::vector<int>, long long> rotation;  // round robin per allowed set
  double polymer_mass = 0, polymer_volume = 0;
  auto addPolymer = [&]() {
    checkStop();
    const double d = dist ? dist->sample(rng) : s_.fixed_size;
    std::vector<int> allowed;
    for (int k = 0; k < static_cast<int>(shapes.size()); ++k) {
      const double dk = d * stretch[k];
      if (dk >= shape_min_size[k] &&
          (shapes[k].isSphere() || shapes[k].min_member_radius * dk >= s_.min_member_radius))
        allowed.push_back(k);
    }
    Planned b;
    b.size = d;
    if (allowed.empty()) {
      // No template is allowed at this size: fall back to a sphere, counted.
      b.kind = Planned::kSphere;
      b.volume = M_PI / 6 * d * d * d;
      ++fallback_count[0];
    } else {
      const int k = allowed[static_cast<std::size_t>(rotation[allowed]++ %
                                                     static_cast<long long>(allowed.size()))];
      b.shape = k;
      b.size = d * stretch[k];
      ++shape_count[k];
      b.kind = shapes[k].isSphere() ? Planned::kSphere : Planned::kClump;
      b.volume = b.kind == Planned::kSphere ? M_PI / 6 * b.size * b.size * b.size
                                            : shapes[k].volume * b.size * b.size * b.size;
      b.q = randomQuaternion(rng);
    }
    b.mass = rho_p * b.volume;
    polymer_mass += b.mass;
    polymer_volume += b.volume;
    sizes.push_back(d);
    plan.push_back(b);
  };
  if (s_.polymer_count) {
    for (long long i = 0; i < *s_.polymer_count; ++i)
      addPolymer();
  } else {
    if (!solid_target) throw std::logic_error("no amount of powder");
    const double polymer_target = *solid_target - fibre_volume;
    while (polymer_mass * vol_per_polymer_kg < polymer_target) {
      addPolymer();
      if (plan.size() > 50'000'000) throw std::runtime_error("more than 50 million particles");
    }
  }

  if (w > 0) {
    // Add fibres while that brings the mass closer to w / (1 - w) of the polymer's.
    const double target = w / (1 - w) * polymer_mass;
    while (true) {
      checkStop();
      Planned f = makeFibre();
      if (std::abs(fibre_mass + f.mass - target) >= std::abs(fibre_mass - target)) break;
      fibre_mass += f.mass, fibre_volume += f.volume, ++fibres;
      plan.push_back(f);
    }
  }
  const double solid = polymer_volume + fibre_volume;
  if (solid <= 0) throw std::runtime_error("the generator was asked for no powder at all");

  // ---- region height ------------------------------------------------------------------------
  if (s_.powder_volume) {
    region.hi[2] =
        region.lo[2] + (region.heap_angle > 0 ? heapHeightForVolume(region, *s_.powder_volume)
                                              : *s_.powder_volume / area);
  } else if (s_.height_auto) {
    const double bulk = solid / s_.solid_fraction;
    region.hi[2] =
        region.lo[2] + (region.heap_angle > 0 ? heapHeightForVolume(region, bulk) : bulk / area);
  }

  // ---- placement ------------------------------------------------------------------------------
  std::vector<PlacementItem> items(plan.size());
  for (std::size_t i = 0; i < plan.size(); ++i) {
    const Planned& b = plan[i];
    PlacementItem& it = items[i];
    it.volume = b.volume;
    if (b.kind == Planned::kSphere) {
      it.prims.push_back({{0, 0, 0}, {0, 0, 0}, 0.5 * b.size});
      it.bounding_radius = 0.5 * b.size;
    } else if (b.kind == Planned::kClump) {
      for (const auto& m : shapes[b.shape].principal_members) {
        const V3 o =
            rotate(b.q, {m.offset[0] * b.size, m.offset[1] * b.size, m.offset[2] * b.size});
        it.prims.push_back({o, o, m.radius * b.size});
        it.bounding_radius =
            std::max(it.bounding_radius,
                     std::sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]) + m.radius * b.size);
      }
    } else {
      const double half = 0.5 * (b.size - b.fibre_diameter);
      it.prims.push_back({{-half * b.axis[0], -half * b.axis[1], -half * b.axis[2]},
                          {half * b.axis[0], half * b.axis[1], half * b.axis[2]},
                          0.5 * b.fibre_diameter});
      it.bounding_radius = 0.5 * b.size;
    }
  }
  std::vector<Primitive> obstacles;
  if (base) {
    std::vector<std::int32_t> owner;
    storePrimitives(*base, obstacles, owner);
  }
  const double target_fraction = solid / region.volume();
  ctx.info("placing " + std::to_string(plan.size()) + " bodies in a " +
           (region.heap_angle > 0 ? "heap" : "box") + " region of height " +
           formatQuantity(region.hi[2] - region.lo[2], UnitKind::kLength, 6) +
           " at solid fraction " + formatQuantity(target_fraction, UnitKind::kFraction, 6));
  PlacementResult placed;
  {
    Progress progress(ctx.progress(), ctx.nodePath() + " placement", 1000, "permille");
    placed = placeItems(items, region, obstacles, rng, s_.placement, [&](double f) {
      progress.update(static_cast<std::uint64_t>(1000 * f));
      if (stopRequested()) throw Interrupted{"while placing particles"};
    });
  }

  // ---- bodies --------------------------------------------------------------------------------
  BodyStore& bs = out->bodies;
  const std::size_t before = bs.size();
  for (std::size_t i = 0; i < plan.size(); ++i) {
    Planned b = plan[i];
    const V3& x = placed.positions[i];
    // The orientation placement settled on, on top of the planned one.
    const auto& r = placed.rotations[i];
    b.q = {r[0] * b.q[0] - r[1] * b.q[1] - r[2] * b.q[2] - r[3] * b.q[3],
           r[0] * b.q[1] + r[1] * b.q[0] + r[2] * b.q[3] - r[3] * b.q[2],
           r[0] * b.q[2] - r[1] * b.q[3] + r[2] * b.q[0] + r[3] * b.q[1],
           r[0] * b.q[3] + r[1] * b.q[2] - r[2] * b.q[1] + r[3] * b.q[0]};
    b.axis = rotate(r, b.axis);
    if (b.kind == Planned::kSphere) {
      bs.addSphere(x, 0.5 * b.size, pmat, rho_p);
    } else if (b.kind == Planned::kClump) {
      const ShapeTemplate& t = shapes[b.shape];
      std::vector<ClumpMember> m = t.principal_members;
      for (auto& c : m) {
        for (double& o : c.offset)
          o *= b.size;
        c.radius *= b.size;
      }
      MassProperties mp;
      mp.mass = b.mass;
      const double d5 = std::pow(b.size, 5);
      mp.principal_inertia = {rho_p * t.principal_inertia[0] * d5,
                              rho_p * t.principal_inertia[1] * d5,
                              rho_p * t.principal_inertia[2] * d5};
      bs.addClump(x, b.q, m, mp, pmat);
    } else {
      const int n = s_.segments;
      const double rf = 0.5 * b.fibre_diameter, l = b.size - b.fibre_diameter;
      std::vector<V3> nodes(n + 1);
      std::vector<double> nm(n + 1), nj(n + 1);
      for (int k = 0; k <= n; ++k) {
        const double t = -0.5 * l + l * k / n;
        nodes[k] = {x[0] + t * b.axis[0], x[1] + t * b.axis[1], x[2] + t * b.axis[2]};
        // Lumped masses: the end nodes carry half a segment, inner nodes a whole one.
        nm[k] = b.mass / n * ((k == 0 || k == n) ? 0.5 : 1.0);
        // Node inertia J_c: a solid sphere of the fibre radius with the node's mass.
        nj[k] = 0.4 * nm[k] * rf * rf;
      }
      bs.addFibre(nodes, rf, fmat, nm, nj);
    }
  }
  bs.validate();

  // ---- report --------------------------------------------------------------------------------
  const long long polymer_n = static_cast<long long>(sizes.size());
  const double w_real =
      fibre_mass + polymer_mass > 0 ? fibre_mass / (fibre_mass + polymer_mass) : 0;
  const double fraction = solid / region.volume();
  double ks = 0.0, ks_crit = 0.0;
  if (dist && !sizes.empty()) {
    ks = ksStatistic(sizes, [&](double d) { return dist->cdfNumber(d); });
    ks_crit = ksCritical1Percent(sizes.size());
  }
  // Realised volume-weighted quantiles from the sample.
  auto sampleQuantile = [&](double q) {
    std::vector<double> s = sizes;
    std::sort(s.begin(), s.end());
    double total = 0;
    for (double d : s)
      total += d * d * d;
    double acc = 0;
    for (double d : s) {
      acc += d * d * d;
      if (acc >= q * total) return d;
    }
    return s.empty() ? 0.0 : s.back();
  };
  {
    OutputFile csv(ctx.nodeDir() / "size_distribution.csv");
    csv << "# realised polymer size distribution against the target; size = "
        << (s_.equivalent_size ? "volume-equivalent" : "enclosing") << " diameter\n"
        << "# Q0 cumulative by number, Q3 by volume (d^3 weights)\n"
        << "size_um,target_Q0,realised_Q0,target_Q3,realised_Q3\n";
    std::vector<double> s = sizes;
    std::sort(s.begin(), s.end());
    std::vector<double> cum3(s.size());
    double t3 = 0;
    for (std::size_t i = 0; i < s.size(); ++i)
      cum3[i] = (t3 += s[i] * s[i] * s[i]);
    std::vector<double> at;
    if (dist) {
      if (dist->knots().size() <= 200) {
        at = dist->knots();
      } else {
        for (int i = 0; i <= 100; ++i)
          at.push_back(dist->minSize() * std::pow(dist->maxSize() / dist->minSize(), i / 100.0));
      }
    } else {
      at = {s_.fixed_size};
    }
    csv.precision(8);
    for (double d : at) {
      const auto k = static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), d) - s.begin());
      const double r0 = s.empty() ? 0 : static_cast<double>(k) / s.size();
      const double r3 = (s.empty() || k == 0) ? 0 : cum3[k - 1] / t3;
      csv << d * 1e6 << ',' << (dist ? dist->cdfNumber(d) : 1.0) << ',' << r0 << ','
          << (dist ? dist->cdfVolume(d) : 1.0) << ',' << r3 << '\n';
    }
    if (!csv) throw std::runtime_error("cannot write size_distribution.csv");
    csv.commit();
  }
  {
    OutputFile csv(ctx.nodeDir() / "shapes.csv");
    csv << "# shape templates at unit enclosing diameter and unit density (scale: V d^3, "
           "I rho d^5)\n"
        << "shape,source,members,min_member_radius,volume,com_x,com_y,com_z,I1,I2,I3,"
           "used_from_size_um,count\n";
    csv.precision(10);
    for (std::size_t k = 0; k < shapes.size(); ++k) {
      const auto& t = shapes[k];
      csv << t.name << ",\"" << t.source << "\"," << t.members.size() << ',' << t.min_member_radius
          << ',' << t.volume << ',' << t.centre_of_mass[0] << ',' << t.centre_of_mass[1] << ','
          << t.centre_of_mass[2] << ',' << t.principal_inertia[0] << ',' << t.principal_inertia[1]
          << ',' << t.principal_inertia[2] << ',' << shape_min_size[k] * 1e6 << ','
          << shape_count[k] << '\n';
    }
    csv << "sphere_fallback,,1,0.5," << M_PI / 6 << ",0,0,0,,,,," << fallback_count[0] << '\n';
    if (!csv) throw std::runtime_error("cannot write shapes.csv");
    csv.commit();
  }
  std::ostringstream counts;
  for (std::size_t k = 0; k < shapes.size(); ++k)
    counts << (k ? ", " : "") << shapes[k].name << " " << shape_count[k];
  if (fallback_count[0]) counts << ", sphere fallback " << fallback_count[0];
  ctx.info("polymer: " + std::to_string(polymer_n) + " particles (" + counts.str() + ")");
  if (dist) {
    std::ostringstream m;
    m << std::setprecision(4) << "size distribution: KS statistic " << ks << " (1 % critical "
      << ks_crit << "), D10/D50/D90 by volume " << sampleQuantile(0.1) * 1e6 << "/"
      << sampleQuantile(0.5) * 1e6 << "/" << sampleQuantile(0.9) * 1e6 << " um (target "
      << dist->quantile(0.1, 3) * 1e6 << "/" << dist->quantile(0.5, 3) * 1e6 << "/"
      << dist->quantile(0.9, 3) * 1e6 << ")";
    ctx.info(m.str());
  }
  {
    std::ostringstream m;
    m << std::setprecision(5) << "fibres: " << fibres << ", weight fraction " << 100 * w_real
      << " %" << (s_.fibre_count ? "" : " (target " + formatQuantity(w, UnitKind::kFraction) + ")");
    ctx.info(m.str());
  }
  {
    std::ostringstream m;
    m << std::setprecision(4) << "placement: solid fraction " << fraction << " in "
      << (region.heap_angle > 0 ? "a heap" : "a box") << " [" << region.lo[0] * 1e6 << ", "
      << region.hi[0] * 1e6 << "] x [" << region.lo[1] * 1e6 << ", " << region.hi[1] * 1e6
      << "] x [" << region.lo[2] * 1e6 << ", " << region.hi[2] * 1e6 << "] um; "
      << (placed.compressed
              ? "random insertion reached it only in a region " + std::to_string(placed.stretch) +
                    " times as tall, then compressed in " +
                    std::to_string(placed.compression_steps) + " steps (" +
                    std::to_string(placed.relax_sweeps) + " overlap sweeps)"
              : std::string("reached by random sequential insertion"));
    ctx.info(m.str());
  }
  ctx.metric("polymer_count", static_cast<double>(polymer_n), "1");
  ctx.metric("fibre_count", static_cast<double>(fibres), "1");
  ctx.metric("body_count", static_cast<double>(bs.size() - before), "1");
  ctx.metric("fibre_weight_fraction", w_real, "1");
  ctx.metric("polymer_mass", polymer_mass, "kg");
  ctx.metric("fibre_mass", fibre_mass, "kg");
  ctx.metric("solid_fraction", fraction, "1");
  ctx.metric("region_height", region.hi[2] - region.lo[2], "m");
  ctx.metric("region_z_min", region.lo[2], "m");
  ctx.metric("placement_compressed", placed.compressed ? 1.0 : 0.0, "1");
  if (dist) {
    ctx.metric("size_ks_statistic", ks, "1");
    ctx.metric("size_ks_critical_1pct", ks_crit, "1");
    ctx.metric("size_d10_volume", sampleQuantile(0.1), "m");
    ctx.metric("size_d50_volume", sampleQuantile(0.5), "m");
    ctx.metric("size_d90_volume", sampleQuantile(0.9), "m");
  }
  io.setOutput("particles", out);
}

// The node's settings from its resolved parameters; ParamError for what cannot be.
// What a node's config says, one field per parameter (generatorTable binds them);
// generatorSpec derives the generator's settings from it.
struct ShapeInput {
  std::optional<std::string> name, file;
  std::filesystem::path file_path;  // `file` beside the pipeline file, or in the data folder
  std::string solid;
  std::array<double, 3> semi_axes{};
  double exponent = 2;
  int spheres = 8;
  double min_size = 0;
};

struct GeneratorInput {
  std::string material;
  std::optional<long long> polymer_count;
  std::string size_distribution, size_file;
  std::filesystem::path size_file_path;
  SizeBasis basis = SizeBasis::kVolume;
  std::optional<double> d10, d50, d90, sigma, size_min, size_max, size;
  double size_scale = 1.0;
  std::string size_measure;
  std::optional<std::vector<ShapeInput>> shapes;
  double small_size_limit = 0;
  long long small_size_shapes = 0;
  double min_member_radius = 0;
  int shape_resolution = 0;
  double fibre_weight_fraction = 0;
  std::optional<long long> fibre_count;
  std::string fibre_material, fibre_length_distribution;
  double fibre_diameter = 0, fibre_diameter_sd = 0;
  double fibre_length_min = 0, fibre_length_max = 0, fibre_length_mean = 0, fibre_length_sd = 0;
  int fibre_segments = 1;
  bool heap = false;
  std::vector<double> region_x, region_y;
  std::optional<double> region_z_min, region_height, powder_volume;
  double heap_angle = 0, solid_fraction = 0;
  int insert_attempts = 0;
};

// A file key: its text, and the file it names (beside the pipeline file, then in
// powderbed's data folder).
template <class S>
auto fileKey(std::string S::*text, std::filesystem::path S::*path) {
  return [text, path](S& s, const Params& p, const std::string& name) {
    s.*text = p.string(name);
    s.*path = resolvePath(p, name);
  };
}

ParamTable<ShapeInput> shapeTable() {
  ParamTable<ShapeInput> t;
  t.add(param::string("name", "shape name").optional(), &ShapeInput::name);
  t.addWith(param::string("file", "template file 'x, y, z, r' (normalised on load)").optional(),
            [](ShapeInput& e, const Params& p, const std::string& name) {
              if (!p.isSet(name)) return;
              e.file = p.string(name);
              e.file_path = resolvePath(p, name);
            });
  t.add(param::choice("solid", {"none", "ellipsoid", "superquadric"},
                      "build the template by sphere-filling this solid instead of a file")
            .def("none"),
        &ShapeInput::solid);
  t.add(param::vector3("semi_axes", UnitKind::kDimensionless, "solid: semi-axes (any scale)")
            .def("[1, 0.75, 0.5]"),
        &ShapeInput::semi_axes);
  t.add(param::real("exponent", UnitKind::kDimensionless,
                    "superquadric: |x/a|^n + |y/b|^n + |z/c|^n <= 1 (2 = ellipsoid)")
            .def("2")
            .min(1),
        &ShapeInput::exponent);
  t.add(param::integer("spheres", "solid: number of member spheres").def("8").min(1).max(64),
        &ShapeInput::spheres);
  t.add(param::real("min_size", UnitKind::kLength, "used for particle sizes from this up")
            .def("0 um")
            .nonNegative(),
        &ShapeInput::min_size);
  return t;
}

ParamTable<GeneratorInput> generatorTable() {
  using G = GeneratorInput;
  ParamTable<G> t;
  // polymer
  t.add(param::string("material", "polymer material").def("PA12").material(), &G::material);
  t.add(param::integer("polymer_count",
                       "number of polymer particles; auto: as many as fill the "
                       "powder_volume or region_height at solid_fraction")
            .def("auto")
            .allowAuto()
            .min(0),
        &G::polymer_count);
  t.add(param::choice("size_distribution", {"table", "lognormal", "fixed"},
                      "polymer size distribution (size = smallest enclosing sphere's diameter)")
            .def("table"),
        &G::size_distribution);
  t.addWith(param::string("size_file",
                          "table: CSV 'size [unit], cumulative [%]' (relative to the pipeline "
                          "file, then to powderbed's data folder)")
                .def("psd/pa12_default.csv"),
            fileKey(&G::size_file, &G::size_file_path));
  t.add(param::real("size_scale", UnitKind::kDimensionless,
                    "table: every size of the table times this, its shape kept (particle "
                    "volumes scale^3; e.g. so that a count of particles has a given mass); "
                    "size_max applies to the scaled sizes")
            .def("1")
            .positive(),
        &G::size_scale);
  t.add(param::choice("size_measure", {"enclosing", "equivalent"},
                      "what a drawn size is: enclosing = the diameter of the smallest sphere "
                      "enclosing the particle (the spec's size); equivalent = the diameter of "
                      "the sphere of the particle's volume (what laser diffraction reports), "
                      "each shape then made that volume")
            .def("enclosing"),
        &G::size_measure);
  t.add(param::choice(
            "size_basis", {"volume", "number"},
            "what the table or the log-normal's quantiles count (laser diffraction: volume)")
            .def("volume"),
        &G::basis, {SizeBasis::kVolume, SizeBasis::kNumber});
  t.add(param::real("d10", UnitKind::kLength, "lognormal: 10 % quantile").optional().positive(),
        &G::d10);
  t.add(param::real("d50", UnitKind::kLength, "lognormal: median").optional().positive(), &G::d50);
  t.add(param::real("d90", UnitKind::kLength, "lognormal: 90 % quantile").optional().positive(),
        &G::d90);
  t.add(param::real("sigma", UnitKind::kDimensionless,
                    "lognormal: standard deviation of ln(d), with d50 instead of d10/d90")
            .optional()
            .positive(),
        &G::sigma);
  t.add(param::real("size_min", UnitKind::kLength, "lognormal: truncation; auto = 0.1 % quantile")
            .def("auto")
            .allowAuto()
            .positive(),
        &G::size_min);
  t.add(param::real("size_max", UnitKind::kLength,
                    "lognormal: truncation, auto = 99.9 % quantile; table: the table cut above "
                    "it and renormalised, auto = no cut; fixed: a bound the size must keep")
            .def("auto")
            .allowAuto()
            .positive(),
        &G::size_max);
  t.add(
      param::real("size", UnitKind::kLength, "fixed: the one particle size").optional().positive(),
      &G::size);
  t.addSections(
      param::sectionList(
          "shapes", {},
          "shape templates; unset: the nine shipped PA12 shapes with the spec's size rule")
          .optional(),
      &G::shapes, shapeTable());
  t.add(param::real("small_size_limit", UnitKind::kLength,
                    "shipped shapes: below this size only the first small_size_shapes are used")
            .def("35 um")
            .nonNegative(),
        &G::small_size_limit);
  t.add(param::integer("small_size_shapes", "shipped shapes used below small_size_limit")
            .def("5")
            .min(1)
            .max(9),
        &G::small_size_shapes);
  t.add(param::real("min_member_radius", UnitKind::kLength,
                    "templates whose smallest member would be smaller at a size are not used "
                    "there (it sets the time step, Eq. 15)")
            .def("0 um")
            .nonNegative(),
        &G::min_member_radius);
  t.add(param::integer("shape_resolution", "voxels along a template's longest edge for Eq. 7")
            .def("96")
            .min(16)
            .max(512),
        &G::shape_resolution);
  // fibres
  t.add(param::real("fibre_weight_fraction", UnitKind::kFraction,
                    "w = m_f / (m_f + m_p) over the generated polymer mass")
            .def("0 %")
            .min(0)
            .max(1, true),
        &G::fibre_weight_fraction);
  t.add(param::integer("fibre_count", "a fixed number of fibres instead of a weight fraction")
            .def("auto")
            .allowAuto()
            .min(0),
        &G::fibre_count);
  t.add(param::string("fibre_material", "fibre material").def("glass_fibre").material(),
        &G::fibre_material);
  t.add(param::real("fibre_diameter", UnitKind::kLength, "fibre diameter").def("8 um").positive(),
        &G::fibre_diameter);
  t.add(param::real("fibre_diameter_sd", UnitKind::kLength, "standard deviation of the diameter")
            .def("0 um")
            .nonNegative(),
        &G::fibre_diameter_sd);
  t.add(param::choice("fibre_length_distribution", {"uniform", "normal", "fixed"},
                      "tip-to-tip length: uniform in [min, max], normal(mean, sd) cut to [min, "
                      "max], or fixed at mean")
            .def("uniform"),
        &G::fibre_length_distribution);
  t.add(
      param::real("fibre_length_min", UnitKind::kLength, "shortest fibre").def("80 um").positive(),
      &G::fibre_length_min);
  t.add(
      param::real("fibre_length_max", UnitKind::kLength, "longest fibre").def("120 um").positive(),
      &G::fibre_length_max);
  t.add(param::real("fibre_length_mean", UnitKind::kLength, "normal/fixed: mean length")
            .def("100 um")
            .positive(),
        &G::fibre_length_mean);
  t.add(param::real("fibre_length_sd", UnitKind::kLength, "normal: standard deviation")
            .def("10 um")
            .nonNegative(),
        &G::fibre_length_sd);
  t.add(param::integer("fibre_segments", "bonded segments per fibre (n + 1 nodes)")
            .def("1")
            .min(1)
            .max(64),
        &G::fibre_segments);
  // placement
  t.add(param::choice("region_shape", {"box", "heap"},
                      "box, or a heap: the box cut by slopes rising at heap_angle from its "
                      "bottom x edges")
            .def("box"),
        &G::heap, {false, true});
  t.add(param::realList("region_x", UnitKind::kLength, "x range [x0, x1] of the region"),
        &G::region_x);
  t.add(param::realList("region_y", UnitKind::kLength, "y range [y0, y1] of the region"),
        &G::region_y);
  t.add(param::real("region_z_min", UnitKind::kLength,
                    "bottom of the region; auto: on top of the base bodies under it, else 0")
            .def("auto")
            .allowAuto(),
        &G::region_z_min);
  t.add(param::real("region_height", UnitKind::kLength,
                    "height of the region; auto: what the powder needs at solid_fraction")
            .def("auto")
            .allowAuto()
            .positive(),
        &G::region_height);
  t.add(param::real("heap_angle", UnitKind::kAngle, "heap: slope of its sides")
            .def("30 deg")
            .min(0, true)
            .max(M_PI / 2, true),
        &G::heap_angle);
  t.add(param::real("powder_volume", UnitKind::kVolume,
                    "bulk volume of the dose (solid = solid_fraction x this)")
            .optional()
            .positive(),
        &G::powder_volume);
  t.add(
      param::real("solid_fraction", UnitKind::kFraction, "solid fraction of the cloud (spec 0.45)")
          .def("45 %")
          .min(0, true)
          .max(0.74),
      &G::solid_fraction);
  t.add(param::integer("insert_attempts", "random positions tried per body").def("200").min(1),
        &G::insert_attempts);
  return t;
}

GeneratorSpec generatorSpec(const GeneratorInput& in) {
  GeneratorSpec s;
  s.material = in.material;
  s.polymer_count = in.polymer_count;
  s.distribution = in.size_distribution;
  s.basis = in.basis;
  auto onlyFor = [&](const std::optional<double>& v, const char* key, const std::string& kind) {
    if (v && s.distribution != kind)
      throw ParamError(
          key, "'" + std::string(key) + "' applies to size_distribution: " + kind + " only");
  };
  onlyFor(in.d10, "d10", "lognormal");
  onlyFor(in.d50, "d50", "lognormal");
  onlyFor(in.d90, "d90", "lognormal");
  onlyFor(in.sigma, "sigma", "lognormal");
  onlyFor(in.size_min, "size_min", "lognormal");
  onlyFor(in.size, "size", "fixed");
  if (in.size_scale != 1.0 && s.distribution != "table")
    throw ParamError("size_scale",
                     "size_scale applies only to size_distribution: table (a "
                     "log-normal takes its d50, a fixed size its size)");
  s.equivalent_size = in.size_measure == "equivalent";
  if (s.distribution == "table") {
    s.size_file = in.size_file_path;
    if (!std::filesystem::exists(s.size_file))
      throw ParamError("size_file", "size distribution file '" + in.size_file +
                                        "' not found (looked beside the pipeline file and in " +
                                        dataDir().string() + ")");
    // Read now, so that validate names a bad row by file:line before anything runs.
    std::optional<SizeDistribution> table;
    try {
      table = SizeDistribution::fromCsv(s.size_file, s.basis);
    } catch (const std::exception& e) {
      throw ParamError("size_file", e.what());
    }
    s.table_scale = in.size_scale;
    if (s.table_scale != 1.0) table = table->scaled(s.table_scale);
    s.table_top = table->maxSize();
    if (in.size_max) {
      s.table_max = in.size_max;
      try {
        (void)table->truncatedAbove(*s.table_max);
      } catch (const std::exception& e) {
        throw ParamError("size_max", e.what());
      }
    }
  } else if (s.distribution == "lognormal") {
    if (!in.d50) throw ParamError("d50", "a log-normal needs d50 (its median)");
    s.median = *in.d50;
    if (in.sigma) {
      if (in.d10 || in.d90) throw ParamError("sigma", "give either sigma or d10 and d90, not both");
      s.sigma = *in.sigma;
    } else {
      if (!in.d10 || !in.d90)
        throw ParamError("d10", "a log-normal needs sigma, or d10 and d90, beside d50");
      const double d10 = *in.d10, d90 = *in.d90;
      if (!(d10 < s.median && s.median < d90))
        throw ParamError("d10", "the quantiles must rise: d10 < d50 < d90");
      s.sigma = std::log(d90 / d10) / (2 * 1.2815515655446004);
      const double geo = std::sqrt(d10 * d90);
      if (std::abs(geo / s.median - 1) > 0.05)
        throw ParamError("d50",
                         "d10 and d90 are not symmetric about d50 on a log scale (their "
                         "geometric mean is " +
                             formatQuantity(geo, UnitKind::kLength) +
                             "): not a log-normal; give a table instead");
    }
    s.size_lo = in.size_min ? *in.size_min : s.median * std::exp(-3.0902323 * s.sigma);
    s.size_hi = in.size_max ? *in.size_max : s.median * std::exp(3.0902323 * s.sigma);
    if (!(s.size_hi > s.size_lo)) throw ParamError("size_max", "size_max must exceed size_min");
  } else {
    if (!in.size) throw ParamError("size", "size_distribution: fixed needs 'size'");
    s.fixed_size = *in.size;
    // A bound the one size must keep (a pipeline that caps its table may be run with
    // one size).
    if (in.size_max && s.fixed_size > *in.size_max)
      throw ParamError("size_max",
                       "the fixed size " + formatQuantity(s.fixed_size, UnitKind::kLength) +
                           " is above size_max " + formatQuantity(*in.size_max, UnitKind::kLength));
  }
  if (in.shapes) {
    s.default_shapes = false;
    int k = 0;
    for (const ShapeInput& e : *in.shapes) {
      ++k;
      ShapeEntry se;
      se.name = e.name ? *e.name : "shape" + std::to_string(k);
      se.min_size = e.min_size;
      if (e.solid == "none") {
        if (!e.file)
          throw ParamError("shapes", "shape " + std::to_string(k) + " needs a file or a solid");
        se.file = e.file_path;
        if (!std::filesystem::exists(se.file))
          throw ParamError("shapes", "shape file '" + *e.file + "' not found");
        // Read now, so that validate names a bad row by file:line before anything runs.
        try {
          (void)readShapeMembers(se.file);
        } catch (const std::exception& x) {
          throw ParamError("shapes", x.what());
        }
      } else {
        if (e.file)
          throw ParamError("shapes", "shape " + std::to_string(k) + " has both a file and a solid");
        SuperquadricSpec q;
        q.semi_axes = e.semi_axes;
        for (double a : q.semi_axes)
          if (!(a > 0)) throw ParamError("shapes", "semi_axes must be > 0");
        q.exponent = e.solid == "ellipsoid" ? 2.0 : e.exponent;
        q.spheres = e.spheres;
        se.solid = q;
      }
      s.shapes.push_back(se);
    }
    if (s.shapes.empty()) throw ParamError("shapes", "the shape list is empty");
    bool any_small = false;
    for (const auto& e : s.shapes)
      any_small = any_small || e.min_size == 0.0;
    if (!any_small)
      throw ParamError("shapes", "no shape is used for the smallest sizes (every min_size > 0)");
  }
  s.small_size_limit = in.small_size_limit;
  s.small_size_shapes = in.small_size_shapes;
  s.min_member_radius = in.min_member_radius;
  s.shape_resolution = in.shape_resolution;
  s.weight_fraction = in.fibre_weight_fraction;
  if (in.fibre_count) {
    if (s.weight_fraction > 0)
      throw ParamError("fibre_count", "give fibre_count or fibre_weight_fraction, not both");
    s.fibre_count = in.fibre_count;
  }
  // No polymer and no fibres (a weight fraction of no polymer is none): nothing to place.
  if (s.polymer_count && *s.polymer_count == 0 && !(s.fibre_count && *s.fibre_count > 0))
    throw ParamError("polymer_count",
                     "polymer_count is 0 and no fibre_count is given, so there is no powder to "
                     "place (a fibre_weight_fraction of no polymer makes no fibres)");
  s.fibre_material = in.fibre_material;
  s.fibre_diameter = in.fibre_diameter;
  s.fibre_diameter_sd = in.fibre_diameter_sd;
  s.length_distribution = in.fibre_length_distribution;
  s.length_min = in.fibre_length_min;
  s.length_max = in.fibre_length_max;
  s.length_mean = in.fibre_length_mean;
  s.length_sd = in.fibre_length_sd;
  if (s.length_max < s.length_min)
    throw ParamError("fibre_length_max", "fibre_length_max is below fibre_length_min");
  if (s.length_distribution != "uniform" && s.length_min > s.fibre_diameter &&
      (s.length_mean < s.length_min || s.length_mean > s.length_max) &&
      s.length_distribution == "normal")
    throw ParamError("fibre_length_mean", "fibre_length_mean lies outside [min, max]");
  const double shortest = s.length_distribution == "fixed" ? s.length_mean : s.length_min;
  if ((s.weight_fraction > 0 || (s.fibre_count && *s.fibre_count > 0)) &&
      shortest <= s.fibre_diameter)
    throw ParamError(s.length_distribution == "fixed" ? "fibre_length_mean" : "fibre_length_min",
                     "fibres must be longer than their diameter " +
                         formatQuantity(s.fibre_diameter, UnitKind::kLength));
  s.segments = in.fibre_segments;
  // Counts that cannot fit in this machine's memory are refused now, not after hours of
  // placement: a body costs about 3 kB once the engine holds it (its state, members,
  // neighbour lists; 0.8 kB of it is the Figure 7 checkpoint's per body).
  {
    const double bodies =
        (s.polymer_count ? static_cast<double>(*s.polymer_count) : 0.0) +
        (s.fibre_count ? static_cast<double>(*s.fibre_count) * (s.segments + 1) : 0.0);
    const double need = bodies * 3e3;
    const double have =
        static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGE_SIZE));
    if (have > 0 && need > have) {
      char msg[240];
      std::snprintf(msg, sizeof msg,
                    "%.3g bodies need about %.3g GB (about 3 kB each in the engine); this "
                    "machine has %.3g GB",
                    bodies, need / 1e9, have / 1e9);
      throw ParamError(s.polymer_count ? "polymer_count" : "fibre_count", msg);
    }
  }
  // region
  const auto& rx = in.region_x;
  const auto& ry = in.region_y;
  if (rx.size() != 2 || !(rx[1] > rx[0]))
    throw ParamError("region_x", "region_x must be two values [x0, x1] with x0 < x1");
  if (ry.size() != 2 || !(ry[1] > ry[0]))
    throw ParamError("region_y", "region_y must be two values [y0, y1] with y0 < y1");
  s.region.lo = {rx[0], ry[0], 0.0};
  s.region.hi = {rx[1], ry[1], 0.0};
  // A particle wider than the region cannot be placed in it (and in a periodic width it
  // would overlap its own image): refused here, so that `validate` names the key.
  {
    const double dx = rx[1] - rx[0], dy = ry[1] - ry[0];
    const std::string footprint =
        formatQuantity(dx, UnitKind::kLength) + " x " + formatQuantity(dy, UnitKind::kLength);
    auto mustFit = [&](double size, double room, const char* key, const char* what) {
      if (size > room)
        throw ParamError(key, std::string(what) + " of " + formatQuantity(size, UnitKind::kLength) +
                                  " does not fit in the region's " + footprint + " footprint");
    };
    const double narrow = std::min(dx, dy), wide = std::max(dx, dy);
    // Drawn as volume-equivalent sizes, the library's longest shape is wider than the size.
    const double across = s.equivalent_size && s.default_shapes
                              ? libraryReachPerEquivalentDiameter(s.shape_resolution).across
                              : 1.0;
    char drawn[96] = "";
    if (across > 1.0)
      std::snprintf(drawn, sizeof drawn,
                    " (its longest shape, %.3g times its volume-equivalent size)", across);
    if (s.distribution == "fixed")
      mustFit(across * s.fixed_size, narrow, "size", (std::string("a particle") + drawn).c_str());
    if (s.distribution == "lognormal")
      mustFit(across * s.size_hi, narrow, in.size_max ? "size_max" : "d50",
              (std::string("the largest particle (size_max, or d50 x exp(3.09 sigma))") + drawn)
                  .c_str());
    // A table can draw up to its last class (times size_scale), or to size_max.
    if (s.distribution == "table")
      mustFit(across * (s.table_max ? std::min(s.table_top, *s.table_max) : s.table_top), narrow,
              s.table_max ? "size_max" : "size_file",
              (std::string("the table's largest particle (its last size, times size_scale; or "
                           "size_max)") +
               drawn)
                  .c_str());
    if (s.weight_fraction > 0 || (s.fibre_count && *s.fibre_count > 0))
      mustFit(s.length_distribution == "fixed" ? s.length_mean : s.length_max, wide,
              s.length_distribution == "fixed" ? "fibre_length_mean" : "fibre_length_max",
              "a fibre");
  }
  s.z_auto = !in.region_z_min;
  if (!s.z_auto) s.region.lo[2] = *in.region_z_min;
  s.height_auto = !in.region_height;
  if (!s.height_auto) s.region.hi[2] = s.region.lo[2] + *in.region_height;
  if (in.heap) s.region.heap_angle = in.heap_angle;
  s.powder_volume = in.powder_volume;
  s.solid_fraction = in.solid_fraction;
  const int amounts =
      (s.polymer_count ? 1 : 0) + (s.powder_volume ? 1 : 0) + (s.height_auto ? 0 : 1);
  if (amounts == 0)
    throw ParamError("polymer_count",
                     "say how much powder: polymer_count, powder_volume or region_height");
  if (amounts > 1)
    throw ParamError(s.polymer_count ? "polymer_count" : "powder_volume",
                     "give only one of polymer_count, powder_volume and region_height: the "
                     "other follows from solid_fraction");
  s.placement.attempts = in.insert_attempts;
  return s;
}

// The largest contact sphere the node's new bodies may hold, where the settings bound it:
// a clump's members lie inside its enclosing sphere, and the shipped library's sphere is
// used at every size, so half the largest size the distribution can draw (with
// size_measure: equivalent, that size's largest member over the library); a fibre's
// radius. Unknown (none) for own shape templates and for fibre diameters drawn from a
// normal distribution.
std::optional<double> largestContactRadius(const GeneratorSpec& s) {
  double r = 0.0;
  if (!s.polymer_count || *s.polymer_count > 0) {
    if (!s.default_shapes) return std::nullopt;
    double d = s.fixed_size;
    if (s.distribution == "lognormal") d = s.size_hi;
    if (s.distribution == "table") {
      d = s.table_max ? std::min(s.table_top, *s.table_max) : s.table_top;
    }
    r = 0.5 * d;
    if (s.equivalent_size) r = d * libraryReachPerEquivalentDiameter(s.shape_resolution).member;
  }
  if (s.weight_fraction > 0 || (s.fibre_count && *s.fibre_count > 0)) {
    if (s.fibre_diameter_sd > 0) return std::nullopt;
    r = std::max(r, 0.5 * s.fibre_diameter);
  }
  return r;
}

}  // namespace

void registerPowderGeneratorModule(ModuleRegistry& registry) {
  ModuleInfo m;
  m.name = "powder_generator";
  m.summary =
      "PA12 multi-sphere particles from a size distribution plus glass fibres by weight "
      "fraction, placed without overlaps as a cloud or a recoating dose";
  m.inputs = {{"base",
               {product::kParticles, product::kBed},
               false,
               "bodies already there (a bed to dose onto); kept, and avoided"}};
  m.outputs = {{"particles", {product::kParticles}, true, "the base bodies plus the new powder"}};
  const ParamTable<GeneratorInput> t = generatorTable();
  m.params = t.specs();
  m.make = [t](const Params& p) -> std::unique_ptr<Module> {
    return std::make_unique<PowderGenerator>(generatorSpec(t.read(p)));
  };
  m.facts = [t](const Params& p, const PortFacts& in) {
    const GeneratorInput g = t.read(p);
    const std::optional<double> own = largestContactRadius(generatorSpec(g));
    ProductFacts out;
    const auto base = in.find("base");
    std::optional<double> r = own;
    if (r && base != in.end()) {
      const auto b = base->second.find(facts::kMaxContactRadius);
      r = b == base->second.end() ? std::nullopt : std::optional<double>(std::max(*r, b->second));
    }
    if (r) out[facts::kMaxContactRadius] = *r;
    // The new bodies' centres lie in region_x; with a base, where the base's lie too.
    std::optional<double> lo = g.region_x[0], hi = g.region_x[1];
    if (base != in.end()) {
      const auto bl = base->second.find(facts::kXLo), bh = base->second.find(facts::kXHi);
      lo = bl == base->second.end() ? std::nullopt
                                    : std::optional<double>(std::min(*lo, bl->second));
      hi = bh == base->second.end() ? std::nullopt
                                    : std::optional<double>(std::max(*hi, bh->second));
    }
    if (lo && hi) out[facts::kXLo] = *lo, out[facts::kXHi] = *hi;
    return PortFacts{{"particles", out}};
  };
  m.cost = [t](const Params& p) {
    // Fibres add about 2.5 bodies per polymer particle and unit weight fraction (the
    // spec's 4,500 PA12 particles at w = 20 % come with about 2,200 fibres).
    CostHint h;
    const GeneratorInput g = t.read(p);
    const double polymers = g.polymer_count ? static_cast<double>(*g.polymer_count) : 1000.0;
    h.bodies = g.fibre_count ? polymers + static_cast<double>(*g.fibre_count)
                             : polymers * (1.0 + 2.5 * g.fibre_weight_fraction);
    return h;
  };
  registry.add(std::move(m));
}

}  // namespace powderbed
