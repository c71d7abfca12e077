// Physical quantities with dimensions, and the unit symbols the config accepts.
//
// Every quantity inside powderbed is SI. The config accepts a number followed by a
// unit expression ("150 um", "0.1 m/s", "3.9 MPa", "0.02 mJ/m^2", "20 %"); a bare
// number means SI. The parser for whole expressions lives in expression.hpp.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace powderbed {

/// Exponents of the base dimensions length, mass, time and temperature.
/// Angles are dimensionless (radian = 1).
struct Dimension {
  std::int8_t length = 0;
  std::int8_t mass = 0;
  std::int8_t time = 0;
  std::int8_t temperature = 0;

  constexpr bool operator==(const Dimension& o) const {
    return length == o.length && mass == o.mass && time == o.time && temperature == o.temperature;
  }
  constexpr bool operator!=(const Dimension& o) const { return !(*this == o); }
  constexpr Dimension operator*(const Dimension& o) const {
    return {static_cast<std::int8_t>(length + o.length), static_cast<std::int8_t>(mass + o.mass),
            static_cast<std::int8_t>(time + o.time),
            static_cast<std::int8_t>(temperature + o.temperature)};
  }
  constexpr Dimension operator/(const Dimension& o) const {
    return {static_cast<std::int8_t>(length - o.length), static_cast<std::int8_t>(mass - o.mass),
            static_cast<std::int8_t>(time - o.time),
            static_cast<std::int8_t>(temperature - o.temperature)};
  }
  constexpr Dimension pow(int n) const {
    return {static_cast<std::int8_t>(length * n), static_cast<std::int8_t>(mass * n),
            static_cast<std::int8_t>(time * n), static_cast<std::int8_t>(temperature * n)};
  }
  constexpr bool dimensionless() const { return *this == Dimension{}; }
};

/// The unit kinds parameters declare. Several kinds may share a dimension
/// (stiffness and surface energy are both kg/s^2); the kind picks the name and
/// the unit used when values are printed.
enum class UnitKind {
  kDimensionless,
  kFraction,  // dimensionless, printed in %, accepts "20 %"
  kAngle,     // dimensionless, printed in deg
  kLength,
  kArea,
  kVolume,
  kMass,
  kTime,
  kVelocity,
  kAcceleration,
  kAngularVelocity,
  kFrequency,
  kForce,
  kTorque,
  kPressure,
  kEnergy,
  kSurfaceEnergy,
  kStiffness,
  kDensity,
  kTemperature,
  kDamping,  // N s/m
};

/// Dimension of a unit kind.
Dimension dimensionOf(UnitKind kind);
/// Lower-case name used in messages and docs ("length", "surface energy").
std::string_view kindName(UnitKind kind);
/// The unit a value of this kind is printed in ("um", "m/s", "MPa") and its SI factor.
struct DisplayUnit {
  std::string_view symbol;
  double si_factor;
};
DisplayUnit displayUnitOf(UnitKind kind);
/// Human description of an arbitrary dimension, e.g. "velocity (m/s)" or "m^2 kg/s".
std::string describeDimension(Dimension d);
/// SI symbol string for a dimension ("m/s", "kg/m^3", "1" for dimensionless).
std::string siSymbol(Dimension d);

/// A value in SI together with its dimension.
struct Quantity {
  double value = 0.0;
  Dimension dim{};
};

/// One unit symbol after prefix resolution, e.g. "mJ" -> {1e-3, energy}.
struct UnitSymbol {
  double factor = 1.0;
  Dimension dim{};
};

/// Resolves one unit symbol with optional SI prefix ("um", "MPa", "kg", "%", "deg").
/// Returns nullopt if the symbol is not a unit.
std::optional<UnitSymbol> lookupUnitSymbol(std::string_view symbol);

/// Formats a SI value in the display unit of a kind with enough digits to round-trip
/// ("150 um", "0.1 m/s", "3.9 MPa").
std::string formatQuantity(double value_si, UnitKind kind);
/// The same to `digits` significant digits, for values derived by arithmetic that a
/// message shows rather than one that must read back ("40 %", not "39.99999999999999 %").
std::string formatQuantity(double value_si, UnitKind kind, int digits);

}  // namespace powderbed
