// Files a run writes, written whole or not at all: through a temporary name, flushed
// to the disk and renamed, so that a full disk or a kill mid-write never leaves a
// truncated file under the real name (nor a 0-byte metrics.json after hours of work).
#pragma once

#include <filesystem>
#include <sstream>
#include <string>

namespace powderbed {

/// Writes `bytes` to `path` through `path.part`, fsync'd and renamed. On failure the
/// partial file is removed, whatever was at `path` before is left as it was, and a
/// std::runtime_error names the file and the system's reason ("No space left on device").
void writeFileAtomically(const std::filesystem::path& path, const std::string& bytes);

/// A text file built in memory and written with writeFileAtomically by commit(). Without
/// commit() (an exception on the way) nothing is written.
class OutputFile : public std::ostringstream {
 public:
  explicit OutputFile(std::filesystem::path path) : path_(std::move(path)) {}
  void commit() { writeFileAtomically(path_, str()); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace powderbed
