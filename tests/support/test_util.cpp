#include "test_util.hpp"

#include <unistd.h>

#include <fstream>
#include <random>
#include <sstream>

#include "powderbed/cli.hpp"

namespace powderbed::testing {

TempDir::TempDir(const std::string& tag) {
  std::random_device rd;
  path_ = std::filesystem::temp_directory_path() /
          ("powderbed-" + tag + "-" + std::to_string(getpid()) + "-" + std::to_string(rd()));
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string TempDir::write(const std::string& name, const std::string& text) const {
  const auto p = path_ / name;
  std::ofstream(p) << text;
  return p.string();
}

PipelineSpec pipelineFromText(const std::string& text, const std::string& file) {
  return parsePipeline(parseConfigText(text, file), file);
}

std::string readFile(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int runCliWith(const ModuleRegistry& registry, std::vector<std::string> args,
               std::ostringstream& out, std::ostringstream& err) {
  args.insert(args.begin(), "powderbed");
  std::vector<const char*> argv;
  for (const auto& a : args)
    argv.push_back(a.c_str());
  out.str("");
  err.str("");
  return runCli(static_cast<int>(argv.size()), argv.data(), registry, out, err);
}

}  // namespace powderbed::testing
