#include "powderbed/units.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace powderbed {
namespace {

constexpr Dimension kNone{};
constexpr Dimension kL{1, 0, 0, 0};
constexpr Dimension kM{0, 1, 0, 0};
constexpr Dimension kT{0, 0, 1, 0};
constexpr Dimension kK{0, 0, 0, 1};
constexpr Dimension kForceDim{1, 1, -2, 0};

struct KindInfo {
  UnitKind kind;
  std::string_view name;
  Dimension dim;
  DisplayUnit display;
};

// The display unit is the one this field thinks in: micrometres for particles,
// MPa for the (softened) moduli, mJ/m^2 for surface energy.
const KindInfo kKinds[] = {
    {UnitKind::kDimensionless, "dimensionless", kNone, {"", 1.0}},
    {UnitKind::kFraction, "fraction", kNone, {"%", 0.01}},
    {UnitKind::kAngle, "angle", kNone, {"deg", M_PI / 180.0}},
    {UnitKind::kLength, "length", kL, {"um", 1e-6}},
    {UnitKind::kArea, "area", kL.pow(2), {"um^2", 1e-12}},
    {UnitKind::kVolume, "volume", kL.pow(3), {"um^3", 1e-18}},
    {UnitKind::kMass, "mass", kM, {"kg", 1.0}},
    {UnitKind::kTime, "time", kT, {"s", 1.0}},
    {UnitKind::kVelocity, "velocity", kL / kT, {"m/s", 1.0}},
    {UnitKind::kAcceleration, "acceleration", kL / kT.pow(2), {"m/s^2", 1.0}},
    {UnitKind::kAngularVelocity, "angular velocity", kNone / kT, {"rad/s", 1.0}},
    {UnitKind::kFrequency, "frequency", kNone / kT, {"Hz", 1.0}},
    {UnitKind::kForce, "force", kForceDim, {"N", 1.0}},
    {UnitKind::kTorque, "torque", kForceDim* kL, {"N m", 1.0}},
    {UnitKind::kPressure, "pressure", kForceDim / kL.pow(2), {"MPa", 1e6}},
    {UnitKind::kEnergy, "energy", kForceDim* kL, {"J", 1.0}},
    {UnitKind::kSurfaceEnergy, "surface energy", kForceDim / kL, {"mJ/m^2", 1e-3}},
    {UnitKind::kStiffness, "stiffness", kForceDim / kL, {"N/m", 1.0}},
    {UnitKind::kDensity, "density", kM / kL.pow(3), {"kg/m^3", 1.0}},
    {UnitKind::kTemperature, "temperature", kK, {"K", 1.0}},
    {UnitKind::kDamping, "damping coefficient", kForceDim* kT / kL, {"N s/m", 1.0}},
};

const KindInfo& info(UnitKind kind) {
  for (const auto& k : kKinds)
    if (k.kind == kind) return k;
  throw std::logic_error("unit kind missing from the kind table");
}

struct BaseUnit {
  std::string_view symbol;
  double factor;
  Dimension dim;
  bool prefixable;
};

const BaseUnit kUnits[] = {
    {"m", 1.0, kL, true},
    {"g", 1e-3, kM, true},
    {"s", 1.0, kT, true},
    {"min", 60.0, kT, false},
    {"h", 3600.0, kT, false},
    {"N", 1.0, kForceDim, true},
    {"Pa", 1.0, kForceDim / kL.pow(2), true},
    {"bar", 1e5, kForceDim / kL.pow(2), true},
    {"J", 1.0, kForceDim* kL, true},
    {"W", 1.0, kForceDim* kL / kT, true},
    {"Hz", 1.0, kNone / kT, true},
    {"rad", 1.0, kNone, false},
    {"deg", M_PI / 180.0, kNone, false},
    {"rpm", 2.0 * M_PI / 60.0, kNone / kT, false},
    {"K", 1.0, kK, false},
    {"%", 0.01, kNone, false},
};

struct Prefix {
  std::string_view symbol;
  double factor;
};

// Both the micro sign (U+00B5) and the Greek mu (U+03BC) are accepted beside "u".
const Prefix kPrefixes[] = {
    {"G", 1e9},  {"M", 1e6},         {"k", 1e3},         {"c", 1e-2}, {"m", 1e-3},
    {"u", 1e-6}, {"\xC2\xB5", 1e-6}, {"\xCE\xBC", 1e-6}, {"n", 1e-9}, {"p", 1e-12},
};

}  // namespace

Dimension dimensionOf(UnitKind kind) {
  return info(kind).dim;
}
std::string_view kindName(UnitKind kind) {
  return info(kind).name;
}
DisplayUnit displayUnitOf(UnitKind kind) {
  return info(kind).display;
}

std::string siSymbol(Dimension d) {
  if (d.dimensionless()) return "1";
  std::string num, den;
  auto add = [](std::string& s, const char* sym, int e) {
    if (e == 0) return;
    if (!s.empty()) s += " ";
    s += sym;
    if (e != 1) s += "^" + std::to_string(e);
  };
  const std::pair<const char*, int> parts[] = {
      {"kg", d.mass}, {"m", d.length}, {"s", d.time}, {"K", d.temperature}};
  for (const auto& [sym, e] : parts) {
    if (e > 0) add(num, sym, e);
    if (e < 0) add(den, sym, -e);
  }
  if (num.empty()) num = "1";
  return den.empty() ? num
                     : num + "/" + (den.find(' ') != std::string::npos ? "(" + den + ")" : den);
}

std::string describeDimension(Dimension d) {
  for (const auto& k : kKinds) {
    // Dimensionless kinds are ambiguous; report the plain name.
    if (k.dim == d) {
      if (d.dimensionless()) return "dimensionless";
      return std::string(k.name) + " (" + siSymbol(d) + ")";
    }
  }
  return siSymbol(d);
}

std::optional<UnitSymbol> lookupUnitSymbol(std::string_view symbol) {
  for (const auto& u : kUnits)
    if (u.symbol == symbol) return UnitSymbol{u.factor, u.dim};
  for (const auto& p : kPrefixes) {
    if (symbol.size() <= p.symbol.size() || symbol.substr(0, p.symbol.size()) != p.symbol) continue;
    const std::string_view rest = symbol.substr(p.symbol.size());
    for (const auto& u : kUnits)
      if (u.prefixable && u.symbol == rest) return UnitSymbol{p.factor * u.factor, u.dim};
  }
  return std::nullopt;
}

std::string formatQuantity(double value_si, UnitKind kind) {
  const DisplayUnit du = displayUnitOf(kind);
  const double v = value_si / du.si_factor;
  // Shortest representation that reads back to the same double, in the display unit or
  // through the unit as the parser applies it (number x factor): 1 mm is "1000 um", not
  // the quotient's "1000.0000000000001 um", since 1000 x 1e-6 is the same double as 1e-3.
  int prec = 6;
  for (char buf[64]; prec < 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    const double back = std::strtod(buf, nullptr);
    if (back == v || back * du.si_factor == value_si) break;
  }
  return formatQuantity(value_si, kind, prec);
}

std::string formatQuantity(double value_si, UnitKind kind, int digits) {
  const DisplayUnit du = displayUnitOf(kind);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", std::clamp(digits, 1, 17), value_si / du.si_factor);
  std::string out = buf;
  if (!du.symbol.empty()) out += " " + std::string(du.symbol);
  return out;
}

}  // namespace powderbed
