#include <gtest/gtest.h>

#include "powderbed/param_table.hpp"

using namespace powderbed;

namespace {

enum class Recoater { kRoller, kBlade };

struct Inner {
  double min_time = -1, max_time = -1;
};

struct Settings {
  double gap = 0;
  double dt = -1;  // 0 for auto
  long long layers = 0;
  int small = 0;
  bool force_dt = true;
  Recoater recoater = Recoater::kRoller;
  std::string material;
  std::array<double, 3> origin{};
  std::optional<std::vector<double>> sizes;
  std::optional<double> ke;
  Inner inner;
  std::string untouched = "kept";
};

ParamTable<Inner> innerTable() {
  ParamTable<Inner> t;
  t.add(param::real("min_time", UnitKind::kTime, "at least").def("1 ms"), &Inner::min_time)
      .add(param::real("max_time", UnitKind::kTime, "at most").def("50 ms"), &Inner::max_time)
      .check([](const Inner& i) {
        if (i.min_time > i.max_time) throw ParamError("min_time", "min_time above max_time");
      });
  return t;
}

ParamTable<Settings> table() {
  ParamTable<Settings> t;
  t.add(param::real("gap", UnitKind::kLength, "layer thickness H"), &Settings::gap)
      .addAuto(param::real("dt", UnitKind::kTime, "time step").def("auto").allowAuto().positive(),
               &Settings::dt, 0.0)
      .add(param::integer("layers", "layers").def("1").min(1), &Settings::layers)
      .add(param::integer("small", "a small count").def("2"), &Settings::small)
      .add(param::boolean("force_dt", "accept a large dt").def("false"), &Settings::force_dt)
      .add(param::choice("recoater", {"roller", "blade"}, "recoater").def("roller"),
           &Settings::recoater, {Recoater::kRoller, Recoater::kBlade})
      .add(param::string("material", "material").def("PA12"), &Settings::material)
      .add(param::vector3("origin", UnitKind::kLength, "corner").def("[0 um, 0 um, 0 um]"),
           &Settings::origin)
      .add(param::realList("sizes", UnitKind::kLength, "sizes").optional(), &Settings::sizes)
      .add(param::real("ke", UnitKind::kEnergy, "threshold").optional(), &Settings::ke)
      .include(innerTable(), [](Settings& s) -> Inner& { return s.inner; });
  return t;
}

Params resolve(const ParamTable<Settings>& t, const std::string& yaml) {
  const ConfigNode n = parseConfigText(yaml, "p.yaml");
  std::vector<Diagnostic> errors;
  Params p = resolveParams(t.specs(), &n, {}, "node", n.mark(), errors);
  EXPECT_TRUE(errors.empty()) << (errors.empty() ? "" : errors[0].str());
  return p;
}

}  // namespace

TEST(ParamTable, DeclaresEveryEntryOnceInOrder) {
  const auto t = table();
  std::vector<std::string> names;
  for (const auto& s : t.specs())
    names.push_back(s.name);
  EXPECT_EQ(names, (std::vector<std::string>{"gap", "dt", "layers", "small", "force_dt", "recoater",
                                             "material", "origin", "sizes", "ke", "min_time",
                                             "max_time"}));
}

TEST(ParamTable, ReadsEachFieldFromItsDeclaration) {
  const auto t = table();
  const Settings s =
      t.read(resolve(t,
                     "gap: 150 um\ndt: 5 ns\nlayers: 3\nsmall: 7\nforce_dt: yes\nrecoater: blade\n"
                     "material: glass\norigin: [1 mm, 2 um, 0]\nsizes: [10 um, 20 um]\nke: 2 nJ\n"
                     "min_time: 2 ms\n"));
  EXPECT_DOUBLE_EQ(s.gap, 150e-6);
  EXPECT_DOUBLE_EQ(s.dt, 5e-9);
  EXPECT_EQ(s.layers, 3);
  EXPECT_EQ(s.small, 7);
  EXPECT_TRUE(s.force_dt);
  EXPECT_EQ(s.recoater, Recoater::kBlade);
  EXPECT_EQ(s.material, "glass");
  EXPECT_DOUBLE_EQ(s.origin[0], 1e-3);
  EXPECT_DOUBLE_EQ(s.origin[1], 2e-6);
  ASSERT_TRUE(s.sizes.has_value());
  EXPECT_EQ(s.sizes->size(), 2u);
  ASSERT_TRUE(s.ke.has_value());
  EXPECT_DOUBLE_EQ(*s.ke, 2e-9);
  EXPECT_DOUBLE_EQ(s.inner.min_time, 2e-3);
  EXPECT_DOUBLE_EQ(s.inner.max_time, 50e-3);  // the group's default
  EXPECT_EQ(s.untouched, "kept");
}

TEST(ParamTable, AutoAndUnsetValuesGiveTheBoundMeaning) {
  const auto t = table();
  Settings start;
  start.ke = 1.0;
  start.sizes = std::vector<double>{1.0};
  Settings s = start;
  t.readInto(resolve(t, "gap: 100 um\n"), s);
  EXPECT_DOUBLE_EQ(s.dt, 0.0);  // auto
  EXPECT_FALSE(s.ke.has_value());
  EXPECT_FALSE(s.sizes.has_value());
  EXPECT_FALSE(s.force_dt);
  EXPECT_EQ(s.recoater, Recoater::kRoller);
}

TEST(ParamTable, ChecksRunOnTheReadSettings) {
  const auto t = table();
  const Params p = resolve(t, "gap: 100 um\nmin_time: 60 ms\n");
  try {
    (void)t.read(p);
    FAIL() << "min_time above max_time was accepted";
  } catch (const ParamError& e) {
    EXPECT_EQ(e.key(), "min_time");
  }
}

TEST(ParamTable, RefusesABindingThatDoesNotFitItsField) {
  ParamTable<Settings> t;
  // A real bound to a string, a vector to a double, an integer to a bool.
  EXPECT_THROW(t.add(param::real("x", UnitKind::kLength, "x").def("1 um"), &Settings::material),
               std::logic_error);
  EXPECT_THROW(t.add(param::vector3("v", UnitKind::kLength, "v").def("[0, 0, 0]"), &Settings::gap),
               std::logic_error);
  EXPECT_THROW(t.add(param::integer("n", "n").def("1"), &Settings::force_dt), std::logic_error);
  // Auto or unset with no meaning for the field.
  EXPECT_THROW(
      t.add(param::real("dt", UnitKind::kTime, "dt").def("auto").allowAuto(), &Settings::dt),
      std::logic_error);
  EXPECT_THROW(t.add(param::real("k", UnitKind::kEnergy, "k").optional(), &Settings::gap),
               std::logic_error);
  EXPECT_THROW(t.addAuto(param::real("g", UnitKind::kLength, "g").def("1 um"), &Settings::gap, 0.0),
               std::logic_error);
  // A choice's values must match its choices one for one.
  EXPECT_THROW(t.add(param::choice("r", {"roller", "blade"}, "r").def("roller"),
                     &Settings::recoater, {Recoater::kRoller}),
               std::logic_error);
  // The same name twice, also through a group.
  t.add(param::real("min_time", UnitKind::kTime, "t").def("1 ms"), &Settings::gap);
  EXPECT_THROW(t.add(param::real("min_time", UnitKind::kTime, "t").def("1 ms"), &Settings::dt),
               std::logic_error);
  EXPECT_THROW(t.include(innerTable(), [](Settings& s) -> Inner& { return s.inner; }),
               std::logic_error);
}

namespace {
struct Wall {
  std::string name;
  double radius = 0;
};
struct Walls {
  std::vector<Wall> walls;
  std::optional<std::vector<Wall>> extra;
};
ParamTable<Wall> wallTable() {
  ParamTable<Wall> t;
  t.add(param::string("name", "wall name").def("wall"), &Wall::name);
  t.add(param::real("radius", UnitKind::kLength, "radius").def("0 um"), &Wall::radius);
  return t;
}
}  // namespace

TEST(ParamTable, SectionListsReadEachEntryByItsOwnTable) {
  ParamTable<Walls> t;
  t.addSections(param::sectionList("walls", {}, "walls").def("[]"), &Walls::walls, wallTable());
  t.addSections(param::sectionList("extra", {}, "more walls").optional(), &Walls::extra,
                wallTable());
  // The entries' fields are declared by the entry table.
  ASSERT_EQ(t.specs()[0].fields.size(), 2u);
  EXPECT_EQ(t.specs()[0].fields[1].name, "radius");
  const ConfigNode n =
      parseConfigText("walls:\n  - {name: roller, radius: 10 mm}\n  - {name: plate}\n", "w.yaml");
  std::vector<Diagnostic> errors;
  const Params p = resolveParams(t.specs(), &n, {}, "node", n.mark(), errors);
  ASSERT_TRUE(errors.empty()) << errors[0].str();
  const Walls w = t.read(p);
  ASSERT_EQ(w.walls.size(), 2u);
  EXPECT_EQ(w.walls[0].name, "roller");
  EXPECT_DOUBLE_EQ(w.walls[0].radius, 10e-3);
  EXPECT_EQ(w.walls[1].name, "plate");
  EXPECT_DOUBLE_EQ(w.walls[1].radius, 0.0);
  EXPECT_FALSE(w.extra.has_value());  // unset, not an empty list
  // An optional list needs an optional field, and the other way round.
  ParamTable<Walls> bad;
  EXPECT_THROW(
      bad.addSections(param::sectionList("walls", {}, "w").optional(), &Walls::walls, wallTable()),
      std::logic_error);
  EXPECT_THROW(
      bad.addSections(param::sectionList("extra", {}, "w").def("[]"), &Walls::extra, wallTable()),
      std::logic_error);
}

TEST(ParamTable, DeriveFillsFieldsFromOthersInOrder) {
  struct Box {
    std::optional<std::array<double, 3>> lo, hi;
    bool box = false;
  };
  ParamTable<Box> t;
  t.add(param::vector3("box_min", UnitKind::kLength, "lo").optional(), &Box::lo)
      .add(param::vector3("box_max", UnitKind::kLength, "hi").optional(), &Box::hi)
      .derive([](Box& b) {
        if (b.lo.has_value() != b.hi.has_value())
          throw ParamError(b.lo ? "box_max" : "box_min", "give both");
        b.box = b.lo.has_value();
      });
  auto read = [&](const std::string& yaml) {
    const ConfigNode n = parseConfigText(yaml, "b.yaml");
    std::vector<Diagnostic> errors;
    return t.read(resolveParams(t.specs(), &n, {}, "node", n.mark(), errors));
  };
  EXPECT_TRUE(read("box_min: [0, 0, 0]\nbox_max: [1 mm, 1 mm, 1 mm]\n").box);
  EXPECT_FALSE(read("{}\n").box);
  try {
    (void)read("box_min: [0, 0, 0]\n");
    FAIL() << "one corner was accepted";
  } catch (const ParamError& e) {
    EXPECT_EQ(e.key(), "box_max");
  }
}
