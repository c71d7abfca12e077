// `powderbed status RUN_DIR`: where a run or a sweep stands, from its run folder alone
// (the resume records, each case's metrics.json and the progress line its process keeps
// in resume/progress), for studies that run for days across stops and machines.
#include "run_status.hpp"

#include <algorithm>
#include <boost/program_options.hpp>
#include <chrono>
#include <fstream>
#include <map>
#include <sstream>

#include "cli_args.hpp"
#include "powderbed/cli.hpp"
#include "powderbed/config_tree.hpp"
#include "powderbed/pipeline.hpp"
#include "powderbed/runner.hpp"
#include "resume_records.hpp"
#include "sweep_expand.hpp"

namespace powderbed {

namespace {

namespace fs = std::filesystem;
namespace po = boost::program_options;

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A string member of metrics.json as written by metricsJson ("key": "text"); "" if none.
std::string jsonString(const std::string& text, const std::string& key) {
  const std::string k = "\"" + key + "\": \"";
  const auto at = text.find(k);
  if (at == std::string::npos) return "";
  std::string v;
  for (std::size_t i = at + k.size(); i < text.size() && text[i] != '"'; ++i) {
    if (text[i] == '\\' && i + 1 < text.size()) ++i;
    v += text[i];
  }
  return v;
}

std::string age(long long seconds) {
  if (seconds < 0) seconds = 0;
  if (seconds < 120) return std::to_string(seconds) + " s ago";
  if (seconds < 7200) return std::to_string(seconds / 60) + " min ago";
  if (seconds < 172800) return std::to_string(seconds / 3600) + " h ago";
  return std::to_string(seconds / 86400) + " days ago";
}

struct Progress {
  bool present = false;
  long long age_s = 0;
  std::string line;
};

Progress readProgress(const fs::path& dir) {
  Progress p;
  std::ifstream in(dir / "resume" / "progress");
  long long t = 0;
  if (!(in >> t)) return p;
  in.ignore(1);
  std::getline(in, p.line);
  if (p.line.empty()) return p;
  p.present = true;
  const long long now = std::chrono::duration_cast<std::chrono::seconds>(
                            std::chrono::system_clock::now().time_since_epoch())
                            .count();
  p.age_s = now - t;
  return p;
}

// A progress line this much older than its process writes it (every 5 s) is not live.
constexpr long long kLiveSeconds = 60;

struct State {
  std::string word;    // done, failed, running, waiting, interrupted, not begun
  std::string detail;  // the progress line or the failure's message
};

// One run folder (a single run or one case of a sweep). `held`: the lock of the folder
// the user named is held by a live process.
State stateOf(const fs::path& dir, bool held) {
  State s;
  if (!fs::is_directory(dir)) return {"not begun", ""};
  std::optional<RunResult> done;
  try {
    done = resume_detail::readRunRecord(dir);
  } catch (const std::exception& e) {
    return {"damaged", e.what()};
  }
  if (done) return {"done", ""};
  const std::string metrics = slurp(dir / "metrics.json");
  if (jsonString(metrics, "status") == "failed") return {"failed", jsonString(metrics, "message")};
  // The nodes that finished (their records), in name order.
  std::vector<std::string> nodes;
  std::error_code ec;
  for (fs::directory_iterator it(dir / "resume" / "nodes", ec), end; !ec && it != end;
       it.increment(ec))
    if (fs::is_regular_file(it->path() / "done.txt")) nodes.push_back(it->path().filename());
  std::sort(nodes.begin(), nodes.end());
  std::string finished;
  for (const auto& n : nodes)
    finished += (finished.empty() ? "" : ", ") + n;
  const Progress p = readProgress(dir);
  if (held && p.present && p.age_s <= kLiveSeconds) {
    s = {"running", p.line};
  } else {
    // Held, but no line in the last minute: begun in an earlier try and waiting for its
    // turn, waiting for a pile another case settles, or run by a build that writes none.
    s.word = held ? "waiting" : "interrupted";
    if (p.present) s.detail = "last: " + p.line + " (" + age(p.age_s) + ")";
  }
  if (!finished.empty()) s.detail += (s.detail.empty() ? "" : "; ") + ("finished: " + finished);
  return s;
}

}  // namespace

int cmdStatus(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  po::options_description opts("powderbed status RUN_DIR");
  opts.add_options()("help,h", "this text");
  std::string dir_text;
  const po::variables_map vm = cli_detail::parseArgs(args, opts, "dir", dir_text);
  if (vm.count("help")) {
    out << opts
        << "\nWhere a run or a sweep stands: each case done, running (with its "
           "progress line), interrupted, failed or not begun.\n";
    return kExitOk;
  }
  if (dir_text.empty()) {
    err << "powderbed status: missing the run folder\n" << opts << "\n";
    return kExitBadInput;
  }
  const fs::path dir = dir_text;
  Invocation inv;
  try {
    inv = readInvocation(dir);
  } catch (const RunFolderError& e) {
    err << "powderbed status: " << e.what() << "\n";
    return kExitBadInput;
  }
  // The cases, from the run's own copy of its pipeline (overrides applied) or its file.
  std::vector<SweepCase> cases;
  std::string name;
  try {
    std::error_code ec;
    const fs::path copy = pipelineCopyPath(dir, inv.file);
    const bool from_copy = fs::is_regular_file(copy, ec);
    ConfigNode root = loadConfigFile(from_copy ? copy.string() : inv.file);
    expandMaterialIncludes(root);
    if (!from_copy)
      for (const auto& set : inv.sets) {
        auto [key, value] = parseAssignment(set, "--set " + set);
        applyOverride(root, key, value, {"--set " + set, 0, 0});
      }
    const PipelineSpec spec = parsePipeline(root, inv.file);
    name = spec.name;
    std::vector<Diagnostic> errors;
    cases = expandSweepCases(spec, errors);
  } catch (const std::exception& e) {
    err << "powderbed status: " << dir.string() << ": its pipeline cannot be read (" << e.what()
        << ")\n";
    return kExitBadInput;
  }
  bool held = false;
  std::string holder;
  try {
    RunFolderLock::checkFree(dir);
  } catch (const RunFolderError& e) {
    held = true;
    holder = e.what();
  }
  const std::string word = slurp(runStatusPath(dir));
  const std::string last = word.substr(0, word.find('\n'));
  out << dir.string() << ": " << (cases.empty() ? "run" : "sweep") << " " << name;
  if (held) {
    const auto at = holder.find("in use by ");
    out << ", in use by "
        << (at == std::string::npos ? std::string("a process")
                                    : holder.substr(at + 10, holder.find(';', at) - at - 10));
  } else if (!last.empty()) {
    out << ", last try " << last;
  }
  out << "\n";
  if (cases.empty()) {
    const State s = stateOf(dir, held);
    out << "  " << s.word << (s.detail.empty() ? "" : ": " + s.detail) << "\n";
    return kExitOk;
  }
  std::map<std::string, int> counts;
  std::size_t width = 0;
  for (const auto& c : cases)
    width = std::max(width, c.name.size());
  for (const auto& c : cases) {
    const State s = stateOf(dir / c.name, held);
    ++counts[s.word];
    std::string values;
    for (const auto& [k, v] : c.values)
      values += (values.empty() ? "" : " ") + k + "=" + v;
    out << "  " << c.name << std::string(width - c.name.size() + 2, ' ') << s.word
        << std::string(s.word.size() < 12 ? 12 - s.word.size() : 1, ' ') << values
        << (s.detail.empty() ? "" : "\n    " + s.detail) << "\n";
  }
  out << cases.size() << (cases.size() == 1 ? " case:" : " cases:");
  bool first = true;
  for (const char* w :
       {"done", "running", "waiting", "interrupted", "failed", "damaged", "not begun"}) {
    const auto it = counts.find(w);
    if (it == counts.end()) continue;
    out << (first ? " " : ", ") << it->second << " " << w;
    first = false;
  }
  out << "\n";
  return kExitOk;
}

}  // namespace powderbed
