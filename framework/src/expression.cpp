#include "powderbed/expression.hpp"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <vector>

namespace powderbed {
namespace {

enum class Tok { kNumber, kIdent, kOp, kEnd };

struct Token {
  Tok kind;
  std::string text;
  double number = 0.0;
  std::size_t column = 0;
};

bool isIdentStart(unsigned char c) {
  return std::isalpha(c) || c == '_' || c >= 0x80;
}
bool isIdentChar(unsigned char c) {
  return std::isalnum(c) || c == '_' || c >= 0x80;
}

std::vector<Token> tokenize(std::string_view s) {
  std::vector<Token> out;
  std::size_t i = 0;
  while (i < s.size()) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (std::isspace(c)) {
      ++i;
      continue;
    }
    if (std::isdigit(c) ||
        (c == '.' && i + 1 < s.size() && std::isdigit((unsigned char)s[i + 1]))) {
      // strtod would also accept "inf", hex and so on; scan the decimal form by hand.
      std::size_t j = i;
      while (j < s.size() && std::isdigit((unsigned char)s[j]))
        ++j;
      if (j < s.size() && s[j] == '.') {
        ++j;
        while (j < s.size() && std::isdigit((unsigned char)s[j]))
          ++j;
      }
      if (j < s.size() && (s[j] == 'e' || s[j] == 'E')) {
        std::size_t k = j + 1;
        if (k < s.size() && (s[k] == '+' || s[k] == '-')) ++k;
        if (k < s.size() && std::isdigit((unsigned char)s[k])) {
          while (k < s.size() && std::isdigit((unsigned char)s[k]))
            ++k;
          j = k;
        }
      }
      const std::string text(s.substr(i, j - i));
      out.push_back({Tok::kNumber, text, std::strtod(text.c_str(), nullptr), i});
      i = j;
      continue;
    }
    if (isIdentStart(c)) {
      std::size_t j = i + 1;
      while (j < s.size() && isIdentChar((unsigned char)s[j]))
        ++j;
      out.push_back({Tok::kIdent, std::string(s.substr(i, j - i)), 0.0, i});
      i = j;
      continue;
    }
    if (std::string_view("+-*/^().,%").find(static_cast<char>(c)) != std::string_view::npos) {
      // '%' is a unit symbol; treat it as an identifier so the unit parser sees it.
      out.push_back(
          {c == '%' ? Tok::kIdent : Tok::kOp, std::string(1, static_cast<char>(c)), 0.0, i});
      ++i;
      continue;
    }
    throw ExpressionError("unexpected character '" + std::string(1, static_cast<char>(c)) + "'", i);
  }
  out.push_back({Tok::kEnd, "", 0.0, s.size()});
  return out;
}

class Parser {
 public:
  Parser(std::string_view text, const VariableScope& vars) : toks_(tokenize(text)), vars_(vars) {}

  bool dimensioned() const { return dimensioned_; }

  Quantity parse() {
    if (peek().kind == Tok::kEnd) throw ExpressionError("empty value", 0);
    Quantity q = expr();
    if (peek().kind != Tok::kEnd)
      throw ExpressionError("unexpected '" + peek().text + "'", peek().column);
    if (!std::isfinite(q.value)) throw ExpressionError("value is not finite", 0);
    return q;
  }

 private:
  const Token& peek(std::size_t ahead = 0) const {
    return toks_[std::min(pos_ + ahead, toks_.size() - 1)];
  }
  const Token& next() { return toks_[pos_ < toks_.size() - 1 ? pos_++ : pos_]; }
  bool isOp(const Token& t, char c) const { return t.kind == Tok::kOp && t.text[0] == c; }

  void requireSame(const Quantity& a, const Quantity& b, const Token& op) {
    if (a.dim != b.dim)
      throw ExpressionError("cannot combine " + describeDimension(a.dim) + " with " +
                                describeDimension(b.dim) + " by '" + op.text + "'",
                            op.column);
  }

  Quantity expr() {
    Quantity q = term();
    while (isOp(peek(), '+') || isOp(peek(), '-')) {
      const Token op = next();
      Quantity r = term();
      requireSame(q, r, op);
      q.value = op.text[0] == '+' ? q.value + r.value : q.value - r.value;
    }
    return q;
  }

  Quantity term() {
    Quantity q = unary();
    while (isOp(peek(), '*') || isOp(peek(), '/')) {
      const Token op = next();
      Quantity r = unary();
      if (op.text[0] == '*') {
        q = {q.value * r.value, q.dim * r.dim};
      } else {
        if (r.value == 0.0) throw ExpressionError("division by zero", op.column);
        q = {q.value / r.value, q.dim / r.dim};
      }
    }
    return q;
  }

  // Every recursion (parentheses, signs, powers, calls) passes through unary(): the depth
  // is bounded here, so that no input overflows the stack.
  static constexpr int kMaxDepth = 256;
  struct Deeper {
    int& d;
    Deeper(int& depth, const Token& at) : d(depth) {
      if (++d > kMaxDepth)
        throw ExpressionError("the expression is nested more than " + std::to_string(kMaxDepth) +
                                  " deep (parentheses, signs or powers)",
                              at.column);
    }
    ~Deeper() { --d; }
  };
  int depth_ = 0;

  Quantity unary() {
    const Deeper guard(depth_, peek());
    if (isOp(peek(), '-')) {
      next();
      Quantity q = unary();
      q.value = -q.value;
      return q;
    }
    if (isOp(peek(), '+')) {
      next();
      return unary();
    }
    return power();
  }

  Quantity power() {
    Quantity base = primary();
    if (!isOp(peek(), '^')) return base;
    const Token op = next();
    Quantity e = unary();
    if (!e.dim.dimensionless())
      throw ExpressionError("an exponent must be dimensionless", op.column);
    if (base.dim.dimensionless()) return {std::pow(base.value, e.value), base.dim};
    const double n = std::round(e.value);
    if (n != e.value || std::abs(n) > 9)
      throw ExpressionError("a quantity with units can only be raised to a small integer power",
                            op.column);
    return {std::pow(base.value, n), base.dim.pow(static_cast<int>(n))};
  }

  Quantity primary() {
    const Token& t = peek();
    if (t.kind == Tok::kNumber) {
      next();
      Quantity q{t.number, {}};
      applyUnits(q);
      return q;
    }
    if (isOp(t, '(')) {
      next();
      Quantity q = expr();
      if (!isOp(peek(), ')')) throw ExpressionError("missing ')'", peek().column);
      next();
      return q;
    }
    if (t.kind == Tok::kIdent) {
      const Token id = next();
      if (isOp(peek(), '(')) return call(id);
      if (id.text == "pi") return {M_PI, {}};
      auto it = vars_.find(id.text);
      if (it != vars_.end()) {
        dimensioned_ = dimensioned_ || !it->second.dim.dimensionless();
        return it->second;
      }
      if (lookupUnitSymbol(id.text))
        throw ExpressionError(
            "unit '" + id.text + "' needs a number before it (e.g. '1 " + id.text + "')",
            id.column);
      throw ExpressionError("unknown variable '" + id.text + "'", id.column);
    }
    if (t.kind == Tok::kEnd) throw ExpressionError("value ends too early", t.column);
    throw ExpressionError("unexpected '" + t.text + "'", t.column);
  }

  Quantity call(const Token& fn) {
    next();  // '('
    std::vector<Quantity> args;
    if (!isOp(peek(), ')')) {
      args.push_back(expr());
      while (isOp(peek(), ',')) {
        next();
        args.push_back(expr());
      }
    }
    if (!isOp(peek(), ')')) throw ExpressionError("missing ')'", peek().column);
    next();
    auto need = [&](std::size_t n) {
      if (args.size() != n)
        throw ExpressionError(fn.text + "() takes " + std::to_string(n) + " argument(s)",
                              fn.column);
    };
    if (fn.text == "sqrt") {
      need(1);
      const Dimension d = args[0].dim;
      if (d.length % 2 || d.mass % 2 || d.time % 2 || d.temperature % 2)
        throw ExpressionError("sqrt() of " + describeDimension(d) + " has no whole dimension",
                              fn.column);
      if (args[0].value < 0) throw ExpressionError("sqrt() of a negative value", fn.column);
      return {std::sqrt(args[0].value),
              {static_cast<std::int8_t>(d.length / 2), static_cast<std::int8_t>(d.mass / 2),
               static_cast<std::int8_t>(d.time / 2), static_cast<std::int8_t>(d.temperature / 2)}};
    }
    if (fn.text == "abs") {
      need(1);
      return {std::abs(args[0].value), args[0].dim};
    }
    if (fn.text == "min" || fn.text == "max") {
      if (args.empty()) throw ExpressionError(fn.text + "() needs arguments", fn.column);
      Quantity q = args[0];
      for (std::size_t i = 1; i < args.size(); ++i) {
        if (args[i].dim != q.dim)
          throw ExpressionError(fn.text + "() arguments differ in dimension", fn.column);
        q.value =
            fn.text == "min" ? std::min(q.value, args[i].value) : std::max(q.value, args[i].value);
      }
      return q;
    }
    throw ExpressionError("unknown function '" + fn.text + "'", fn.column);
  }

  // After a number: an optional unit expression, e.g. "mJ/m^2", "N m", "kg.m^-3".
  // A '*' '/' or '.' only belongs to the unit if a unit symbol follows it; otherwise it
  // is left to the arithmetic ("2 m * 3").
  void applyUnits(Quantity& q) {
    bool first = true;
    while (true) {
      std::size_t sym_at = pos_;
      bool divide = false;
      if (!first) {
        const Token& t = peek();
        if (isOp(t, '*') || isOp(t, '.') || isOp(t, '/')) {
          divide = isOp(t, '/');
          sym_at = pos_ + 1;
        }
      }
      const Token& s = toks_[std::min(sym_at, toks_.size() - 1)];
      if (s.kind != Tok::kIdent) return;
      const auto unit = lookupUnitSymbol(s.text);
      if (!unit) {
        // An identifier straight after a number must be a unit (or a typo of one);
        // after an operator it may be a variable ("2 m * index").
        if (first) throw ExpressionError("unknown unit '" + s.text + "'", s.column);
        return;
      }
      pos_ = sym_at + 1;
      dimensioned_ = true;
      int exponent = 1;
      if (isOp(peek(), '^')) {
        const Token caret = next();
        int sign = 1;
        if (isOp(peek(), '-')) {
          next();
          sign = -1;
        }
        const Token& n = peek();
        if (n.kind != Tok::kNumber || n.number != std::round(n.number) || n.number > 9)
          throw ExpressionError("a unit power must be a small integer", caret.column);
        next();
        exponent = sign * static_cast<int>(n.number);
      }
      if (divide) exponent = -exponent;
      q.value *= std::pow(unit->factor, exponent);
      q.dim = q.dim * unit->dim.pow(exponent);
      first = false;
    }
  }

  std::vector<Token> toks_;
  std::size_t pos_ = 0;
  const VariableScope& vars_;
  bool dimensioned_ = false;
};

}  // namespace

Quantity evaluateExpression(std::string_view text, const VariableScope& variables,
                            bool* dimensioned) {
  Parser p(text, variables);
  const Quantity q = p.parse();
  if (dimensioned) *dimensioned = p.dimensioned();
  return q;
}

}  // namespace powderbed
