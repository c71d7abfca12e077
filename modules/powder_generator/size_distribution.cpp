#include "size_distribution.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "powderbed/units.hpp"

namespace powderbed {

double SizeDistribution::power_integral(double a, double b, int p) {
  if (p == -1) return std::log(b / a);
  return (std::pow(b, p + 1) - std::pow(a, p + 1)) / (p + 1);
}

SizeDistribution SizeDistribution::fromKnots(std::vector<double> size,
                                             std::vector<double> cumulative, SizeBasis basis,
                                             const std::string& source) {
  auto fail = [&](const std::string& msg) { throw std::invalid_argument(source + ": " + msg); };
  if (size.size() != cumulative.size()) fail("sizes and cumulative fractions differ in number");
  if (size.size() < 2) fail("a size distribution needs at least two rows (class edges)");
  for (std::size_t i = 0; i < size.size(); ++i) {
    const std::string row = "row " + std::to_string(i + 1) + " of the table";
    if (!std::isfinite(size[i]) || size[i] <= 0)
      fail(row + ": size " + std::to_string(size[i]) + " m is not positive");
    if (!std::isfinite(cumulative[i]) || cumulative[i] < -1e-12 || cumulative[i] > 1 + 1e-12)
      fail(row + ": cumulative fraction " + std::to_string(cumulative[i]) +
           " lies outside 0..100 %");
    if (i > 0 && size[i] <= size[i - 1]) fail(row + ": sizes must increase from row to row");
    if (i > 0 && cumulative[i] < cumulative[i - 1])
      fail(row + ": the cumulative fraction decreases");
  }
  const double q0 = cumulative.front(), q1 = cumulative.back();
  if (!(q1 > q0)) fail("the cumulative fraction never rises: the table holds no particles");
  SizeDistribution s;
  s.source_ = source;
  s.basis_ = static_cast<int>(basis);
  // Leading and trailing classes with nothing in them are dropped.
  std::size_t first = 0, last = size.size() - 1;
  while (first + 1 < size.size() && cumulative[first + 1] <= q0)
    ++first;
  while (last > 0 && cumulative[last - 1] >= q1)
    --last;
  for (std::size_t i = first; i <= last; ++i) {
    s.d_.push_back(size[i]);
  }
  const std::size_t n = s.d_.size() - 1;
  s.density_.resize(n);
  s.cum0_.assign(n + 1, 0.0);
  s.cum3_.assign(n + 1, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    const double dq = (cumulative[first + k + 1] - cumulative[first + k]) / (q1 - q0);
    s.density_[k] = dq / (s.d_[k + 1] - s.d_[k]);
    const double a = s.d_[k], b = s.d_[k + 1];
    const int r = s.basis_;
    s.cum0_[k + 1] = s.cum0_[k] + s.density_[k] * power_integral(a, b, -r);
    s.cum3_[k + 1] = s.cum3_[k] + s.density_[k] * power_integral(a, b, 3 - r);
  }
  return s;
}

SizeDistribution SizeDistribution::truncatedAbove(double hi) const {
  if (hi >= d_.back()) return *this;
  if (!(hi > d_.front())) {
    char msg[160];
    std::snprintf(msg, sizeof msg,
                  ": a cut at %.6g um leaves nothing: its smallest size is %.6g um", hi * 1e6,
                  d_.front() * 1e6);
    throw std::invalid_argument(source_ + msg);
  }
  std::vector<double> size, cumulative;
  for (double d : d_)
    if (d < hi) size.push_back(d), cumulative.push_back(cdf(d, basis_));
  size.push_back(hi);
  cumulative.push_back(cdf(hi, basis_));
  return fromKnots(size, cumulative, static_cast<SizeBasis>(basis_), source_);
}

SizeDistribution SizeDistribution::scaled(double factor) const {
  if (!(factor > 0.0)) throw std::invalid_argument(source_ + ": a size scale must be positive");
  std::vector<double> size, cumulative;
  for (double d : d_)
    size.push_back(d * factor), cumulative.push_back(cdf(d, basis_));
  return fromKnots(size, cumulative, static_cast<SizeBasis>(basis_), source_);
}

SizeDistribution SizeDistribution::fromCsv(const std::filesystem::path& file, SizeBasis basis) {
  std::ifstream in(file);
  if (!in) throw std::invalid_argument(file.string() + ": cannot open the size distribution file");
  std::string line;
  int lineno = 0;
  double size_scale = 0.0, cum_scale = 0.0;
  std::vector<double> size, cum;
  auto where = [&]() { return file.string() + ":" + std::to_string(lineno); };
  auto unitOf = [&](const std::string& column, bool length) {
    const auto open = column.find('['), close = column.find(']');
    if (open == std::string::npos || close == std::string::npos || close < open)
      throw std::invalid_argument(where() + ": header column '" + column +
                                  "' has no unit in brackets, e.g. 'size [um]'");
    std::string unit = column.substr(open + 1, close - open - 1);
    unit.erase(0, unit.find_first_not_of(' '));
    unit.erase(unit.find_last_not_of(' ') + 1);
    if (!length && unit == "1") return 1.0;
    const auto u = lookupUnitSymbol(unit);
    const Dimension want = length ? Dimension{1, 0, 0, 0} : Dimension{};
    if (!u || u->dim != want)
      throw std::invalid_argument(where() + ": column '" + column + "' needs " +
                                  (length ? "a length unit such as um" : "% or 1 (fraction)"));
    return u->factor;
  };
  while (std::getline(in, line)) {
    ++lineno;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::vector<std::string> cols;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) {
      c.erase(0, c.find_first_not_of(" \t\r"));
      c.erase(c.find_last_not_of(" \t\r") + 1);
      cols.push_back(c);
    }
    if (cols.size() != 2)
      throw std::invalid_argument(where() + ": expected two columns (size, cumulative), found " +
                                  std::to_string(cols.size()));
    if (size_scale == 0.0) {
      size_scale = unitOf(cols[0], true);
      cum_scale = unitOf(cols[1], false);
      continue;
    }
    double v[2];
    for (int k = 0; k < 2; ++k) {
      std::size_t used = 0;
      try {
        v[k] = std::stod(cols[k], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || cols[k].find_first_not_of(" \t\r", used) != std::string::npos)
        throw std::invalid_argument(where() + ": '" + cols[k] + "' is not a number");
    }
    if (v[0] <= 0) throw std::invalid_argument(where() + ": size " + cols[0] + " is not positive");
    if (v[1] * cum_scale < -1e-12 || v[1] * cum_scale > 1 + 1e-12)
      throw std::invalid_argument(where() + ": cumulative fraction " + cols[1] +
                                  " lies outside 0..100 %");
    size.push_back(v[0] * size_scale);
    cum.push_back(v[1] * cum_scale);
  }
  if (size_scale == 0.0) throw std::invalid_argument(file.string() + ": the table is empty");
  if (size.empty()) throw std::invalid_argument(file.string() + ": the table has no rows");
  return fromKnots(size, cum, basis, file.string());
}

SizeDistribution SizeDistribution::lognormal(double median, double sigma, SizeBasis basis,
                                             double lo, double hi) {
  if (!(median > 0)) throw std::invalid_argument("log-normal median must be > 0");
  if (!(sigma > 0)) throw std::invalid_argument("log-normal sigma must be > 0");
  if (!(lo > 0 && hi > lo)) throw std::invalid_argument("log-normal bounds must be 0 < lo < hi");
  // Fine knots in log d: the piecewise-linear CDF differs from the analytic one by
  // less than 1e-6 with 4000 classes over any practical range.
  const int n = 4000;
  std::vector<double> d(n + 1), q(n + 1);
  for (int i = 0; i <= n; ++i) {
    d[i] = lo * std::pow(hi / lo, static_cast<double>(i) / n);
    q[i] = 0.5 * std::erfc(-(std::log(d[i] / median)) / (sigma * std::sqrt(2.0)));
  }
  d[n] = hi;
  return fromKnots(d, q, basis, "log-normal");
}

double SizeDistribution::cdf(double d, int basis) const {
  const auto& cum = basis == 0 ? cum0_ : cum3_;
  if (d <= d_.front()) return 0.0;
  if (d >= d_.back()) return 1.0;
  const auto k =
      static_cast<std::size_t>(std::upper_bound(d_.begin(), d_.end(), d) - d_.begin()) - 1;
  const int p = (basis == 0 ? 0 : 3) - basis_;
  return (cum[k] + density_[k] * power_integral(d_[k], d, p)) / cum.back();
}

double SizeDistribution::quantile(double q, int basis) const {
  double a = d_.front(), b = d_.back();
  for (int it = 0; it < 200 && b - a > 1e-15 * b; ++it) {
    const double m = 0.5 * (a + b);
    (cdf(m, basis) < q ? a : b) = m;
  }
  return 0.5 * (a + b);
}

double SizeDistribution::sample(std::mt19937_64& rng) const {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double target = u(rng) * cum0_.back();
  auto k = static_cast<std::size_t>(std::upper_bound(cum0_.begin(), cum0_.end(), target) -
                                    cum0_.begin());
  k = std::min(std::max<std::size_t>(k, 1), cum0_.size() - 1) - 1;
  while (k + 1 < cum0_.size() - 1 && density_[k] <= 0)
    ++k;
  const double a = d_[k], b = d_[k + 1];
  const double v = std::clamp(u(rng), 0.0, 1.0);
  if (basis_ == 0) return a + v * (b - a);  // uniform number density in the class
  // Number density ~ d^-3: invert (a^-2 - x^-2) / (a^-2 - b^-2) = v.
  const double ia = 1.0 / (a * a), ib = 1.0 / (b * b);
  return 1.0 / std::sqrt(ia - v * (ia - ib));
}

double ksCritical1Percent(std::size_t n) {
  return 1.6276 / std::sqrt(static_cast<double>(n));
}

}  // namespace powderbed
