// The `load_bed` module: a saved bed file (HDF5, bed_io) onto the graph.
#include <filesystem>

#include "bed_io/bed_io.hpp"
#include "load_bed/load_bed.hpp"
#include "powderbed/param_table.hpp"

namespace powderbed {

namespace {

class LoadBedModule final : public Module {
 public:
  explicit LoadBedModule(std::string file) : file_(std::move(file)) {}
  void run(RunContext& ctx, PortData& io) override {
    auto bed = std::make_shared<BedProduct>(readBedFile(file_, ctx.materials()));
    ctx.info("read " + std::to_string(bed->bodies.size()) + " bodies, " +
             std::to_string(bed->contacts.size()) +
             " contacts at t = " + std::to_string(bed->time) + " s from " + file_);
    ctx.metric("body_count", static_cast<double>(bed->bodies.size()), "1");
    io.setOutput("bed", bed);
  }

 private:
  std::string file_;
};

}  // namespace

void registerLoadBedModule(ModuleRegistry& registry) {
  ModuleInfo m;
  m.name = "load_bed";
  m.summary = "reads a saved bed file (HDF5) onto the graph: restarts, analysis of old runs";
  m.outputs = {{"bed", {product::kBed}, true, "the saved bed"}};
  struct Settings {
    std::string file;
  };
  ParamTable<Settings> t;
  t.addWith(param::string("file",
                          "bed file written by powderbed (e.g. a dem node's bed_final.h5); a "
                          "relative path from the pipeline file's folder, else from the "
                          "working folder"),
            [](Settings& s, const Params& p, const std::string& name) {
              s.file = p.string(name).empty() ? std::string() : inputPath(p, name).string();
            });
  t.check([](const Settings& s) {
    if (s.file.empty()) throw ParamError("file", "give the bed file to read");
    if (!std::filesystem::is_regular_file(s.file))
      throw ParamError("file", "no bed file at '" + s.file + "'");
    // Its header now, so that validate refuses what is not a bed this build reads.
    try {
      checkBedFileHeader(s.file);
    } catch (const std::exception& e) {
      throw ParamError("file", e.what());
    }
  });
  m.params = t.specs();
  m.make = [t](const Params& p) -> std::unique_ptr<Module> {
    return std::make_unique<LoadBedModule>(t.read(p).file);
  };
  registry.add(std::move(m));
}

}  // namespace powderbed
