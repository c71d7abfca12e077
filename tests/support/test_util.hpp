#pragma once

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "powderbed/config_tree.hpp"
#include "powderbed/module.hpp"
#include "powderbed/pipeline.hpp"

namespace powderbed::testing {

/// A fresh empty folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  explicit TempDir(const std::string& tag);
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  /// Writes `text` to path()/name and returns the full path.
  std::string write(const std::string& name, const std::string& text) const;

 private:
  std::filesystem::path path_;
};

/// Parses pipeline text named `file` (throws ConfigError).
PipelineSpec pipelineFromText(const std::string& text, const std::string& file = "test.yaml");
std::string readFile(const std::filesystem::path& p);

/// Runs `powderbed ARGS...` in-process with `registry`; `out` and `err` are cleared first.
int runCliWith(const ModuleRegistry& registry, std::vector<std::string> args,
               std::ostringstream& out, std::ostringstream& err);

}  // namespace powderbed::testing
