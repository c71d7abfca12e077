#include <gtest/gtest.h>

#include <cmath>

#include "powderbed/expression.hpp"

using namespace powderbed;

namespace {
// The message and column of the error an expression raises.
std::pair<std::string, std::size_t> errorOf(const char* text, const VariableScope& vars = {}) {
  try {
    evaluateExpression(text, vars);
  } catch (const ExpressionError& e) {
    return {e.what(), e.column()};
  }
  ADD_FAILURE() << "no error for '" << text << "'";
  return {"", 0};
}
}  // namespace

TEST(Expression, ArithmeticWithUnitsAndVariables) {
  VariableScope v{{"index", {2.0, {}}}, {"r", {25e-6, {1, 0, 0, 0}}}};
  EXPECT_DOUBLE_EQ(evaluateExpression("index * 150 um", v).value, 300e-6);
  EXPECT_DOUBLE_EQ(evaluateExpression("-(index + 1) * 150 um", v).value, -450e-6);
  EXPECT_DOUBLE_EQ(evaluateExpression("1 mm + 50 um").value, 1.05e-3);
  EXPECT_DOUBLE_EQ(evaluateExpression("2 m * 3").value, 6.0);
  EXPECT_DOUBLE_EQ(evaluateExpression("2 m * index", v).value, 4.0);
  EXPECT_DOUBLE_EQ(evaluateExpression("0.1 m/s / (10 mm)").value, 10.0);
  EXPECT_NEAR(evaluateExpression("sqrt(8) * r", v).value, std::sqrt(8.0) * 25e-6, 1e-20);
  EXPECT_DOUBLE_EQ(evaluateExpression("sqrt(4 m^2)").value, 2.0);
  EXPECT_EQ(evaluateExpression("sqrt(4 m^2)").dim, (Dimension{1, 0, 0, 0}));
  EXPECT_DOUBLE_EQ(evaluateExpression("min(3 um, 2 um, 5 um)").value, 2e-6);
  EXPECT_DOUBLE_EQ(evaluateExpression("max(1, 4)").value, 4.0);
  EXPECT_DOUBLE_EQ(evaluateExpression("abs(-2 s)").value, 2.0);
  EXPECT_DOUBLE_EQ(evaluateExpression("2^10").value, 1024.0);
  EXPECT_DOUBLE_EQ(evaluateExpression("(2 m)^2").value, 4.0);
  EXPECT_EQ(evaluateExpression("(2 m)^2").dim, (Dimension{2, 0, 0, 0}));
  EXPECT_NEAR(evaluateExpression("2 * pi").value, 2 * M_PI, 1e-15);
  // Units bind tighter than division: 1 / (2 s).
  EXPECT_DOUBLE_EQ(evaluateExpression("1 / 2 s").value, 0.5);
  EXPECT_EQ(evaluateExpression("1 / 2 s").dim, (Dimension{0, 0, -1, 0}));
}

TEST(Expression, EveryErrorPathNamesTheProblemAndColumn) {
  auto e = errorOf("150 umm");
  EXPECT_NE(e.first.find("unknown unit 'umm'"), std::string::npos) << e.first;
  EXPECT_EQ(e.second, 4u);
  e = errorOf("1 m + 1 s");
  EXPECT_NE(e.first.find("cannot combine length (m) with time (s)"), std::string::npos) << e.first;
  EXPECT_EQ(e.second, 4u);
  e = errorOf("");
  EXPECT_NE(e.first.find("empty"), std::string::npos);
  e = errorOf("2 * layer");
  EXPECT_NE(e.first.find("unknown variable 'layer'"), std::string::npos);
  EXPECT_EQ(e.second, 4u);
  e = errorOf("2 *");
  EXPECT_NE(e.first.find("ends too early"), std::string::npos);
  e = errorOf("(1 m");
  EXPECT_NE(e.first.find("missing ')'"), std::string::npos);
  e = errorOf("(1 m)^1.5");
  EXPECT_NE(e.first.find("integer power"), std::string::npos);
  e = errorOf("1 m^x");
  EXPECT_NE(e.first.find("small integer"), std::string::npos);
  e = errorOf("1 / 0");
  EXPECT_NE(e.first.find("division by zero"), std::string::npos);
  e = errorOf("1e999");
  EXPECT_NE(e.first.find("not finite"), std::string::npos);
  e = errorOf("sqrt(1 m)");
  EXPECT_NE(e.first.find("no whole dimension"), std::string::npos);
  e = errorOf("sqrt(-1)");
  EXPECT_NE(e.first.find("negative"), std::string::npos);
  e = errorOf("um");
  EXPECT_NE(e.first.find("needs a number before it"), std::string::npos);
  e = errorOf("foo(1)");
  EXPECT_NE(e.first.find("unknown function 'foo'"), std::string::npos);
  e = errorOf("1 m 2");
  EXPECT_NE(e.first.find("unexpected '2'"), std::string::npos);
  e = errorOf("3 # 4");
  EXPECT_NE(e.first.find("unexpected character '#'"), std::string::npos);
  EXPECT_EQ(e.second, 2u);
  e = errorOf("2^(1 m)");
  EXPECT_NE(e.first.find("exponent must be dimensionless"), std::string::npos);
  e = errorOf("min(1 m, 1 s)");
  EXPECT_NE(e.first.find("differ in dimension"), std::string::npos);
  e = errorOf("sqrt(1, 2)");
  EXPECT_NE(e.first.find("takes 1 argument"), std::string::npos);
}

// 10,000 parentheses or 400,000 signs are refused with a sentence, not a stack overflow;
// 200 levels are still fine.
TEST(Expression, DeepNestingIsRefusedNotAStackOverflow) {
  const std::string parens = std::string(10000, '(') + "1" + std::string(10000, ')');
  auto e = errorOf(parens.c_str());
  EXPECT_NE(e.first.find("nested more than 256 deep"), std::string::npos) << e.first.substr(0, 200);
  const std::string signs = std::string(400000, '-') + "1";
  e = errorOf(signs.c_str());
  EXPECT_NE(e.first.find("nested more than 256 deep"), std::string::npos);
  const std::string ok = std::string(200, '(') + "2 m" + std::string(200, ')');
  EXPECT_DOUBLE_EQ(evaluateExpression(ok).value, 2.0);
  EXPECT_DOUBLE_EQ(evaluateExpression(std::string(201, '-') + "1").value, -1.0);
}
