#include "resume_records.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <fstream>

namespace powderbed {
namespace resume_detail {
namespace {

namespace fs = std::filesystem;

// A node path as a folder name: letters, digits, '_', '-' and '.' stay; the rest as %XX.
std::string folderName(const std::string& path) {
  std::string out;
  for (unsigned char c : path) {
    if (std::isalnum(c) || c == '_' || c == '-' || c == '.') {
      out += static_cast<char>(c);
    } else {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", c);
      out += buf;
    }
  }
  return out;
}

fs::path nodeFolder(const fs::path& run_dir, const std::string& node_path) {
  return run_dir / "resume" / "nodes" / folderName(node_path);
}

// The lines between the magic first line and "# end"; nullopt if the file is absent.
std::optional<std::vector<std::string>> readRecord(const fs::path& p, const std::string& magic) {
  std::error_code ec;
  if (!fs::exists(p, ec)) return std::nullopt;
  std::ifstream in(p, std::ios::binary);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);)
    lines.push_back(l);
  if (lines.empty() || lines.front() != magic)
    throw CheckpointError(
        p.string() + " is not a powderbed resume record (its first line is not '" + magic + "')");
  if (lines.back() != "# end")
    throw CheckpointError(p.string() + " is truncated (it has no end line)");
  lines.pop_back();
  lines.erase(lines.begin());
  return lines;
}

double parse(const std::string& s, const fs::path& p) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0')
    throw CheckpointError(p.string() + " is damaged: '" + s + "' is not a number");
  return v;
}

std::string metricLine(const RecordedMetric& m) {
  return m.node + "\t" + std::to_string(m.iteration) + "\t" + m.metric.name + "\t" + m.metric.unit +
         "\t" + exactNumber(m.metric.value);
}

RecordedMetric parseMetric(const std::vector<std::string>& f, std::size_t at, const fs::path& p) {
  if (f.size() != at + 5) throw CheckpointError(p.string() + " is damaged: a metric line is cut");
  RecordedMetric m;
  m.node = f[at];
  m.iteration = static_cast<int>(parse(f[at + 1], p));
  m.metric = {f[at + 2], parse(f[at + 4], p), f[at + 3]};
  return m;
}

}  // namespace

std::vector<std::string> splitTabs(const std::string& line) {
  std::vector<std::string> out(1);
  for (char c : line) {
    if (c == '\t')
      out.emplace_back();
    else
      out.back() += c;
  }
  return out;
}

std::string exactNumber(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

bool writeNodeRecord(const fs::path& run_dir, const std::string& node_path,
                     const ModuleRegistry& registry, const MaterialTable& materials,
                     const std::map<std::string, std::shared_ptr<const Product>>& outputs,
                     const std::vector<RecordedMetric>& metrics, double wall_s) {
  for (const auto& [port, p] : outputs)
    if (!p || !registry.productCodec(p->typeName())) return false;
  const fs::path dir = nodeFolder(run_dir, node_path);
  fs::create_directories(dir);
  std::string t =
      "# powderbed node record\nnode\t" + node_path + "\nwall\t" + exactNumber(wall_s) + "\n";
  for (const auto& [port, p] : outputs) {
    const ProductCodec* c = registry.productCodec(p->typeName());
    const std::string file = folderName(port) + c->extension;
    c->save(*p, materials, dir / file);
    t += "output\t" + port + "\t" + p->typeName() + "\t" + file + "\n";
  }
  for (const auto& m : metrics)
    t += "metric\t" + metricLine(m) + "\n";
  writeFileAtomically(dir / "done.txt", t + "# end\n");
  return true;
}

std::optional<NodeRecord> readNodeRecord(const fs::path& run_dir, const std::string& node_path) {
  const fs::path dir = nodeFolder(run_dir, node_path);
  const fs::path p = dir / "done.txt";
  const auto lines = readRecord(p, "# powderbed node record");
  if (!lines) return std::nullopt;
  NodeRecord r;
  bool named = false;
  for (const auto& l : *lines) {
    const auto f = splitTabs(l);
    if (f[0] == "node" && f.size() == 2) {
      if (f[1] != node_path)
        throw CheckpointError(p.string() + " belongs to node '" + f[1] + "', not '" + node_path +
                              "'");
      named = true;
    } else if (f[0] == "wall" && f.size() == 2) {
      r.wall_s = parse(f[1], p);
    } else if (f[0] == "output" && f.size() == 4) {
      r.outputs.push_back({f[1], f[2], dir / f[3]});
    } else if (f[0] == "metric") {
      r.metrics.push_back(parseMetric(f, 1, p));
    } else {
      throw CheckpointError(p.string() + " is damaged: a line starts with '" + f[0] + "'");
    }
  }
  if (!named) throw CheckpointError(p.string() + " is damaged: it names no node");
  return r;
}

void writeRunRecord(const fs::path& run_dir, const RunResult& r) {
  fs::create_directories(run_dir / "resume");
  std::string t = "# powderbed run record\nstatus\tok\n";
  if (!r.commit.empty()) t += "commit\t" + r.commit + "\n";
  for (const auto& m : r.metrics)
    t += "metric\t" + metricLine(m) + "\n";
  for (const auto& [node, s] : r.wall_times)
    t += "wall\t" + node + "\t" + exactNumber(s) + "\n";
  writeFileAtomically(run_dir / "resume" / "result.txt", t + "# end\n");
}

std::optional<RunResult> readRunRecord(const fs::path& run_dir) {
  const fs::path p = run_dir / "resume" / "result.txt";
  const auto lines = readRecord(p, "# powderbed run record");
  if (!lines) return std::nullopt;
  RunResult r;
  for (const auto& l : *lines) {
    const auto f = splitTabs(l);
    if (f[0] == "status" && f.size() == 2 && f[1] == "ok") continue;
    if (f[0] == "commit" && f.size() == 2) {
      r.commit = f[1];
    } else if (f[0] == "metric") {
      r.metrics.push_back(parseMetric(f, 1, p));
    } else if (f[0] == "wall" && f.size() == 3) {
      r.wall_times.emplace_back(f[1], parse(f[2], p));
    } else {
      throw CheckpointError(p.string() + " is damaged: a line starts with '" + f[0] + "'");
    }
  }
  return r;
}

std::string encodeResult(const RunResult& r) {
  const char* status = r.status == RunResult::Status::kOk       ? "ok"
                       : r.status == RunResult::Status::kFailed ? "failed"
                                                                : "interrupted";
  std::string t = std::string("status\t") + status + "\t" + (r.bad_input ? "1" : "0") + "\n";
  std::string msg = r.message;
  for (char& c : msg)
    if (c == '\n' || c == '\t') c = ' ';
  t += "message\t" + msg + "\n";
  if (!r.commit.empty()) t += "commit\t" + r.commit + "\n";
  for (const auto& m : r.metrics)
    t += "metric\t" + metricLine(m) + "\n";
  for (const auto& [node, s] : r.wall_times)
    t += "wall\t" + node + "\t" + exactNumber(s) + "\n";
  return t;
}

RunResult decodeResult(const std::string& text) {
  RunResult r;
  const fs::path p = "(a rank's result)";
  std::string line;
  for (std::size_t at = 0; at < text.size();) {
    const std::size_t nl = text.find('\n', at);
    line = text.substr(at, nl == std::string::npos ? std::string::npos : nl - at);
    at = nl == std::string::npos ? text.size() : nl + 1;
    const auto f = splitTabs(line);
    if (f[0] == "status" && f.size() == 3) {
      r.status = f[1] == "ok"       ? RunResult::Status::kOk
                 : f[1] == "failed" ? RunResult::Status::kFailed
                                    : RunResult::Status::kInterrupted;
      r.bad_input = f[2] == "1";
    } else if (f[0] == "message" && f.size() == 2) {
      r.message = f[1];
    } else if (f[0] == "commit" && f.size() == 2) {
      r.commit = f[1];
    } else if (f[0] == "metric") {
      r.metrics.push_back(parseMetric(f, 1, p));
    } else if (f[0] == "wall" && f.size() == 3) {
      r.wall_times.emplace_back(f[1], parse(f[2], p));
    } else if (!line.empty()) {
      throw std::runtime_error("a rank's result has a line starting with '" + f[0] + "'");
    }
  }
  return r;
}

}  // namespace resume_detail

void writeInvocation(const std::filesystem::path& run_dir, const Invocation& inv) {
  std::filesystem::create_directories(run_dir / "resume");
  std::string t = "# powderbed invocation\nfile\t" + inv.file + "\n";
  for (const auto& s : inv.sets)
    t += "set\t" + s + "\n";
  if (inv.seed) t += "seed\t" + std::to_string(*inv.seed) + "\n";
  t += "config\t" + inv.config_hash + "\n";
  if (!inv.cache_dir.empty()) t += "cache\t" + inv.cache_dir + "\n";
  resume_detail::writeFileAtomically(run_dir / "resume" / "invocation.txt", t + "# end\n");
}

std::filesystem::path pipelineCopyPath(const std::filesystem::path& run_dir,
                                       const std::string& pipeline_file) {
  return run_dir / "resume" / "pipeline" / std::filesystem::path(pipeline_file).filename();
}

void writePipelineCopy(const std::filesystem::path& run_dir, const std::string& pipeline_file,
                       const std::string& yaml) {
  const auto p = pipelineCopyPath(run_dir, pipeline_file);
  std::filesystem::create_directories(p.parent_path());
  resume_detail::writeFileAtomically(
      p,
      "# The pipeline as this run loaded it (--set and --seed applied, materials includes\n"
      "# expanded). `powderbed run --resume` reads it when " +
          pipeline_file + "\n# is gone, so that the run folder can be moved.\n" + yaml);
}

namespace {
// Opens <dir>/resume/lock and tries the lock; the fd (>= 0) on success, -1 when another
// process holds it (`holder` then says which).
int tryLock(const std::filesystem::path& dir, bool create, std::string& holder) {
  const std::filesystem::path p = dir / "resume" / "lock";
  if (create) std::filesystem::create_directories(p.parent_path());
  const int fd = ::open(p.c_str(), (create ? O_CREAT : 0) | O_RDWR | O_CLOEXEC, 0644);
  if (fd < 0) return -2;  // no lock file: nobody holds it
  if (::flock(fd, LOCK_EX | LOCK_NB) == 0) return fd;
  char buf[64] = {0};
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  holder = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string("another process");
  while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' '))
    holder.pop_back();
  ::close(fd);
  return -1;
}

std::string inUse(const std::filesystem::path& dir, const std::string& holder) {
  return "run folder " + dir.string() + " is in use by " + holder +
         "; wait for it to end, or stop it first (a resume goes on from where it stops)";
}
}  // namespace

RunFolderLock::RunFolderLock(const std::filesystem::path& dir) {
  std::string holder;
  fd_ = tryLock(dir, true, holder);
  if (fd_ == -1) throw RunFolderError(inUse(dir, holder));
  if (fd_ < 0) throw RunFolderError("cannot create " + (dir / "resume" / "lock").string());
  const std::string me = "process " + std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, me.data(), me.size(), 0) < 0) {
    // The lock holds without the note of who holds it.
  }
}

RunFolderLock::~RunFolderLock() {
  if (fd_ >= 0) ::close(fd_);
}

void RunFolderLock::checkFree(const std::filesystem::path& dir) {
  std::string holder;
  const int fd = tryLock(dir, false, holder);
  if (fd == -1) throw RunFolderError(inUse(dir, holder));
  if (fd >= 0) ::close(fd);
}

void writeRunStatus(const std::filesystem::path& run_dir, RunResult::Status status) {
  std::filesystem::create_directories(run_dir / "resume");
  const char* word = status == RunResult::Status::kOk       ? "ok\n"
                     : status == RunResult::Status::kFailed ? "failed\n"
                                                            : "interrupted\n";
  resume_detail::writeFileAtomically(runStatusPath(run_dir), word);
}

std::filesystem::path runStatusPath(const std::filesystem::path& run_dir) {
  return run_dir / "resume" / "status";
}

Invocation readInvocation(const std::filesystem::path& run_dir) {
  const std::filesystem::path p = run_dir / "resume" / "invocation.txt";
  std::optional<std::vector<std::string>> lines;
  try {
    lines = resume_detail::readRecord(p, "# powderbed invocation");
  } catch (const CheckpointError& e) {
    throw RunFolderError(e.what());
  }
  if (!lines)
    throw RunFolderError(run_dir.string() + " holds no run that can be resumed (no " + p.string() +
                         "; a run started by an older powderbed cannot be resumed)");
  Invocation inv;
  for (const auto& l : *lines) {
    const auto f = resume_detail::splitTabs(l);
    if (f[0] == "file" && f.size() == 2) {
      inv.file = f[1];
    } else if (f[0] == "set" && f.size() >= 2) {
      std::string s = f[1];
      for (std::size_t k = 2; k < f.size(); ++k)
        s += "\t" + f[k];
      inv.sets.push_back(s);
    } else if (f[0] == "seed" && f.size() == 2) {
      inv.seed = std::strtoull(f[1].c_str(), nullptr, 10);
    } else if (f[0] == "config" && f.size() == 2) {
      inv.config_hash = f[1];
    } else if (f[0] == "cache" && f.size() == 2) {
      inv.cache_dir = f[1];
    } else {
      throw RunFolderError(p.string() + " is damaged: a line starts with '" + f[0] + "'");
    }
  }
  if (inv.file.empty()) throw RunFolderError(p.string() + " is damaged: it names no pipeline file");
  return inv;
}

}  // namespace powderbed
