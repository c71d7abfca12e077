// Particle lists from elsewhere (a LIGGGHTS or YADE bed, a CT-scanned powder, a
// colleague's CSV) as spheres: a CSV with a header (`x [um], y [um], z [um], r [um]`,
// optional `vx, vy, vz [m/s]`, `id`, `type`, `material`), a LIGGGHTS `dump custom` file
// (`ITEM: ATOMS id type x y z radius ...` in any column order, its last frame), or the
// plain `x y z r` text of ../shared/data/bed16k.xyz. Every bad row is named by file:line.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace powderbed {

struct ParticleRow {
  std::array<double, 3> p{}, v{};  // m, m/s
  double r = 0.0;                  // m
  std::int64_t id = -1;            // -1: none given
  int type = 1;                    // LIGGGHTS atom type, CSV `type`
  std::string material;            // CSV `material` (empty: none given)
  int line = 0;                    // where it came from
};

enum class ParticleFormat { kAuto, kCsv, kLiggghts, kXyz };

struct ParticleFile {
  std::vector<ParticleRow> rows;
  ParticleFormat format = ParticleFormat::kAuto;  // what was read
};

/// Reads `file`. `scale` (m per file unit) applies where the file names no unit: the
/// xyz text, a CSV column without brackets, and a LIGGGHTS dump (SI in LIGGGHTS'
/// granular units: 1). Throws std::runtime_error "file:line: what is wrong".
ParticleFile readParticleFile(const std::filesystem::path& file, ParticleFormat format,
                              double scale = 1.0);

const char* formatName(ParticleFormat f);

}  // namespace powderbed
