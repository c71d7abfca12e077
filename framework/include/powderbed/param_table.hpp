// Each parameter declared once, bound to the field of a module's settings that it fills
// (as deal.II's ParameterAcceptor::add_parameter binds a declaration to a variable).
//
// A module builds one ParamTable<Settings>: every add() gives a ParamSpec (name, type,
// unit, doc, default, range) and the field it fills. The table's specs() are what the
// module declares; read() fills a Settings from resolved Params by the same entries, so
// the name is written once and a declaration cannot exist without its read, nor a read
// without its declaration. The field's C++ type must suit the spec's type; a mismatch is a
// programming error reported when the table is built (std::logic_error), not when a user
// first sets the key.
//
//   ParamTable<LatticeSpec> t;
//   t.add(param::real("radius", UnitKind::kLength, "sphere radius").def("25 um").positive(),
//         &LatticeSpec::radius);
//   t.add(param::choice("lattice", {"sc", "bcc", "fcc"}, "lattice type").def("fcc"),
//         &LatticeSpec::type, {LatticeType::kSc, LatticeType::kBcc, LatticeType::kFcc});
//   m.params = t.specs();
//   m.make = [t](const Params& p) { const LatticeSpec s = t.read(p); ... };
//
// Fields are pointers to members or callables `T& (Settings&)` for nested fields
// (`[](Config& c) -> double& { return c.engine.dt; }`).
#pragma once

#include <array>
#include <cstddef>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "powderbed/params.hpp"

namespace powderbed {

namespace param_table_detail {
template <class T>
struct IsOptional : std::false_type {};
template <class T>
struct IsOptional<std::optional<T>> : std::true_type {
  using value_type = T;
};

/// The spec type a field of type T may be bound to (without a choice map or auto value).
template <class T>
bool suits(ParamType t) {
  if constexpr (std::is_same_v<T, bool>) {
    return t == ParamType::kBoolean;
  } else if constexpr (std::is_integral_v<T>) {
    return t == ParamType::kInteger;
  } else if constexpr (std::is_floating_point_v<T>) {
    return t == ParamType::kReal;
  } else if constexpr (std::is_same_v<T, std::string>) {
    return t == ParamType::kString || t == ParamType::kChoice;
  } else if constexpr (std::is_same_v<T, std::array<double, 3>>) {
    return t == ParamType::kVector3;
  } else if constexpr (std::is_same_v<T, std::vector<double>>) {
    return t == ParamType::kRealList;
  } else if constexpr (std::is_same_v<T, std::vector<Params>>) {
    return t == ParamType::kSectionList;
  } else {
    return false;
  }
}

/// The value of `name` as a T (the spec's type already checked against T).
template <class T>
T get(const Params& p, const std::string& name) {
  if constexpr (std::is_same_v<T, bool>) {
    return p.boolean(name);
  } else if constexpr (std::is_integral_v<T>) {
    return static_cast<T>(p.integer(name));
  } else if constexpr (std::is_floating_point_v<T>) {
    return static_cast<T>(p.real(name));
  } else if constexpr (std::is_same_v<T, std::string>) {
    return p.string(name);
  } else if constexpr (std::is_same_v<T, std::array<double, 3>>) {
    return p.vector3(name);
  } else if constexpr (std::is_same_v<T, std::vector<double>>) {
    return p.realList(name);
  } else {
    return p.sections(name);
  }
}

[[noreturn]] void badBinding(const ParamSpec& spec, const std::string& why);
}  // namespace param_table_detail

template <class Settings>
class ParamTable {
  template <class Field>
  using FieldType =
      std::remove_cv_t<std::remove_reference_t<std::invoke_result_t<Field, Settings&>>>;

 public:
  /// Fills the field from the value; an optional<T> field stays empty when the value is
  /// unset or `auto`. A plain field with an `auto`-accepting or optional spec is refused:
  /// say what auto means with addAuto, or use an optional field.
  template <class Field>
  ParamTable& add(ParamSpec spec, Field field) {
    using T = FieldType<Field>;
    if constexpr (param_table_detail::IsOptional<T>::value) {
      using V = typename param_table_detail::IsOptional<T>::value_type;
      require<V>(spec);
      const std::string name = spec.name;
      return push(std::move(spec), [field, name](Settings& s, const Params& p) {
        T& f = std::invoke(field, s);
        if (p.isSet(name) && !p.isAuto(name))
          f = param_table_detail::get<V>(p, name);
        else
          f.reset();
      });
    } else {
      require<T>(spec);
      if (spec.allow_auto || spec.optional)
        param_table_detail::badBinding(
            spec, "accepts auto or may be unset; bind it with addAuto or to an optional field");
      const std::string name = spec.name;
      return push(std::move(spec), [field, name](Settings& s, const Params& p) {
        std::invoke(field, s) = param_table_detail::get<T>(p, name);
      });
    }
  }

  /// A choice filling an enum (or any value type): values[i] for the spec's choices[i].
  template <class Field,
            class E = std::remove_reference_t<std::invoke_result_t<std::decay_t<Field>, Settings&>>>
  ParamTable& add(ParamSpec spec, Field field, std::vector<E> values) {
    if (spec.type != ParamType::kChoice)
      param_table_detail::badBinding(spec, "maps values but is not a choice");
    if (values.size() != spec.choices.size())
      param_table_detail::badBinding(spec, "has " + std::to_string(spec.choices.size()) +
                                               " choices but " + std::to_string(values.size()) +
                                               " values");
    const std::string name = spec.name;
    std::vector<std::string> choices = spec.choices;
    return push(std::move(spec), [field, name, choices, values](Settings& s, const Params& p) {
      const std::string& v = p.string(name);
      for (std::size_t i = 0; i < choices.size(); ++i)
        if (choices[i] == v) {
          std::invoke(field, s) = values[i];
          return;
        }
      throw std::logic_error("parameter '" + name + "' has the undeclared choice '" + v + "'");
    });
  }

  /// A value that accepts `auto` (and may be optional): the field gets `auto_value` then.
  template <class Field>
  ParamTable& addAuto(ParamSpec spec, Field field, FieldType<Field> auto_value) {
    using T = FieldType<Field>;
    require<T>(spec);
    if (!spec.allow_auto && !spec.optional)
      param_table_detail::badBinding(spec, "is bound with an auto value but accepts no auto");
    const std::string name = spec.name;
    return push(std::move(spec), [field, name, auto_value](Settings& s, const Params& p) {
      std::invoke(field, s) =
          (!p.isSet(name) || p.isAuto(name)) ? auto_value : param_table_detail::get<T>(p, name);
    });
  }

  /// A value read by `read(settings, params, name)`, for conversions no field type says
  /// (a mark, a value that depends on another).
  ParamTable& addWith(ParamSpec spec,
                      std::function<void(Settings&, const Params&, const std::string&)> read) {
    const std::string name = spec.name;
    return push(std::move(spec),
                [read = std::move(read), name](Settings& s, const Params& p) { read(s, p, name); });
  }

  /// A list of sections (walls, shapes), each entry declared and read by `entry`; the
  /// field is a std::vector<Entry>, or a std::optional of one for a list that may be left
  /// unset. `spec` is a param::sectionList whose fields are left empty: they are
  /// `entry`'s specs.
  template <class Entry, class Field>
  ParamTable& addSections(ParamSpec spec, Field field, ParamTable<Entry> entry) {
    using T = FieldType<Field>;
    constexpr bool kOptional = std::is_same_v<T, std::optional<std::vector<Entry>>>;
    static_assert(kOptional || std::is_same_v<T, std::vector<Entry>>,
                  "a section list fills a std::vector of its entries, or an optional one");
    if (spec.type != ParamType::kSectionList || !spec.fields.empty())
      param_table_detail::badBinding(spec, "is not a section list without fields");
    if (spec.optional != kOptional)
      param_table_detail::badBinding(spec, spec.optional
                                               ? "may be unset but fills no optional field"
                                               : "is never unset but fills an optional field");
    spec.fields = entry.specs();
    const std::string name = spec.name;
    return push(std::move(spec), [field, name, entry](Settings& s, const Params& p) {
      T& f = std::invoke(field, s);
      std::vector<Entry> list;
      for (const Params& e : p.sections(name))
        list.push_back(entry.read(e));
      if constexpr (kOptional) {
        if (!p.isSet(name)) {
          f.reset();
          return;
        }
      }
      f = std::move(list);
    });
  }

  /// Every entry of `group` (a table of a part of the settings), reading into `field`.
  template <class Group, class Field>
  ParamTable& include(const ParamTable<Group>& group, Field field) {
    for (const ParamSpec& spec : group.specs())
      checkNew(spec);
    specs_.insert(specs_.end(), group.specs().begin(), group.specs().end());
    readers_.push_back(
        [group, field](Settings& s, const Params& p) { group.readInto(p, std::invoke(field, s)); });
    return *this;
  }

  /// A check of the read settings as a whole, run after every field is read; it throws
  /// ParamError naming the key to blame.
  ParamTable& check(std::function<void(const Settings&)> f) {
    readers_.push_back([f = std::move(f)](Settings& s, const Params&) { f(s); });
    return *this;
  }

  /// A step run after the entries before it are read, that fills fields from others (a
  /// map from a list, a flag from two optional values); it may throw ParamError too.
  ParamTable& derive(std::function<void(Settings&)> f) {
    readers_.push_back([f = std::move(f)](Settings& s, const Params&) { f(s); });
    return *this;
  }

  const std::vector<ParamSpec>& specs() const { return specs_; }

  /// The settings from `p`; fields no entry fills keep their initial values.
  Settings read(const Params& p) const {
    Settings s;
    readInto(p, s);
    return s;
  }
  /// Fills the fields of `s` that the entries bind.
  void readInto(const Params& p, Settings& s) const {
    for (const auto& r : readers_)
      r(s, p);
  }

 private:
  template <class T>
  static void require(const ParamSpec& spec) {
    if (!param_table_detail::suits<T>(spec.type))
      param_table_detail::badBinding(spec, "is a " + std::string(paramTypeName(spec.type)) +
                                               " bound to a field of another type");
  }
  void checkNew(const ParamSpec& spec) const {
    for (const ParamSpec& s : specs_)
      if (s.name == spec.name) param_table_detail::badBinding(spec, "is declared twice");
  }
  ParamTable& push(ParamSpec spec, std::function<void(Settings&, const Params&)> r) {
    checkNew(spec);
    specs_.push_back(std::move(spec));
    readers_.push_back(std::move(r));
    return *this;
  }

  std::vector<ParamSpec> specs_;
  std::vector<std::function<void(Settings&, const Params&)>> readers_;
};

}  // namespace powderbed
