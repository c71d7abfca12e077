// Particle lists from elsewhere (issue 21, item 1): CSV with units, LIGGGHTS dumps, x y z r
// text; bad rows by file:line; export -> load_particles -> export gives the same list.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "particle_io/particle_file.hpp"
#include "test_util.hpp"

using namespace powderbed;
using powderbed::testing::TempDir;

namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), {}};
}

std::string errorOf(const std::string& file, ParticleFormat f = ParticleFormat::kAuto) {
  try {
    readParticleFile(file, f);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ParticleFile, ReadsTheSharedXyzBed) {
  const std::string bed = std::string(POWDERBED_SOURCE_DIR) + "/../shared/data/bed16k.xyz";
  const ParticleFile f = readParticleFile(bed, ParticleFormat::kAuto);
  EXPECT_EQ(f.format, ParticleFormat::kXyz);
  ASSERT_EQ(f.rows.size(), 16000u);
  // The first data line of the file, digit for digit.
  EXPECT_EQ(f.rows[0].p[0], 5.7304968009418691e-06);
  EXPECT_EQ(f.rows[0].p[1], 0.0011880809616838434);
  EXPECT_EQ(f.rows[0].p[2], 2.4988916166768615e-05);
  EXPECT_EQ(f.rows[0].r, 2.5000000000000001e-05);
  EXPECT_EQ(f.rows[0].line, 5);
}

TEST(ParticleFile, CsvWithUnitsOptionalColumnsAndBadRows) {
  TempDir tmp("particles");
  const std::string good =
      tmp.write("good.csv",
                "# a colleague's powder\n"
                "id, x [um], y [mm], z [m], d [um], vz [mm/s], type, material\n"
                "7, 10, 0.02, 3e-5, 50, -100, 2, glass_fibre\n"
                "8, 110, 0.03, 4e-5, 60, 0, 1,\n");
  const ParticleFile f = readParticleFile(good, ParticleFormat::kAuto);
  EXPECT_EQ(f.format, ParticleFormat::kCsv);
  ASSERT_EQ(f.rows.size(), 2u);
  EXPECT_DOUBLE_EQ(f.rows[0].p[0], 10e-6);
  EXPECT_DOUBLE_EQ(f.rows[0].p[1], 20e-6);
  EXPECT_DOUBLE_EQ(f.rows[0].p[2], 30e-6);
  EXPECT_DOUBLE_EQ(f.rows[0].r, 25e-6);
  EXPECT_DOUBLE_EQ(f.rows[0].v[2], -0.1);
  EXPECT_EQ(f.rows[0].id, 7);
  EXPECT_EQ(f.rows[0].type, 2);
  EXPECT_EQ(f.rows[0].material, "glass_fibre");
  EXPECT_EQ(f.rows[1].material, "");
  EXPECT_EQ(f.rows[1].line, 4);
  // Bad input: one sentence with file:line.
  EXPECT_EQ(errorOf(tmp.write("a.csv", "x [um],y [um],z [um],r [um]\n1,2,3,4\n1,abc,3,4\n")),
            (tmp.path() / "a.csv").string() + ":3: column 'y': 'abc' is not a number");
  EXPECT_EQ(errorOf(tmp.write("b.csv", "x [um],y [um],z [um],r [um]\n1,2,3\n")),
            (tmp.path() / "b.csv").string() + ":2: expected 4 columns as the header, found 3");
  EXPECT_EQ(errorOf(tmp.write("c.csv", "x [furlong],y,z,r\n")),
            (tmp.path() / "c.csv").string() + ":1: column 'x [furlong]': unknown unit 'furlong'");
  EXPECT_EQ(errorOf(tmp.write("d.csv", "x,y,z\n1,2,3\n")),
            (tmp.path() / "d.csv").string() + ":1: the header has no column 'r' (or 'd')");
  EXPECT_EQ(errorOf(tmp.write("e.csv", "x [um],y [um],z [um],r [um]\n1,2,3,-4\n")),
            (tmp.path() / "e.csv").string() + ":2: radius -0.000004 m is not positive");
  EXPECT_EQ(errorOf(tmp.write("f.xyz", "1 2 3 4\n1 2 3\n")),
            (tmp.path() / "f.xyz").string() + ":2: expected 4 columns x y z r, found 3");
}

TEST(ParticleFile, LiggghtsDumpInAnyColumnOrderLastFrame) {
  TempDir tmp("dump");
  const std::string frame =
      "ITEM: TIMESTEP\n%d\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp ff\n0 1e-3\n0 1e-3\n"
      "0 1e-3\nITEM: ATOMS type radius z id y x vx\n";
  std::string text;
  for (int step : {0, 1000}) {
    char head[400];
    std::snprintf(head, sizeof head, frame.c_str(), step);
    text += head;
    text += "1 2.5e-05 " + std::to_string(30e-6 + step * 1e-9) + " 4 2e-05 1e-05 0.5\n";
    text += "2 3e-05 4e-05 5 2e-05 2e-04 0\n";
  }
  const std::string file = tmp.write("bed.dump", text);
  const ParticleFile f = readParticleFile(file, ParticleFormat::kAuto);
  EXPECT_EQ(f.format, ParticleFormat::kLiggghts);
  ASSERT_EQ(f.rows.size(), 2u);
  EXPECT_DOUBLE_EQ(f.rows[0].p[2], 30e-6 + 1000e-9);  // the last frame
  EXPECT_DOUBLE_EQ(f.rows[0].p[0], 1e-5);
  EXPECT_DOUBLE_EQ(f.rows[0].r, 2.5e-5);
  EXPECT_DOUBLE_EQ(f.rows[0].v[0], 0.5);
  EXPECT_EQ(f.rows[0].id, 4);
  EXPECT_EQ(f.rows[1].type, 2);
  std::string cut = text.substr(0, text.size() - 30);  // the last atom line cut off
  cut = cut.substr(0, cut.rfind('\n') + 1);
  EXPECT_NE(errorOf(tmp.write("cut.dump", cut)).find("the frame has 1 atoms, its header says 2"),
            std::string::npos);
}

// export -> load_particles -> export: the same CSV and LIGGGHTS lists, digit for digit.
TEST(ParticleFile, ExportLoadExportRoundTrips) {
  TempDir tmp("roundtrip");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string first = tmp.write("first.yaml", R"(nodes:
  gen:
    module: lattice
    params: {lattice: fcc, radius: 20 um, cells_x: 3, cells_y: 2, cells_z: 2, jitter: 50 %}
  export: {module: export, inputs: {bed: gen.particles},
           params: {vdb: false, hdf5: false, vti: false, vtp: false}}
)");
  ASSERT_EQ(WEXITSTATUS(std::system((bin + " run " + first + " --out " +
                                     (tmp.path() / "a").string() + " --log-level warn")
                                        .c_str())),
            0);
  for (const char* list : {"bed_particles.csv", "bed.liggghts"}) {
    const std::string second =
        tmp.write(std::string("second_") + list + ".yaml",
                  "nodes:\n  load: {module: load_particles, params: {file: " +
                      (tmp.path() / "a" / "export" / list).string() +
                      "}}\n  export: {module: export, inputs: {bed: load.particles},\n"
                      "           params: {vdb: false, hdf5: false, vti: false, vtp: false}}\n");
    const std::string out = (tmp.path() / (std::string("b_") + list)).string();
    ASSERT_EQ(WEXITSTATUS(std::system(
                  (bin + " run " + second + " --out " + out + " --log-level warn").c_str())),
              0)
        << list;
    EXPECT_EQ(slurp(out + "/export/bed_particles.csv"),
              slurp((tmp.path() / "a/export/bed_particles.csv").string()))
        << list;
    const YAML::Node j = YAML::LoadFile(out + "/metrics.json");
    EXPECT_EQ(j["metrics"]["load"]["body_count"]["value"].as<int>(), 3 * 2 * 2 * 4) << list;
  }
}

// The module's options: a material per type, a shift, a periodic wrap into the box and
// the box kept; an unknown material names the row.
TEST(ParticleFile, LoadParticlesMapsTypesShiftsWrapsAndKeepsTheBox) {
  TempDir tmp("loadopts");
  const std::string csv = tmp.write("p.csv",
                                    "x [um], y [um], z [um], r [um], type\n"
                                    "10, 10, 50, 5, 1\n"     // shifted to x = 110
                                    "95, 20, 50, 5, 2\n"     // x = 195: wrapped to 95
                                    "10, 20, 500, 5, 1\n");  // above the box: dropped
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  auto run = [&](const std::string& name, const std::string& materials, const std::string& list) {
    const std::string y = tmp.write(
        name + ".yaml",
        "nodes:\n  load:\n    module: load_particles\n    params:\n      file: " + list +
            "\n      type_materials: [{type: 1, material: PA12}, {type: 2, material: " + materials +
            "}]\n      shift: [100 um, 0 um, 0 um]\n      box_min: [0 um, 0 um, 0 um]\n"
            "      box_max: [100 um, 100 um, 200 um]\n      periodic_x: true\n"
            "  export: {module: export, inputs: {bed: load.particles},\n"
            "           params: {vdb: false, hdf5: false, vti: false, vtp: false, "
            "particle_units: um}}\n");
    return std::system((bin + " run " + y + " --out " + (tmp.path() / name).string() +
                        " --log-level error 2>" + (tmp.path() / (name + ".err")).string())
                           .c_str());
  };
  ASSERT_EQ(WEXITSTATUS(run("ok", "glass_fibre", csv)), 0);
  const YAML::Node j = YAML::LoadFile((tmp.path() / "ok/metrics.json").string());
  EXPECT_EQ(j["metrics"]["load"]["particles_read"]["value"].as<int>(), 3);
  EXPECT_EQ(j["metrics"]["load"]["body_count"]["value"].as<int>(), 2);
  const ParticleFile out =
      readParticleFile(tmp.path() / "ok/export/bed_particles.csv", ParticleFormat::kCsv, 1e-6);
  ASSERT_EQ(out.rows.size(), 2u);
  EXPECT_NEAR(out.rows[0].p[0], 10e-6, 1e-15);  // 10 + 100 wrapped into [0, 100)
  EXPECT_NEAR(out.rows[1].p[0], 95e-6, 1e-15);  // 95 + 100 wrapped
  EXPECT_NEAR(out.rows[1].p[2], 50e-6, 1e-15);
  // A type mapped to a material the run does not have is refused before the run, by the
  // pipeline's file, line and key (issue 19: it was found at run time, at the CSV's row).
  EXPECT_EQ(WEXITSTATUS(run("bad", "unobtainium", csv)), 2);
  EXPECT_NE(slurp((tmp.path() / "bad.err").string())
                .find("key 'material': unknown material 'unobtainium' (known: PA12, glass_fibre, "
                      "steel_316L; define others under 'materials')"),
            std::string::npos)
      << slurp((tmp.path() / "bad.err").string());
  // Two centres 2 um apart only across the periodic edge (x = 99 and, shifted and wrapped,
  // x = 101 -> 1): nearer than a radius through the image, bad input on `file`.
  const std::string edge = tmp.write("edge.csv",
                                     "x [um], y [um], z [um], r [um]\n"
                                     "-1, 10, 50, 5\n"   // shifted to 99
                                     "1, 10, 50, 5\n");  // shifted to 101, wrapped to 1
  EXPECT_EQ(WEXITSTATUS(run("edge", "glass_fibre", edge)), 2);
  EXPECT_NE(slurp((tmp.path() / "edge.err").string())
                .find("edge.csv:3: this particle's centre is 2 um from that of line 2's"),
            std::string::npos)
      << slurp((tmp.path() / "edge.err").string());
}

// A relative file path is taken next to the pipeline that names it (a sweep's values
// too), not from wherever the command runs; where no such file lies next to it, from the
// working folder as before.
TEST(ParticleFile, RelativePathsAreFoundNextToThePipeline) {
  TempDir tmp("relpaths");
  std::filesystem::create_directories(tmp.path() / "study" / "lists");
  for (const char* name : {"a.xyz", "b.xyz"})
    std::ofstream(tmp.path() / "study" / "lists" / name) << "1e-5 1e-5 5e-5 5e-6\n";
  std::ofstream(tmp.path() / "study" / "p.yaml")
      << "nodes:\n  load: {module: load_particles, params: {file: lists/a.xyz}}\n"
         "sweep:\n  mode: grid\n  parameters:\n    load.file: [lists/a.xyz, lists/b.xyz]\n";
  std::filesystem::create_directories(tmp.path() / "elsewhere");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  auto validate = [&](const std::string& folder, const std::string& pipeline) {
    return WEXITSTATUS(std::system(("cd " + (tmp.path() / folder).string() + " && " + bin +
                                    " validate " + pipeline + " > out.txt 2>&1")
                                       .c_str()));
  };
  EXPECT_EQ(validate("elsewhere", (tmp.path() / "study" / "p.yaml").string()), 0)
      << slurp((tmp.path() / "elsewhere" / "out.txt").string());
  // From the working folder where the pipeline's folder has no such file.
  std::filesystem::create_directories(tmp.path() / "here" / "lists");
  std::ofstream(tmp.path() / "here" / "lists" / "c.xyz") << "1e-5 1e-5 5e-5 5e-6\n";
  std::ofstream(tmp.path() / "study" / "q.yaml")
      << "nodes:\n  load: {module: load_particles, params: {file: lists/c.xyz}}\n";
  EXPECT_EQ(validate("here", (tmp.path() / "study" / "q.yaml").string()), 0)
      << slurp((tmp.path() / "here" / "out.txt").string());
  EXPECT_EQ(validate("elsewhere", (tmp.path() / "study" / "q.yaml").string()), 2);
  EXPECT_NE(slurp((tmp.path() / "elsewhere" / "out.txt").string())
                .find("key 'file': no particle file at 'lists/c.xyz'"),
            std::string::npos)
      << slurp((tmp.path() / "elsewhere" / "out.txt").string());
}

// What is wrong inside a particle list (a short row, a radius that is not positive, a
// material the run lacks) is bad input on the node's `file` key: the pipeline's file:line,
// the list's own file:line and what is wrong, exit 2, and what ran before kept.
TEST(ParticleFile, ABadRowInTheListIsBadInputOnTheFileKey) {
  TempDir tmp("badlist");
  const std::string bin = std::string(POWDERBED_BINARY_DIR) + "/bin/powderbed";
  const std::string pipeline = (tmp.path() / "p.yaml").string();
  std::ofstream(pipeline) << "nodes:\n  load: {module: load_particles, params: {file: l.xyz}}\n";
  auto run = [&](const std::string& list, const std::string& out) {
    std::ofstream(tmp.path() / "l.xyz") << list;
    const int rc = std::system((bin + " run " + pipeline + " --out " + (tmp.path() / out).string() +
                                " --log-level off 2> " + (tmp.path() / "err.txt").string())
                                   .c_str());
    EXPECT_TRUE(WIFEXITED(rc));
    return WEXITSTATUS(rc);
  };
  const std::string list = (tmp.path() / "l.xyz").string();
  const struct {
    const char* rows;
    std::string said;
  } cases[] = {
      {"1e-5 1e-5 5e-5 5e-6\n1e-5 2e-5 3e-5\n", ":2: expected 4 columns x y z r, found 3"},
      {"1e-5 1e-5 5e-5 -5e-6\n", ":1: radius -0.000005 m is not positive"},
      {"x,y,z,r,material\n1e-5,1e-5,5e-5,5e-6,unobtainium\n",
       ":2: material 'unobtainium' is not in the run's material table"},
      // A duplicated row, and a centre inside the smaller radius of a later particle.
      {"1e-5 1e-5 5e-5 5e-6\n4e-5 1e-5 5e-5 5e-6\n1e-5 1e-5 5e-5 5e-6\n",
       ":3: this particle's centre is 0 um from that of line 1's, less than the smaller radius "
       "(5 um): they overlap by 10 um"},
      {"1e-5 1e-5 5e-5 5e-6\n4e-5 1e-5 5e-5 2e-5\n4.3e-5 1e-5 5e-5 5e-6\n",
       ":3: this particle's centre is 3 um from that of line 2's, less than the smaller radius "
       "(5 um): they overlap by 22 um"},
  };
  int k = 0;
  for (const auto& c : cases) {
    EXPECT_EQ(run(c.rows, "run" + std::to_string(k++)), 2) << c.rows;
    const std::string err = slurp((tmp.path() / "err.txt").string());
    EXPECT_NE(err.find(pipeline + ":2:49: node 'load', key 'file': "), std::string::npos) << err;
    EXPECT_NE(err.find(c.said), std::string::npos) << err;
  }
  EXPECT_TRUE(std::filesystem::exists(tmp.path() / "run0" / "metrics.json"));
  EXPECT_EQ(run("1e-5 1e-5 5e-5 5e-6\n", "good"), 0) << slurp((tmp.path() / "err.txt").string());
}
