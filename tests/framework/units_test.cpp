#include <gtest/gtest.h>

#include <cmath>

#include "powderbed/expression.hpp"
#include "powderbed/units.hpp"

using namespace powderbed;

namespace {
Quantity q(const char* s) {
  return evaluateExpression(s);
}
}  // namespace

TEST(Units, ConvertsTheSpecsQuantitiesToSi) {
  EXPECT_DOUBLE_EQ(q("150 um").value, 150e-6);
  EXPECT_EQ(q("150 um").dim, dimensionOf(UnitKind::kLength));
  EXPECT_DOUBLE_EQ(q("0.1 m/s").value, 0.1);
  EXPECT_EQ(q("0.1 m/s").dim, dimensionOf(UnitKind::kVelocity));
  EXPECT_DOUBLE_EQ(q("3.9 MPa").value, 3.9e6);
  EXPECT_EQ(q("3.9 MPa").dim, dimensionOf(UnitKind::kPressure));
  EXPECT_DOUBLE_EQ(q("0.02 mJ/m^2").value, 0.02e-3);
  EXPECT_EQ(q("0.02 mJ/m^2").dim, dimensionOf(UnitKind::kSurfaceEnergy));
  EXPECT_DOUBLE_EQ(q("20 %").value, 0.2);
  EXPECT_TRUE(q("20 %").dim.dimensionless());
  EXPECT_DOUBLE_EQ(q("1020 kg/m^3").value, 1020.0);
  EXPECT_EQ(q("1020 kg/m^3").dim, dimensionOf(UnitKind::kDensity));
  EXPECT_DOUBLE_EQ(q("9.8 m/s^2").value, 9.8);
  EXPECT_EQ(q("9.8 m/s^2").dim, dimensionOf(UnitKind::kAcceleration));
  EXPECT_DOUBLE_EQ(q("5e-9 s").value, 5e-9);
  EXPECT_DOUBLE_EQ(q("10 mm").value, 0.01);
  EXPECT_DOUBLE_EQ(q("2 kPa").value, 2000.0);
  EXPECT_DOUBLE_EQ(q("1.3e-22 J").value, 1.3e-22);
  EXPECT_DOUBLE_EQ(q("1 min").value, 60.0);
  EXPECT_DOUBLE_EQ(q("3 ms").value, 3e-3);
}

TEST(Units, AnglesSpinsAndCompoundUnits) {
  EXPECT_NEAR(q("90 deg").value, M_PI / 2, 1e-15);
  EXPECT_NEAR(q("60 rpm").value, 2 * M_PI, 1e-12);
  EXPECT_EQ(q("60 rpm").dim, dimensionOf(UnitKind::kAngularVelocity));
  EXPECT_DOUBLE_EQ(q("10 rad/s").value, 10.0);
  EXPECT_EQ(q("2 N m").dim, dimensionOf(UnitKind::kTorque));
  EXPECT_EQ(q("2 N.m").dim, dimensionOf(UnitKind::kTorque));
  EXPECT_DOUBLE_EQ(q("7800 kg.m^-3").value, 7800.0);
  EXPECT_EQ(q("7800 kg.m^-3").dim, dimensionOf(UnitKind::kDensity));
  EXPECT_DOUBLE_EQ(q("5 N s/m").value, 5.0);
  EXPECT_EQ(q("5 N s/m").dim, dimensionOf(UnitKind::kDamping));
}

TEST(Units, MicroSignsAndBareNumbers) {
  EXPECT_DOUBLE_EQ(q("8 \xC2\xB5m").value, 8e-6);  // micro sign
  EXPECT_DOUBLE_EQ(q("8 \xCE\xBCm").value, 8e-6);  // Greek mu
  EXPECT_DOUBLE_EQ(q("0.5").value, 0.5);
  EXPECT_TRUE(q("0.5").dim.dimensionless());
  EXPECT_DOUBLE_EQ(q(".25").value, 0.25);
}

TEST(Units, LookupRejectsNonUnits) {
  EXPECT_FALSE(lookupUnitSymbol("umm"));
  EXPECT_FALSE(lookupUnitSymbol("kdeg"));  // no prefix on degrees
  EXPECT_FALSE(lookupUnitSymbol("x"));
  ASSERT_TRUE(lookupUnitSymbol("GPa"));
  EXPECT_DOUBLE_EQ(lookupUnitSymbol("GPa")->factor, 1e9);
}

TEST(Units, FormatsInTheKindsDisplayUnitAndRoundTrips) {
  EXPECT_EQ(formatQuantity(150e-6, UnitKind::kLength), "150 um");
  EXPECT_EQ(formatQuantity(3.9e6, UnitKind::kPressure), "3.9 MPa");
  EXPECT_EQ(formatQuantity(0.2, UnitKind::kFraction), "20 %");
  EXPECT_EQ(formatQuantity(2e-5, UnitKind::kSurfaceEnergy), "0.02 mJ/m^2");
  // 1e-3 / 1e-6 is 1000.0000000000001, but "1000 um" reads back to 1e-3 exactly.
  EXPECT_EQ(formatQuantity(1e-3, UnitKind::kLength), "1000 um");
  // To a number of digits, for a message's derived values.
  EXPECT_EQ(formatQuantity(0.3999999999999999, UnitKind::kFraction, 6), "40 %");
  EXPECT_EQ(formatQuantity(0.3999999999999999, UnitKind::kFraction), "39.99999999999999 %");
  EXPECT_EQ(formatQuantity(2.273164096145561e-3, UnitKind::kLength, 6), "2273.16 um");
  EXPECT_EQ(q("1000 um").value, 1e-3);
  EXPECT_EQ(formatQuantity(0.3, UnitKind::kLength), "300000 um");
  for (double v : {1.0 / 3.0, 123.456e-6, 7.1e-9}) {
    const std::string s = formatQuantity(v, UnitKind::kLength);
    EXPECT_NEAR(q(s.c_str()).value, v, 1e-15 * v) << s;
  }
}

TEST(Units, DescribesDimensions) {
  EXPECT_EQ(describeDimension(dimensionOf(UnitKind::kVelocity)), "velocity (m/s)");
  EXPECT_EQ(siSymbol(dimensionOf(UnitKind::kDensity)), "kg/m^3");
  EXPECT_EQ(siSymbol(Dimension{}), "1");
}
