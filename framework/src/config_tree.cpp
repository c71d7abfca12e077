#include "powderbed/config_tree.hpp"

#include <yaml-cpp/yaml.h>
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include <fstream>
#include <sstream>
#include <unordered_map>

namespace powderbed {

std::string SourceMark::str() const {
  std::string s = file.empty() ? "<input>" : file;
  if (line > 0) s += ":" + std::to_string(line) + ":" + std::to_string(column);
  return s;
}

namespace {
// A message that quotes what the file said can quote a megabyte: runs of more than 240
// characters without a space (longer than any path) are cut to their first 60 and their
// length. The file, line and column before the message are never cut.
std::string cutLongRuns(const std::string& text) {
  std::string out;
  std::size_t i = 0;
  while (i < text.size()) {
    const std::size_t end = std::min(text.find_first_of(" \n", i), text.size());
    if (end - i > 240)
      out += text.substr(i, 60) + "...(" + std::to_string(end - i) + " characters)";
    else
      out.append(text, i, end - i);
    if (end < text.size()) out += text[end];
    i = end + 1;
  }
  return out;
}
}  // namespace

std::string Diagnostic::str() const {
  std::string s = mark.str() + ": ";
  if (!node.empty()) s += "node '" + node + "'" + (key.empty() ? ": " : ", ");
  if (!key.empty()) s += "key '" + key + "': ";
  return s + cutLongRuns(message);
}

namespace {
std::string joinDiagnostics(const std::vector<Diagnostic>& d) {
  std::string s;
  for (std::size_t i = 0; i < d.size(); ++i)
    s += (i ? "\n" : "") + d[i].str();
  return s;
}
}  // namespace

namespace {
// Leaves out the diagnostics that only repeat a required variable's missing value: every
// "unknown variable 'x'" where the list also says that x has no value in the file.
std::vector<Diagnostic>& dropFollowOns(std::vector<Diagnostic>& d) {
  std::vector<std::string> quoted;
  for (const Diagnostic& x : d)
    if (!x.key.empty() && std::string_view(x.message).substr(0, kRequiredVariableMessage.size()) ==
                              kRequiredVariableMessage)
      quoted.push_back("unknown variable '" + x.key + "'");
  if (quoted.empty()) return d;
  d.erase(std::remove_if(d.begin(), d.end(),
                         [&](const Diagnostic& x) {
                           return std::any_of(quoted.begin(), quoted.end(), [&](const auto& q) {
                             return x.message.find(q) != std::string::npos;
                           });
                         }),
          d.end());
  return d;
}
}  // namespace

ConfigError::ConfigError(std::vector<Diagnostic> diagnostics)
    : std::runtime_error(joinDiagnostics(dropFollowOns(diagnostics))),
      diagnostics_(std::move(diagnostics)) {}

namespace {
std::vector<Diagnostic> one(SourceMark mark, std::string node, std::string key,
                            std::string message) {
  std::vector<Diagnostic> v(1);
  v[0].mark = std::move(mark);
  v[0].node = std::move(node);
  v[0].key = std::move(key);
  v[0].message = std::move(message);
  return v;
}
}  // namespace

ConfigError::ConfigError(SourceMark mark, std::string node, std::string key, std::string message)
    : ConfigError(one(std::move(mark), std::move(node), std::move(key), std::move(message))) {}

ConfigNode ConfigNode::scalar(std::string text, SourceMark mark) {
  ConfigNode n;
  n.kind_ = Kind::kScalar;
  n.text_ = std::move(text);
  n.mark_ = std::move(mark);
  return n;
}
ConfigNode ConfigNode::map(SourceMark mark) {
  ConfigNode n;
  n.kind_ = Kind::kMap;
  n.mark_ = std::move(mark);
  return n;
}
ConfigNode ConfigNode::sequence(SourceMark mark) {
  ConfigNode n;
  n.kind_ = Kind::kSequence;
  n.mark_ = std::move(mark);
  return n;
}

const ConfigNode::Entry* ConfigNode::findEntry(const std::string& key) const {
  for (const auto& e : entries_)
    if (e.key == key) return &e;
  return nullptr;
}
const ConfigNode* ConfigNode::find(const std::string& key) const {
  const Entry* e = findEntry(key);
  return e ? &e->value : nullptr;
}
ConfigNode* ConfigNode::find(const std::string& key) {
  for (auto& e : entries_)
    if (e.key == key) return &e.value;
  return nullptr;
}

ConfigNode& ConfigNode::set(const std::string& key, ConfigNode value, SourceMark key_mark) {
  if (kind_ == Kind::kNull) kind_ = Kind::kMap;
  if (kind_ != Kind::kMap) throw std::logic_error("ConfigNode::set on a non-map");
  for (auto& e : entries_)
    if (e.key == key) {
      e.value = std::move(value);
      if (key_mark.line) e.key_mark = std::move(key_mark);
      return e.value;
    }
  entries_.push_back({key, std::move(key_mark), std::move(value)});
  return entries_.back().value;
}

std::string ConfigNode::describe() const {
  switch (kind_) {
    case Kind::kNull:
      return "nothing";
    case Kind::kScalar:
      return "a value ('" + text_ + "')";
    case Kind::kSequence:
      return "a list";
    case Kind::kMap:
      return "a map";
  }
  return "?";
}

struct YamlConverter {
  std::string source;
  std::vector<Diagnostic> errors;
  // Values made so far: aliases nested in aliases (a "billion laughs" file) would expand
  // to billions of copies; a pipeline file has at most a few hundred thousand.
  std::size_t values = 0;
  static constexpr std::size_t kMaxValues = 2'000'000;

  SourceMark markOf(const YAML::Node& n) const {
    const YAML::Mark m = n.Mark();
    if (m.line < 0) return {source, 0, 0};
    return {source, m.line + 1, m.column + 1};
  }

  ConfigNode convert(const YAML::Node& y) {
    ConfigNode n;
    n.mark_ = markOf(y);
    if (++values > kMaxValues)
      throw ConfigError(n.mark_, "", "",
                        "the file expands to more than 2 million values (aliases such as *a "
                        "repeated inside one another?); a pipeline file holds far fewer");
    switch (y.Type()) {
      case YAML::NodeType::Undefined:
      case YAML::NodeType::Null:
        n.kind_ = ConfigNode::Kind::kNull;
        break;
      case YAML::NodeType::Scalar:
        n.kind_ = ConfigNode::Kind::kScalar;
        n.text_ = y.Scalar();
        n.quoted_ = y.Tag() == "!";
        break;
      case YAML::NodeType::Sequence:
        n.kind_ = ConfigNode::Kind::kSequence;
        for (const auto& item : y)
          n.items_.push_back(convert(item));
        break;
      case YAML::NodeType::Map:
        n.kind_ = ConfigNode::Kind::kMap;
        std::unordered_map<std::string, std::size_t> seen;  // key -> entry, for duplicates
        for (const auto& kv : y) {
          const SourceMark km = markOf(kv.first);
          if (!kv.first.IsScalar()) {
            errors.push_back({km, "", "", "a map key must be a plain name"});
            continue;
          }
          const std::string key = kv.first.Scalar();
          const auto first = seen.find(key);
          if (first != seen.end()) {
            errors.push_back({km, "", key,
                              "duplicate key (first given at " +
                                  n.entries_[first->second].key_mark.str() + ")"});
            continue;
          }
          seen.emplace(key, n.entries_.size());
          n.entries_.push_back({key, km, convert(kv.second)});
        }
        break;
    }
    return n;
  }
};

namespace {

// yaml-cpp parses flow collections ([ ], { }) by recursion: thousands of nested brackets
// overflow its stack or end in "bad file". Deeper than this is refused by line and column
// before the parser sees it (quoted text and comments skipped).
constexpr int kMaxFlowDepth = 64;

void checkFlowDepth(const std::string& text, const std::string& source) {
  int depth = 0, line = 1, col = 0;
  char quote = 0;
  bool comment = false;
  char prev = '\n';
  for (const char c : text) {
    ++col;
    if (c == '\n') {
      ++line, col = 0, comment = false;
      if (quote == '\'') quote = 0;  // a single-quoted scalar may span lines; be lenient
      prev = c;
      continue;
    }
    if (comment) continue;
    if (quote) {
      if (c == quote && !(quote == '"' && prev == '\\')) quote = 0;
    } else if (c == '#' && (prev == ' ' || prev == '\t' || prev == '\n')) {
      comment = true;
    } else if ((c == '"' || c == '\'') && depth > 0) {
      quote = c;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxFlowDepth)
        throw ConfigError({source, line, col}, "", "",
                          "lists and maps nested more than " + std::to_string(kMaxFlowDepth) +
                              " deep in brackets; a pipeline file needs a handful");
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
    prev = c;
  }
}

}  // namespace

ConfigNode parseConfigText(const std::string& text, const std::string& source) {
  checkFlowDepth(text, source);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    // yaml-cpp calls a tab in the indentation "illegal map value" or worse: name it.
    int line = 1;
    for (std::size_t at = 0; at < text.size() && line <= e.mark.line + 1; ++line) {
      const std::size_t end = std::min(text.find('\n', at), text.size());
      const std::size_t lead = text.find_first_not_of(' ', at);
      if (lead < end && text[lead] == '\t')
        throw ConfigError({source, line, static_cast<int>(lead - at) + 1}, "", "",
                          "malformed YAML: a tab in the indentation (YAML indents with spaces "
                          "only)");
      at = end + 1;
    }
    throw ConfigError({source, e.mark.line + 1, e.mark.column + 1}, "", "",
                      "malformed YAML: " + e.msg);
  } catch (const YAML::Exception& e) {
    throw ConfigError({source, 0, 0}, "", "", std::string("malformed YAML: ") + e.what());
  }
  YamlConverter conv{source, {}};
  ConfigNode n = conv.convert(root);
  if (!conv.errors.empty()) throw ConfigError(conv.errors);
  return n;
}

ConfigNode loadConfigFile(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) throw ConfigError({path, 0, 0}, "", "", "no such file");
  if (fs::is_directory(st))
    throw ConfigError({path, 0, 0}, "", "", "is a folder, not a pipeline file");
  if (!fs::is_regular_file(st))
    throw ConfigError({path, 0, 0}, "", "",
                      "is not a regular file (a device or a pipe?); give a pipeline file");
  // The largest real pipeline files are a few MB (a 210,000-variable file is 4 MB).
  constexpr std::uintmax_t kMaxBytes = 64u << 20;
  const std::uintmax_t bytes = fs::file_size(path, ec);
  if (!ec && bytes > kMaxBytes)
    throw ConfigError({path, 0, 0}, "", "",
                      "is " + std::to_string(bytes >> 20) +
                          " MB; a pipeline file is at most 64 MB (tables of sizes or shapes "
                          "belong in their own CSV files)");
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw ConfigError({path, 0, 0}, "", "",
                      std::string("exists but cannot be read (") + std::strerror(errno) + ")");
  std::stringstream ss;
  ss << in.rdbuf();
  return parseConfigText(ss.str(), path);
}

namespace {
void emitNode(YAML::Emitter& out, const ConfigNode& n) {
  switch (n.kind()) {
    case ConfigNode::Kind::kNull:
      out << YAML::Null;
      break;
    case ConfigNode::Kind::kScalar:
      out << n.text();
      break;
    case ConfigNode::Kind::kSequence: {
      bool flat = true;
      for (const auto& i : n.items())
        flat = flat && i.isScalar();
      out << (flat ? YAML::Flow : YAML::Block) << YAML::BeginSeq;
      for (const auto& i : n.items())
        emitNode(out, i);
      out << YAML::EndSeq;
      break;
    }
    case ConfigNode::Kind::kMap:
      out << YAML::Block << YAML::BeginMap;
      for (const auto& e : n.entries()) {
        out << YAML::Key << e.key << YAML::Value;
        emitNode(out, e.value);
      }
      out << YAML::EndMap;
      break;
  }
}
}  // namespace

std::string emitYaml(const ConfigNode& node) {
  YAML::Emitter out;
  emitNode(out, node);
  return std::string(out.c_str()) + "\n";
}

}  // namespace powderbed
