// The parsed form of a pipeline file: a tree of maps, sequences and scalars in which
// every node remembers the file, line and column it came from, so that every error
// can point at the text the user wrote. yaml-cpp stays inside the implementation.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace powderbed {

/// Where a config value came from. Lines and columns are 1-based; 0 means unknown.
struct SourceMark {
  std::string file;
  int line = 0;
  int column = 0;
  std::string str() const;  // "file:line:column"
};

/// One problem found in the input: where, which node and key, and what is wrong.
struct Diagnostic {
  SourceMark mark;
  std::string node;  // pipeline node name, empty for top-level sections
  std::string key;   // parameter or section key, empty if not applicable
  std::string message;
  std::string str() const;  // "file:line:col: node 'n', key 'k': message"
};

/// The start of the message on a variable the user must give (`name: required` in
/// `variables:`). A ConfigError leaves out the "unknown variable 'name'" diagnostics that
/// follow from one: the line that says which value to give is the one that helps.
inline constexpr std::string_view kRequiredVariableMessage = "has no value in the file";

/// Bad input: one or more diagnostics. what() joins them one per line.
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(std::vector<Diagnostic> diagnostics);
  /// One diagnostic.
  ConfigError(SourceMark mark, std::string node, std::string key, std::string message);
  const std::vector<Diagnostic>& diagnostics() const { return diagnostics_; }

 private:
  std::vector<Diagnostic> diagnostics_;
};

class ConfigNode {
 public:
  enum class Kind { kNull, kScalar, kSequence, kMap };
  struct Entry;

  ConfigNode() = default;
  static ConfigNode scalar(std::string text, SourceMark mark = {});
  static ConfigNode map(SourceMark mark = {});
  static ConfigNode sequence(SourceMark mark = {});

  Kind kind() const { return kind_; }
  bool isNull() const { return kind_ == Kind::kNull; }
  bool isScalar() const { return kind_ == Kind::kScalar; }
  bool isMap() const { return kind_ == Kind::kMap; }
  bool isSequence() const { return kind_ == Kind::kSequence; }
  const SourceMark& mark() const { return mark_; }
  /// True for a scalar that was written in quotes in the file.
  bool quoted() const { return quoted_; }

  const std::string& text() const { return text_; }
  const std::vector<ConfigNode>& items() const { return items_; }
  std::vector<ConfigNode>& items() { return items_; }
  const std::vector<Entry>& entries() const { return entries_; }
  std::vector<Entry>& entries() { return entries_; }

  /// Map lookup; nullptr if absent or this is not a map.
  const ConfigNode* find(const std::string& key) const;
  ConfigNode* find(const std::string& key);
  const Entry* findEntry(const std::string& key) const;
  /// Inserts or replaces a map entry (this must be a map or null).
  ConfigNode& set(const std::string& key, ConfigNode value, SourceMark key_mark = {});
  void push(ConfigNode value) { items_.push_back(std::move(value)); }

  /// Kind name for messages ("a map", "a list", "a value").
  std::string describe() const;

 private:
  Kind kind_ = Kind::kNull;
  std::string text_;
  bool quoted_ = false;
  std::vector<ConfigNode> items_;
  std::vector<Entry> entries_;
  SourceMark mark_;
  friend ConfigNode parseConfigText(const std::string&, const std::string&);
  friend struct YamlConverter;
};

struct ConfigNode::Entry {
  std::string key;
  SourceMark key_mark;
  ConfigNode value;
};

/// Parses YAML text; `source` names it in messages. Throws ConfigError.
ConfigNode parseConfigText(const std::string& text, const std::string& source);
/// Reads and parses a file. Throws ConfigError naming the file if it is missing or malformed.
ConfigNode loadConfigFile(const std::string& path);
/// Writes the tree back as block-style YAML.
std::string emitYaml(const ConfigNode& node);

}  // namespace powderbed
