// One roller pass over non-cohesive spheres, here and in LIGGGHTS 3.8: the case of
// validation/liggghts/roller_spheres (run.sh runs both codes from the same start; the
// LIGGGHTS bed and roller load are stored in tests/data). The LIGGGHTS bed is measured by
// the same bed_analyser node as ours.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bed_io/bed_io.hpp"
#include "powderbed/materials.hpp"
#include "test_util.hpp"

using namespace powderbed;

namespace {

const std::string kCase = std::string(POWDERBED_SOURCE_DIR) + "/validation/liggghts/roller_spheres";
const std::string kBinary = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";

// Runs a pipeline file through the binary; its metrics.
YAML::Node runBinary(const std::string& file, const std::string& out) {
  const int rc =
      std::system((kBinary + " run " + file + " --out " + out + " --log-level warn").c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 0) << file;
  return YAML::LoadFile(out + "/metrics.json")["metrics"];
}

// The LIGGGHTS reference: name -> value of roller_spheres_liggghts_metrics.csv.
std::map<std::string, double> referenceMetrics() {
  std::ifstream in(std::string(POWDERBED_SOURCE_DIR) +
                   "/tests/data/roller_spheres_liggghts_metrics.csv");
  EXPECT_TRUE(in.good());
  std::map<std::string, double> m;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("name,", 0) == 0) continue;
    std::stringstream s(line);
    std::string name, value;
    std::getline(s, name, ',');
    std::getline(s, value, ',');
    m[name] = std::stod(value);
  }
  return m;
}

// The LIGGGHTS bed as a bed file in the frame of ours (the same substrate, periodic
// width and layer), with a contact for every overlapping pair (nearest image along the
// periodic axes): with no cohesion, LIGGGHTS' contacts are exactly those pairs.
void writeLiggghtsBed(const BedProduct& ours, const std::string& path) {
  MaterialTable mats;
  Material beads = *materialPreset("PA12");
  beads.name = "beads";
  beads.surface_energy = 0.0;
  beads.rolling_friction = 0.2;
  const std::int32_t id = mats.add(beads);
  BedProduct bed;
  bed.domain_min = ours.domain_min;
  bed.domain_max = ours.domain_max;
  bed.periodic = ours.periodic;
  bed.layer = ours.layer;
  std::ifstream in(std::string(POWDERBED_SOURCE_DIR) +
                   "/tests/data/roller_spheres_liggghts_bed.csv");
  ASSERT_TRUE(in.good());
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    double x, y, z, r;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf", &x, &y, &z, &r), 4) << line;
    bed.bodies.addSphere({x, y, z}, r, id, beads.density);
  }
  const BodyStore& b = bed.bodies;
  for (std::size_t i = 0; i < b.size(); ++i)
    for (std::size_t j = i + 1; j < b.size(); ++j) {
      double d[3] = {b.px[j] - b.px[i], b.py[j] - b.py[i], b.pz[j] - b.pz[i]};
      for (int k = 0; k < 3; ++k) {
        const double L = bed.domain_max[k] - bed.domain_min[k];
        if (bed.periodic[k] && L > 0) d[k] -= L * std::nearbyint(d[k] / L);
      }
      const double dist = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      if (dist >= b.radius[i] + b.radius[j]) continue;
      auto& c = bed.contacts;
      c.body_a.push_back(static_cast<std::int32_t>(i));
      c.body_b.push_back(static_cast<std::int32_t>(j));
      const double f = b.radius[i] / dist;
      c.point.push_back({b.px[i] + f * d[0], b.py[i] + f * d[1], b.pz[i] + f * d[2]});
      c.normal_force.push_back({0, 0, 0});
      c.tangential_force.push_back({0, 0, 0});
    }
  writeBedFile(bed, mats, path);
}

// The standard deviation over seeds of each column of roller_spheres_seed_scatter.csv
// (this case run here with seeds 5-12, validation/liggghts/roller_spheres/seeds.sh).
std::map<std::string, double> seedScatter() {
  std::ifstream in(std::string(POWDERBED_SOURCE_DIR) +
                   "/tests/data/roller_spheres_seed_scatter.csv");
  EXPECT_TRUE(in.good());
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::stringstream row(line);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(row, cell, ','))
      cells.push_back(cell);
    if (names.empty()) {
      names = cells;
      columns.resize(cells.size());
      continue;
    }
    EXPECT_EQ(cells.size(), names.size()) << line;
    for (std::size_t k = 0; k < cells.size() && k < names.size(); ++k)
      columns[k].push_back(std::stod(cells[k]));
  }
  std::map<std::string, double> sd;
  for (std::size_t k = 1; k < names.size(); ++k) {
    const auto& c = columns[k];
    EXPECT_GE(c.size(), 8u) << names[k];
    double mean = 0, ss = 0;
    for (double v : c)
      mean += v / static_cast<double>(c.size());
    for (double v : c)
      ss += (v - mean) * (v - mean);
    sd[names[k]] = std::sqrt(ss / static_cast<double>(c.size() - 1));
  }
  return sd;
}

}  // namespace

// The roller pass against LIGGGHTS 3.8. Both codes start from the same 1,625 spheres
// (d = 60 um, PA12's elastic properties, mu = 0.5, mu_r = 0.2, no cohesion), let them
// fall against the same back wall for the same 25 ms, and pass the spec's counter-
// rotating roller (R = 10 mm, 0.1 m/s, H = 120 um, 316L) over the same 3 mm of substrate,
// periodic over the spec's 0.65 mm, from the same start, for the same steps of the same
// length; then the layer settles 25 ms. The two beds grow along different (chaotic) paths from
// there, so they are compared as two draws of the same process: each metric within four standard
// deviations of its seed-to-seed scatter here (8 seeds of this case; the LIGGGHTS start is seed
// 5's), which is 2.8 standard deviations of the difference of two draws: an engine change that only
// moves the chaotic path fails one of the seven by chance about 3 % of the time, a systematic
// difference of a few standard deviations fails it. Measured at 63be36e (docs/spreading.md): every
// LIGGGHTS value within 1.4 standard deviations of this code's mean over the seeds.
TEST(Spread, RollerPassMatchesLiggghts) {
  powderbed::testing::TempDir tmp("roller_liggghts");
  const YAML::Node ours = runBinary(kCase + "/roller_spheres.yaml", (tmp.path() / "ours").string());

  MaterialTable mats;
  const BedProduct our_bed =
      readBedFile((tmp.path() / "ours" / "spread" / "bed_final.h5").string(), mats);
  const std::string lig_bed = (tmp.path() / "liggghts_bed.h5").string();
  writeLiggghtsBed(our_bed, lig_bed);
  // The LIGGGHTS bed through the case's own analyser node, its parameters as they are.
  YAML::Node spec = YAML::LoadFile(kCase + "/roller_spheres.yaml");
  YAML::Node measure;
  measure["pipeline"]["name"] = "roller_spheres_liggghts";
  measure["pipeline"]["seed"] = 1;
  measure["variables"] = spec["variables"];
  measure["nodes"]["liggghts"]["module"] = "load_bed";
  measure["nodes"]["liggghts"]["params"]["file"] = lig_bed;
  measure["nodes"]["analyse"] = spec["nodes"]["analyse"];
  measure["nodes"]["analyse"]["inputs"]["bed"] = "liggghts.bed";
  std::ofstream((tmp.path() / "measure.yaml").string()) << measure;
  const YAML::Node lig =
      runBinary((tmp.path() / "measure.yaml").string(), (tmp.path() / "lig").string());
  const auto ref = referenceMetrics();
  const auto sd = seedScatter();

  struct Check {
    const char* name;
    double ours, liggghts, scatter;  // scatter: standard deviation over the seeds here
  };
  auto a = [&](const char* key) { return ours["analyse"][key]["value"].as<double>(); };
  auto l = [&](const char* key) { return lig["analyse"][key]["value"].as<double>(); };
  auto s = [&](const char* key) { return ours["spread"][key]["value"].as<double>(); };
  const Check checks[] = {
      {"packing_density", a("packing_density"), l("packing_density"), sd.at("packing_density")},
      {"surface_roughness_um", a("surface_roughness_um"), l("surface_roughness_um"),
       sd.at("surface_roughness_um")},
      {"sq_um", a("sq_um"), l("sq_um"), sd.at("sq_um")},
      {"mean_height_um", a("mean_height_um"), l("mean_height_um"), sd.at("mean_height_um")},
      {"coordination_number", a("coordination_number"), l("coordination_number"),
       sd.at("coordination_number")},
      {"recoater_force_mean", s("recoater_force_mean"), ref.at("recoater_force_mean"),
       sd.at("recoater_force_mean")},
      {"bodies_in_bed", s("bodies_in_bed"), ref.at("bodies_in_bed"), sd.at("bodies_in_bed")},
  };
  for (const Check& c : checks) {
    std::printf("%-22s powderbed %-12.5g LIGGGHTS %-12.5g scatter %.3g\n", c.name, c.ours,
                c.liggghts, c.scatter);
    EXPECT_LT(std::abs(c.ours - c.liggghts), 4 * c.scatter) << c.name;
  }
  std::printf("%-22s powderbed %-12.5g LIGGGHTS %-12.5g (not compared: a single step's)\n",
              "recoater_force_peak", s("recoater_force_peak"), ref.at("recoater_force_peak"));
  // Nothing goes over the back wall in either.
  EXPECT_EQ(s("bodies_lost_behind"), 0.0);
  EXPECT_EQ(ref.at("bodies_lost_behind"), 0.0);
  EXPECT_EQ(ref.at("bodies_in"), s("bodies_in"));
}
