// Parameter declarations (what a module accepts) and resolved parameter values.
//
// In the manner of deal.II's ParameterAcceptor, each module declares its own typed,
// documented parameters; the framework validates the config against them, fills in
// defaults, and prints a complete commented section from the same declarations.
#pragma once

#include <array>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "powderbed/config_tree.hpp"
#include "powderbed/expression.hpp"
#include "powderbed/units.hpp"

namespace powderbed {

enum class ParamType {
  kReal,
  kInteger,
  kBoolean,
  kString,
  kChoice,
  kVector3,
  kRealList,
  kSectionList,  // a list of maps, each validated against `fields` (walls, size classes)
};

std::string_view paramTypeName(ParamType t);

/// One declared parameter.
struct ParamSpec {
  std::string name;
  ParamType type = ParamType::kReal;
  UnitKind unit = UnitKind::kDimensionless;  // for real, vector3 and real-list
  std::string doc;
  std::optional<std::string> default_text;  // config text of the default; none = required
  bool optional = false;                    // may be left unset with no default
  bool allow_auto = false;                  // the word `auto` is accepted
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_exclusive = false;
  bool max_exclusive = false;
  std::vector<std::string> choices;  // for kChoice
  std::vector<ParamSpec> fields;     // for kSectionList
  bool names_material = false;       // a string that must name a material (checked by validate)

  bool required() const { return !default_text && !optional; }
  /// "> 0 um", "0 .. 100 %", "one of fcc, bcc, sc" (empty when unconstrained).
  std::string rangeText() const;
};

/// Fluent builder so modules read as a table of their parameters:
///   specs.push_back(param::real("radius", UnitKind::kLength, "sphere radius").def("25
///   um").positive());
namespace param {
struct Builder {
  ParamSpec spec;
  Builder& def(std::string text) {
    spec.default_text = std::move(text);
    return *this;
  }
  Builder& optional() {
    spec.optional = true;
    return *this;
  }
  Builder& allowAuto() {
    spec.allow_auto = true;
    return *this;
  }
  Builder& min(double v, bool exclusive = false) {
    spec.min = v;
    spec.min_exclusive = exclusive;
    return *this;
  }
  Builder& max(double v, bool exclusive = false) {
    spec.max = v;
    spec.max_exclusive = exclusive;
    return *this;
  }
  /// The value names a material: `validate` refuses one the pipeline does not define.
  Builder& material() {
    spec.names_material = true;
    return *this;
  }
  Builder& positive() { return min(0.0, true); }
  Builder& nonNegative() { return min(0.0, false); }
  operator ParamSpec() const { return spec; }  // NOLINT: builder converts implicitly
};
Builder real(std::string name, UnitKind unit, std::string doc);
Builder integer(std::string name, std::string doc);
Builder boolean(std::string name, std::string doc);
Builder string(std::string name, std::string doc);
Builder choice(std::string name, std::vector<std::string> choices, std::string doc);
Builder vector3(std::string name, UnitKind unit, std::string doc);
Builder realList(std::string name, UnitKind unit, std::string doc);
Builder sectionList(std::string name, std::vector<ParamSpec> fields, std::string doc);
}  // namespace param

class Params;

/// A resolved value; which member is meaningful follows the spec's type.
struct ParamValue {
  ParamType type = ParamType::kReal;
  bool is_set = false;  // false only for optional parameters left unset
  bool is_auto = false;
  double real = 0.0;
  long long integer = 0;
  bool boolean = false;
  std::string text;  // string and choice
  std::array<double, 3> vec{};
  std::vector<double> list;
  std::shared_ptr<const std::vector<Params>> sections;
  SourceMark mark;
  std::string source_text;  // what the config said (or the default's text)
};

/// The resolved parameters of one node, all in SI. Accessing a name the module did not
/// declare, or with the wrong type, is a programming error (std::logic_error).
class Params {
 public:
  Params() = default;
  Params(std::string node, std::map<std::string, ParamValue> values)
      : node_(std::move(node)), values_(std::move(values)) {}

  double real(const std::string& name) const;
  long long integer(const std::string& name) const;
  bool boolean(const std::string& name) const;
  const std::string& string(const std::string& name) const;  // string or choice
  std::array<double, 3> vector3(const std::string& name) const;
  const std::vector<double>& realList(const std::string& name) const;
  /// The entries of a section list, each resolved against the spec's fields.
  const std::vector<Params>& sections(const std::string& name) const;
  bool isAuto(const std::string& name) const;
  bool isSet(const std::string& name) const;
  const SourceMark& markOf(const std::string& name) const;
  const std::string& node() const { return node_; }
  const std::map<std::string, ParamValue>& values() const { return values_; }

 private:
  const ParamValue& get(const std::string& name, ParamType t) const;
  std::string node_;
  std::map<std::string, ParamValue> values_;
};

/// The file a string parameter names: a relative path is taken next to the file that set
/// it (the pipeline, or the file of the sweep line that gave the value) where it exists
/// there, else as given (from the working folder, as a value from the command line).
std::filesystem::path inputPath(const Params& p, const std::string& name);

/// Thrown by a module factory when a combination of values is invalid; the runner turns
/// it into a diagnostic pointing at the key.
class ParamError : public std::runtime_error {
 public:
  ParamError(std::string key, const std::string& message)
      : std::runtime_error(message), key_(std::move(key)) {}
  const std::string& key() const { return key_; }

 private:
  std::string key_;
};

/// Validates `section` (a map, or null for "all defaults") against `specs` and
/// resolves every value with `scope` for expressions. Problems are appended to `errors`
/// with `node` as the node name; the returned Params is complete only if none were added.
Params resolveParams(const std::vector<ParamSpec>& specs, const ConfigNode* section,
                     const VariableScope& scope, const std::string& node,
                     const SourceMark& section_mark, std::vector<Diagnostic>& errors);

/// The resolved values written back as config text with units (for the resolved config).
ConfigNode paramsToConfig(const std::vector<ParamSpec>& specs, const Params& params);

/// A complete commented YAML section for `specs`, each key with its doc, unit kind,
/// range and default; required keys are shown commented with a placeholder.
std::string commentedDefaults(const std::vector<ParamSpec>& specs, int indent);

}  // namespace powderbed
