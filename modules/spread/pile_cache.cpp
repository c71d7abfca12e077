#include "pile_cache.hpp"

#include "powderbed/output_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include "bed_io/bed_io.hpp"

namespace powderbed {
namespace {

struct Fnv {
  std::uint64_t h = 1469598103934665603ULL;
  void bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= c[i];
      h *= 1099511628211ULL;
    }
  }
  template <class T>
  void array(const std::vector<T>& v) {
    const std::uint64_t n = v.size();
    bytes(&n, sizeof n);
    if (!v.empty()) bytes(v.data(), v.size() * sizeof(T));
  }
};

}  // namespace

std::string pileKey(const BodyStore& b, const std::string& config) {
  Fnv f;
  f.array(b.id);
  f.array(b.kind);
  f.array(b.material);
  f.array(b.flags);
  for (const auto* v : {&b.px,        &b.py,       &b.pz,           &b.vx,
                        &b.vy,        &b.vz,       &b.wx,           &b.wy,
                        &b.wz,        &b.qw,       &b.qx,           &b.qy,
                        &b.qz,        &b.mass,     &b.ix,           &b.iy,
                        &b.iz,        &b.radius,   &b.member_ox,    &b.member_oy,
                        &b.member_oz, &b.member_r, &b.fibre_radius, &b.bond_rest_length})
    f.array(*v);
  for (const auto* v :
       {&b.member_first, &b.member_count, &b.fibre, &b.member_body, &b.fibre_first_bond,
        &b.fibre_bond_count, &b.fibre_material, &b.bond_a, &b.bond_b, &b.bond_fibre})
    f.array(*v);
  f.array(b.fibre_id);
  f.bytes(config.data(), config.size());
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(f.h));
  return buf;
}

bool findPile(const std::filesystem::path& dir, const std::string& key, MaterialTable& materials,
              CachedPile& out) {
  const auto h5 = dir / ("pile_" + key + ".h5"), csv = dir / ("pile_" + key + ".csv");
  if (!std::filesystem::is_regular_file(h5) || !std::filesystem::is_regular_file(csv)) return false;
  out.bed = readBedFile(h5.string(), materials);
  if (!out.bed.engine_state) return false;
  std::ifstream in(csv);
  out.rows.clear();
  out.settle_time = out.settled = -1.0;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("# settle_time ", 0) == 0) {
      std::istringstream ls(line.substr(14));
      std::string word;
      if (!(ls >> out.settle_time >> word >> out.settled) || word != "settled")
        out.settle_time = out.settled = -1.0;
      continue;
    }
    if (line.empty() || line[0] == '#') continue;
    std::vector<double> row;
    std::istringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');)
      row.push_back(std::stod(cell));
    out.rows.push_back(std::move(row));
  }
  return !out.rows.empty();
}

void storePile(const std::filesystem::path& dir, const std::string& key, const BedProduct& bed,
               const std::vector<std::vector<double>>& rows, double settle_time, bool settled,
               const MaterialTable& materials) {
  std::filesystem::create_directories(dir);
  const auto csv = dir / ("pile_" + key + ".csv");
  {
    OutputFile out(csv);
    out << "# the series rows of the settled pile pile_" << key << ".h5 (%.17g)\n";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", settle_time);
    out << "# settle_time " << buf << " settled " << (settled ? 1 : 0) << "\n";
    for (const auto& row : rows) {
      for (std::size_t k = 0; k < row.size(); ++k) {
        std::snprintf(buf, sizeof buf, "%.17g", row[k]);
        out << (k ? "," : "") << buf;
      }
      out << "\n";
    }
    out.commit();
  }
  writeBedFile(bed, materials, (dir / ("pile_" + key + ".h5")).string());
}

PileLock::PileLock(std::filesystem::path dir, const std::string& key)
    : file_(dir / ("pile_" + key + ".lock")) {}

PileLock::~PileLock() {
  if (held_) {
    std::error_code ec;
    std::filesystem::remove(file_, ec);
  }
}

bool PileLock::acquire(const std::function<bool()>& stop) {
  std::filesystem::create_directories(file_.parent_path());
  while (!stop()) {
    const int fd = ::open(file_.c_str(), O_CREAT | O_EXCL | O_WRONLY, 0644);
    if (fd >= 0) {
      const std::string pid = std::to_string(::getpid()) + "\n";
      // Without the pid (a failed write) the lock only never counts as stale.
      [[maybe_unused]] const auto n = ::write(fd, pid.data(), pid.size());
      ::close(fd);
      held_ = true;
      return true;
    }
    // Held: by a live process (this one's other cases included), wait; else take it over.
    long owner = 0;
    {
      std::ifstream in(file_);
      in >> owner;
    }
    if (owner > 0 && ::kill(static_cast<pid_t>(owner), 0) != 0 && errno == ESRCH) {
      std::error_code ec;
      std::filesystem::remove(file_, ec);
      continue;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return false;
}

}  // namespace powderbed
