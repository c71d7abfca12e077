// Bed files: a bed snapshot (bodies, clump members, fibres and bonds, contacts, walls,
// materials) in one HDF5 file, SI units. The layout is in docs/bed-file.md. Any module
// reads and writes beds through this API; the `load_bed` module puts a saved bed on the
// graph (restart, or the input of an analysis run).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "powderbed/materials.hpp"
#include "powderbed/module.hpp"
#include "powderbed/products.hpp"

namespace powderbed {

/// What a module keeps beside a bed in the same file (a checkpoint's loop state: its
/// phase, counters and time-series rows), group `extra`: named texts and named arrays of
/// doubles, in order.
struct BedExtra {
  std::vector<std::pair<std::string, std::string>> texts;
  std::vector<std::pair<std::string, std::vector<double>>> numbers;
  const std::string* text(const std::string& name) const;
  const std::vector<double>* values(const std::string& name) const;
};

/// Writes `bed` to `path` (replacing it: through a temporary file renamed into place, so
/// a kill during the write leaves the previous file). Material ids are stored with their
/// names and properties from `materials`. `extra`, if given, goes in group `extra`, and
/// the file is flushed to the disk before the rename. Throws std::runtime_error naming
/// the file.
void writeBedFile(const BedProduct& bed, const MaterialTable& materials, const std::string& path,
                  const BedExtra* extra = nullptr);

/// Reads a bed file. Its materials are matched by name in `materials` (added when
/// absent) and body material ids remapped. `extra`, if given, gets group `extra` (empty
/// when the file has none). Throws std::runtime_error naming the file and what is wrong.
/// Checks that `path` is a bed file this build reads (format, version, the groups every
/// bed has) without reading its bodies: what `validate` can know. Throws
/// std::runtime_error naming the file.
void checkBedFileHeader(const std::string& path);
BedProduct readBedFile(const std::string& path, MaterialTable& materials,
                       BedExtra* extra = nullptr);

/// The codecs for `--resume` (ModuleRegistry::addProductCodec): beds and particles as
/// bed files.
void registerBedCodecs(ModuleRegistry& registry);

}  // namespace powderbed
