// Particle size distributions: tabulated (as laser-diffraction instruments export them)
// and log-normal, on a volume or a number basis; sampled by number.
//
// A distribution is held as knots d_0 < ... < d_n of the cumulative fraction Q_r(d) on
// its basis r (0 = number, 3 = volume), linear in d between knots (a uniform density of
// the basis quantity in each size class, as the instruments report classes). Converting
// between bases is exact under that model: the number density in a class is
// proportional to q_r d^-r. "Size" is the particle diameter; for a clump the diameter
// of its smallest enclosing sphere (spec Section 2.2), and a volume basis treats each
// particle's volume as proportional to d^3, as the instrument's equivalent spheres do.
#pragma once

#include <filesystem>
#include <random>
#include <string>
#include <vector>

namespace powderbed {

enum class SizeBasis { kNumber = 0, kVolume = 3 };

class SizeDistribution {
 public:
  /// From knots (sizes in m, strictly increasing; cumulative fractions 0..1,
  /// non-decreasing, first 0 and last 1 after normalisation). Throws
  /// std::invalid_argument with a sentence naming the bad row.
  static SizeDistribution fromKnots(std::vector<double> size, std::vector<double> cumulative,
                                    SizeBasis basis, const std::string& source);
  /// Reads a CSV: '#' comment lines, a header of two columns whose names carry their
  /// units in brackets, e.g. `size [um], cumulative [%]`, then one row per class edge.
  /// Units of the first column: any length; of the second: % or 1 (fraction).
  static SizeDistribution fromCsv(const std::filesystem::path& file, SizeBasis basis);
  /// Log-normal with median `median` and geometric standard deviation exp(sigma) on
  /// `basis`, truncated to [lo, hi].
  static SizeDistribution lognormal(double median, double sigma, SizeBasis basis, double lo,
                                    double hi);

  /// The distribution without its sizes above `hi` (the knots below it and `hi`, on the
  /// same basis, renormalised): the same shape below hi. Itself where hi is at or above
  /// the largest size. Throws std::invalid_argument where hi is at or below the smallest.
  SizeDistribution truncatedAbove(double hi) const;
  /// Every size times `factor` (> 0), the cumulative fractions kept: the same shape on a
  /// scale `factor` times larger (particle volumes factor^3 larger).
  SizeDistribution scaled(double factor) const;
  /// Cumulative number fraction Q0(d) and volume fraction Q3(d).
  double cdfNumber(double d) const { return cdf(d, 0); }
  double cdfVolume(double d) const { return cdf(d, 3); }
  /// Size at cumulative fraction q on the basis (0 or 3): D10, D50, D90.
  double quantile(double q, int basis) const;
  /// Draws one diameter by number.
  double sample(std::mt19937_64& rng) const;

  double minSize() const { return d_.front(); }
  double maxSize() const { return d_.back(); }
  const std::vector<double>& knots() const { return d_; }
  const std::string& source() const { return source_; }

 private:
  double cdf(double d, int basis) const;
  // Integral of d^p over [a, b].
  static double power_integral(double a, double b, int p);
  std::vector<double> d_;
  std::vector<double> density_;      // q_r in each class (per m), r = basis_
  std::vector<double> cum0_, cum3_;  // cumulative number / volume weight at knots
  int basis_ = 3;
  std::string source_;
};

/// Kolmogorov-Smirnov statistic sup |F_n(x) - F(x)| of `samples` against a continuous
/// cumulative distribution `cdf`.
template <class Cdf>
double ksStatistic(std::vector<double> samples, Cdf cdf);

/// Critical value of the one-sample KS statistic at significance 1 % for n samples
/// (asymptotic: 1.6276 / sqrt(n)).
double ksCritical1Percent(std::size_t n);

}  // namespace powderbed

#include <algorithm>
#include <cmath>

template <class Cdf>
double powderbed::ksStatistic(std::vector<double> samples, Cdf cdf) {
  std::sort(samples.begin(), samples.end());
  const double n = static_cast<double>(samples.size());
  double d = 0.0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double f = cdf(samples[i]);
    d = std::max({d, static_cast<double>(i + 1) / n - f, f - static_cast<double>(i) / n});
  }
  return d;
}
