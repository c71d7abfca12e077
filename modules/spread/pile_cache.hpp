// The settled pile of a spread, kept for the cases of a run that share its powder and its
// settle (every H and every v of the spec's studies settle the same pile): in the run's
// cache folder (a sweep's is shared by its cases) as pile_<key>.h5, a bed file with the
// engine's state, and pile_<key>.csv, the series rows of the settle. The key hashes the
// bodies as they enter the engine, bit for bit, and a text of everything else that shapes
// the settle, so a case that reuses a pile goes on exactly as if it had settled it.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "powderbed/materials.hpp"
#include "powderbed/products.hpp"

namespace powderbed {

/// 16 hex digits: FNV-1a over every array of `bodies` and over `config`.
std::string pileKey(const BodyStore& bodies, const std::string& config);

struct CachedPile {
  BedProduct bed;
  std::vector<std::vector<double>> rows;  // the series rows of the settle, in order
  // How long the settle took (s) and whether it came to rest before settle_max (1, or 0
  // where it was cut there); -1 for a pile kept before they were.
  double settle_time = -1.0, settled = -1.0;
};

/// The pile under `key` in `dir`, if there is a complete one.
bool findPile(const std::filesystem::path& dir, const std::string& key, MaterialTable& materials,
              CachedPile& out);
/// Keeps `bed` (with its engine state), `rows` and the settle's time and outcome under
/// `key`; the bed file goes last, so a pile is found only once both are whole.
void storePile(const std::filesystem::path& dir, const std::string& key, const BedProduct& bed,
               const std::vector<std::vector<double>>& rows, double settle_time, bool settled,
               const MaterialTable& materials);

/// While one case settles a pile, the others of a sweep that need the same one wait for
/// it instead of settling it too: a lock file pile_<key>.lock holding the owner's pid,
/// taken with O_EXCL and removed when the owner is done (or has failed). A lock left by a
/// process that no longer runs is taken over.
class PileLock {
 public:
  PileLock(std::filesystem::path dir, const std::string& key);
  ~PileLock();
  PileLock(const PileLock&) = delete;
  PileLock& operator=(const PileLock&) = delete;
  /// Takes the lock, or waits until whoever holds it lets go; `stop` is polled while
  /// waiting (an interrupt ends the wait). True once this case holds the lock.
  bool acquire(const std::function<bool()>& stop);

 private:
  std::filesystem::path file_;
  bool held_ = false;
};

}  // namespace powderbed
