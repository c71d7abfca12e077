#include "powderbed/params.hpp"

#include <cmath>
#include <sstream>

namespace powderbed {

std::string_view paramTypeName(ParamType t) {
  switch (t) {
    case ParamType::kReal:
      return "real";
    case ParamType::kInteger:
      return "integer";
    case ParamType::kBoolean:
      return "boolean";
    case ParamType::kString:
      return "string";
    case ParamType::kChoice:
      return "choice";
    case ParamType::kVector3:
      return "vector3";
    case ParamType::kRealList:
      return "list";
    case ParamType::kSectionList:
      return "list of sections";
  }
  return "?";
}

namespace param {
namespace {
Builder make(std::string name, ParamType type, UnitKind unit, std::string doc) {
  Builder b;
  b.spec.name = std::move(name);
  b.spec.type = type;
  b.spec.unit = unit;
  b.spec.doc = std::move(doc);
  return b;
}
}  // namespace
Builder real(std::string name, UnitKind unit, std::string doc) {
  return make(std::move(name), ParamType::kReal, unit, std::move(doc));
}
Builder integer(std::string name, std::string doc) {
  return make(std::move(name), ParamType::kInteger, UnitKind::kDimensionless, std::move(doc));
}
Builder boolean(std::string name, std::string doc) {
  return make(std::move(name), ParamType::kBoolean, UnitKind::kDimensionless, std::move(doc));
}
Builder string(std::string name, std::string doc) {
  return make(std::move(name), ParamType::kString, UnitKind::kDimensionless, std::move(doc));
}
Builder choice(std::string name, std::vector<std::string> choices, std::string doc) {
  Builder b = make(std::move(name), ParamType::kChoice, UnitKind::kDimensionless, std::move(doc));
  b.spec.choices = std::move(choices);
  return b;
}
Builder vector3(std::string name, UnitKind unit, std::string doc) {
  return make(std::move(name), ParamType::kVector3, unit, std::move(doc));
}
Builder realList(std::string name, UnitKind unit, std::string doc) {
  return make(std::move(name), ParamType::kRealList, unit, std::move(doc));
}
Builder sectionList(std::string name, std::vector<ParamSpec> fields, std::string doc) {
  Builder b =
      make(std::move(name), ParamType::kSectionList, UnitKind::kDimensionless, std::move(doc));
  b.spec.fields = std::move(fields);
  return b;
}
}  // namespace param

namespace {

std::string joinChoices(const std::vector<std::string>& c) {
  std::string s;
  for (std::size_t i = 0; i < c.size(); ++i)
    s += (i ? ", " : "") + c[i];
  return s;
}

std::string fmt(double si, const ParamSpec& s) {
  if (s.type == ParamType::kInteger) {
    std::ostringstream o;
    o << static_cast<long long>(si);
    return o.str();
  }
  return formatQuantity(si, s.unit);
}

bool isNumeric(ParamType t) {
  return t == ParamType::kReal || t == ParamType::kInteger || t == ParamType::kVector3 ||
         t == ParamType::kRealList;
}

}  // namespace

std::string ParamSpec::rangeText() const {
  if (type == ParamType::kChoice) return "one of " + joinChoices(choices);
  if (!isNumeric(type)) return "";
  const bool lo = std::isfinite(min), hi = std::isfinite(max);
  if (lo && hi)
    return fmt(min, *this) + (min_exclusive ? " < x " : " <= x ") + (max_exclusive ? "< " : "<= ") +
           fmt(max, *this);
  if (lo) return std::string(min_exclusive ? "> " : ">= ") + fmt(min, *this);
  if (hi) return std::string(max_exclusive ? "< " : "<= ") + fmt(max, *this);
  return "";
}

namespace {

struct Resolver {
  const ParamSpec& spec;
  const VariableScope& scope;
  const std::string& node;
  std::vector<Diagnostic>& errors;
  bool ok = true;

  void fail(const SourceMark& m, const std::string& msg) {
    errors.push_back({m, node, spec.name, msg});
    ok = false;
  }

  SourceMark offset(const ConfigNode& n, std::size_t col) const {
    SourceMark m = n.mark();
    if (m.line > 0) m.column += static_cast<int>(col) + (n.quoted() ? 1 : 0);
    return m;
  }

  std::optional<Quantity> evaluate(const ConfigNode& n, bool* dimensioned = nullptr) {
    if (!n.isScalar()) {
      fail(n.mark(), "expected a value, got " + n.describe());
      return std::nullopt;
    }
    try {
      return evaluateExpression(n.text(), scope, dimensioned);
    } catch (const ExpressionError& e) {
      fail(offset(n, e.column()), std::string(e.what()) + " in '" + n.text() + "'");
      return std::nullopt;
    }
  }

  // A number of the declared unit kind, range-checked, in SI.
  std::optional<double> quantity(const ConfigNode& n) {
    bool dimensioned = false;
    auto q = evaluate(n, &dimensioned);
    if (!q) return std::nullopt;
    const Dimension want = dimensionOf(spec.unit);
    // A bare number (no unit, no dimensioned variable) is taken as SI.
    if (!dimensioned) q->dim = want;
    if (q->dim != want) {
      const DisplayUnit du = displayUnitOf(spec.unit);
      std::string example =
          du.symbol.empty() ? "a plain number" : "e.g. '1 " + std::string(du.symbol) + "'";
      fail(n.mark(), "expected " + std::string(kindName(spec.unit)) + " (" + example + "), got " +
                         describeDimension(q->dim) + " from '" + n.text() + "'");
      return std::nullopt;
    }
    const double v = q->value;
    const bool below = spec.min_exclusive ? v <= spec.min : v < spec.min;
    const bool above = spec.max_exclusive ? v >= spec.max : v > spec.max;
    if (below || above) {
      fail(n.mark(), "value '" + n.text() + "' is out of range: must be " + spec.rangeText());
      return std::nullopt;
    }
    return v;
  }

  void resolve(const ConfigNode& n, ParamValue& out) {
    out.mark = n.mark();
    out.source_text = n.isScalar() ? n.text() : "";
    if (spec.allow_auto && n.isScalar() && n.text() == "auto") {
      out.is_auto = true;
      return;
    }
    switch (spec.type) {
      case ParamType::kReal:
        if (auto v = quantity(n)) out.real = *v;
        break;
      case ParamType::kInteger: {
        auto q = evaluate(n);
        if (!q) break;
        if (!q->dim.dimensionless() || q->value != std::round(q->value) ||
            std::abs(q->value) > 9.0e15) {
          fail(n.mark(), "expected a whole number, got '" + n.text() + "'");
          break;
        }
        if (q->value < spec.min || q->value > spec.max ||
            (spec.min_exclusive && q->value == spec.min) ||
            (spec.max_exclusive && q->value == spec.max)) {
          fail(n.mark(), "value '" + n.text() + "' is out of range: must be " + spec.rangeText());
          break;
        }
        out.integer = static_cast<long long>(q->value);
        out.real = q->value;
        break;
      }
      case ParamType::kBoolean: {
        if (!n.isScalar()) {
          fail(n.mark(), "expected true or false, got " + n.describe());
          break;
        }
        const std::string& t = n.text();
        if (t == "true" || t == "yes" || t == "on") {
          out.boolean = true;
        } else if (t == "false" || t == "no" || t == "off") {
          out.boolean = false;
        } else {
          fail(n.mark(), "expected true or false, got '" + t + "'");
        }
        break;
      }
      case ParamType::kString:
        if (!n.isScalar()) {
          fail(n.mark(), "expected text, got " + n.describe());
          break;
        }
        out.text = n.text();
        break;
      case ParamType::kChoice: {
        if (!n.isScalar()) {
          fail(n.mark(), "expected one of " + joinChoices(spec.choices) + ", got " + n.describe());
          break;
        }
        bool found = false;
        for (const auto& c : spec.choices)
          found = found || c == n.text();
        if (!found) fail(n.mark(), "'" + n.text() + "' is not one of " + joinChoices(spec.choices));
        out.text = n.text();
        break;
      }
      case ParamType::kVector3: {
        if (!n.isSequence() || n.items().size() != 3) {
          fail(n.mark(),
               "expected a list of three values like [0 um, 0 um, 10 um], got " + n.describe());
          break;
        }
        for (int i = 0; i < 3; ++i)
          if (auto v = quantity(n.items()[i])) out.vec[i] = *v;
        break;
      }
      case ParamType::kRealList: {
        if (!n.isSequence()) {
          fail(n.mark(), "expected a list of values, got " + n.describe());
          break;
        }
        for (const auto& item : n.items())
          if (auto v = quantity(item)) out.list.push_back(*v);
        break;
      }
      case ParamType::kSectionList: {
        if (!n.isSequence()) {
          fail(n.mark(), "expected a list of sections (- key: value ...), got " + n.describe());
          break;
        }
        auto list = std::make_shared<std::vector<Params>>();
        for (std::size_t i = 0; i < n.items().size(); ++i) {
          const ConfigNode& item = n.items()[i];
          if (!item.isMap()) {
            fail(item.mark(), "expected a map of " + spec.name + " fields, got " + item.describe());
            continue;
          }
          const std::size_t before = errors.size();
          list->push_back(resolveParams(spec.fields, &item, scope,
                                        node + "." + spec.name + "[" + std::to_string(i) + "]",
                                        item.mark(), errors));
          if (errors.size() != before) ok = false;
        }
        out.sections = std::move(list);
        break;
      }
    }
  }
};

}  // namespace

Params resolveParams(const std::vector<ParamSpec>& specs, const ConfigNode* section,
                     const VariableScope& scope, const std::string& node,
                     const SourceMark& section_mark, std::vector<Diagnostic>& errors) {
  std::map<std::string, ParamValue> values;
  if (section && !section->isNull() && !section->isMap()) {
    errors.push_back({section->mark(), node, "params",
                      "expected a map of parameters, got " + section->describe()});
    return {};
  }
  if (section && section->isMap()) {
    for (const auto& e : section->entries()) {
      bool known = false;
      for (const auto& s : specs)
        known = known || s.name == e.key;
      if (!known) {
        std::string names;
        for (const auto& s : specs)
          names += (names.empty() ? "" : ", ") + s.name;
        errors.push_back({e.key_mark, node, e.key,
                          "unknown parameter (this module takes: " +
                              (names.empty() ? std::string("none") : names) + ")"});
      }
    }
  }
  for (const auto& spec : specs) {
    ParamValue v;
    v.type = spec.type;
    const ConfigNode* given = section ? section->find(spec.name) : nullptr;
    if (given && !given->isNull()) {
      Resolver r{spec, scope, node, errors};
      r.resolve(*given, v);
      v.is_set = true;
    } else if (spec.default_text) {
      // Defaults are config text too: parse them the same way, so docs show what the
      // user would write.
      const ConfigNode d = parseConfigText(*spec.default_text, "default of " + spec.name);
      Resolver r{spec, scope, node, errors};
      r.resolve(d, v);
      v.mark = section_mark;
      v.is_set = true;
    } else if (spec.required()) {
      errors.push_back({section ? section->mark() : section_mark, node, spec.name,
                        "missing required parameter (" + spec.doc + ")"});
    }
    values.emplace(spec.name, std::move(v));
  }
  return Params(node, std::move(values));
}

const ParamValue& Params::get(const std::string& name, ParamType t) const {
  auto it = values_.find(name);
  if (it == values_.end())
    throw std::logic_error("node '" + node_ + "' reads undeclared parameter '" + name + "'");
  const bool compatible =
      it->second.type == t || (t == ParamType::kString && it->second.type == ParamType::kChoice);
  if (!compatible)
    throw std::logic_error("node '" + node_ + "' reads parameter '" + name + "' as " +
                           std::string(paramTypeName(t)));
  return it->second;
}

double Params::real(const std::string& name) const {
  const ParamValue& v = get(name, ParamType::kReal);
  if (v.is_auto) throw std::logic_error("parameter '" + name + "' is auto; check isAuto() first");
  return v.real;
}
long long Params::integer(const std::string& name) const {
  return get(name, ParamType::kInteger).integer;
}
bool Params::boolean(const std::string& name) const {
  return get(name, ParamType::kBoolean).boolean;
}
const std::string& Params::string(const std::string& name) const {
  return get(name, ParamType::kString).text;
}
std::array<double, 3> Params::vector3(const std::string& name) const {
  return get(name, ParamType::kVector3).vec;
}
const std::vector<double>& Params::realList(const std::string& name) const {
  return get(name, ParamType::kRealList).list;
}
const std::vector<Params>& Params::sections(const std::string& name) const {
  static const std::vector<Params> kEmpty;
  const ParamValue& v = get(name, ParamType::kSectionList);
  return v.sections ? *v.sections : kEmpty;
}
bool Params::isAuto(const std::string& name) const {
  auto it = values_.find(name);
  return it != values_.end() && it->second.is_auto;
}
bool Params::isSet(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end())
    throw std::logic_error("node '" + node_ + "' asks for undeclared parameter '" + name + "'");
  return it->second.is_set;
}
const SourceMark& Params::markOf(const std::string& name) const {
  static const SourceMark kNone;
  auto it = values_.find(name);
  return it == values_.end() ? kNone : it->second.mark;
}

namespace {
std::string valueText(const ParamSpec& s, const ParamValue& v) {
  if (v.is_auto) return "auto";
  switch (s.type) {
    case ParamType::kReal:
      return formatQuantity(v.real, s.unit);
    case ParamType::kInteger:
      return std::to_string(v.integer);
    case ParamType::kBoolean:
      return v.boolean ? "true" : "false";
    case ParamType::kString:
    case ParamType::kChoice:
      return v.text;
    default:
      return "";
  }
}
}  // namespace

ConfigNode paramsToConfig(const std::vector<ParamSpec>& specs, const Params& params) {
  ConfigNode out = ConfigNode::map();
  for (const auto& s : specs) {
    const auto it = params.values().find(s.name);
    if (it == params.values().end() || !it->second.is_set) continue;
    const ParamValue& v = it->second;
    if (!v.is_auto && s.type == ParamType::kVector3) {
      ConfigNode seq = ConfigNode::sequence();
      for (double x : v.vec)
        seq.push(ConfigNode::scalar(formatQuantity(x, s.unit)));
      out.set(s.name, std::move(seq));
    } else if (s.type == ParamType::kSectionList) {
      ConfigNode seq = ConfigNode::sequence();
      if (v.sections)
        for (const auto& sub : *v.sections)
          seq.push(paramsToConfig(s.fields, sub));
      out.set(s.name, std::move(seq));
    } else if (!v.is_auto && s.type == ParamType::kRealList) {
      ConfigNode seq = ConfigNode::sequence();
      for (double x : v.list)
        seq.push(ConfigNode::scalar(formatQuantity(x, s.unit)));
      out.set(s.name, std::move(seq));
    } else {
      out.set(s.name, ConfigNode::scalar(valueText(s, v)));
    }
  }
  return out;
}

std::string commentedDefaults(const std::vector<ParamSpec>& specs, int indent) {
  const std::string pad(static_cast<std::size_t>(indent), ' ');
  std::ostringstream o;
  for (const auto& s : specs) {
    o << pad << "# " << s.doc << "\n";
    o << pad << "#   type: " << paramTypeName(s.type);
    if (isNumeric(s.type) && s.type != ParamType::kInteger)
      o << ", " << kindName(s.unit) << " (" << displayUnitOf(s.unit).symbol << ")";
    const std::string range = s.rangeText();
    if (!range.empty()) o << ", " << range;
    if (s.allow_auto) o << ", or auto";
    if (s.required()) o << ", required";
    if (s.optional && !s.default_text) o << ", optional";
    o << "\n";
    if (s.type == ParamType::kSectionList) {
      o << pad << "#   each entry (- field: value ...) takes:\n";
      std::istringstream sub(commentedDefaults(s.fields, 0));
      for (std::string line; std::getline(sub, line);)
        o << pad << "#     " << (line.rfind("# ", 0) == 0 ? line.substr(2) : line) << "\n";
    }
    if (s.default_text) {
      o << pad << s.name << ": " << *s.default_text << "\n";
    } else {
      o << pad << "# " << s.name << ": <" << (s.required() ? "required" : "unset") << ">\n";
    }
  }
  return o.str();
}

std::filesystem::path inputPath(const Params& p, const std::string& name) {
  std::filesystem::path f = p.string(name);
  if (f.is_relative()) {
    const std::filesystem::path from = p.markOf(name).file;
    if (!from.empty()) {
      const std::filesystem::path near = from.parent_path() / f;
      if (std::filesystem::exists(near)) return near;
    }
  }
  return f;
}

}  // namespace powderbed
