// Whether the two cores a benchmark runs on are two cores right now: the same streaming
// through L1-sized arrays on one thread and on two at once. Two cores give 2x; two
// hardware threads of one core (a hypervisor may put the two vCPUs of a guest there, and
// move them between minutes) share its L1 and give 1x or less. core_bench prints it, and
// dem_bench puts it on each two-thread line (`l1_pair_speedup=`), so that a figure
// carries the state of the machine it was measured on.
#pragma once

#include <omp.h>

#include <algorithm>
#include <cstddef>
#include <vector>

namespace powderbed::bench {

/// a = b + s c over arrays of n doubles, `passes` times; returns a value the caller keeps.
inline double triadWork(std::size_t n, long passes) {
  std::vector<double> a(n, 0.0), b(n, 1.0), c(n, 2.0);
  const double s = 0.5;
  for (long p = 0; p < passes; ++p) {
    for (std::size_t i = 0; i < n; ++i)
      a[i] = b[i] + s * c[i];
    b[static_cast<std::size_t>(p) % n] = a[static_cast<std::size_t>(p + 1) % n];
  }
  return a[n / 2];
}

struct StreamRates {
  double one = 0, two = 0;  ///< GB/s: one thread alone, and both threads together
  double speedup() const { return one > 0 ? two / one : 0.0; }
};

/// The triad over three arrays of `bytes_per_array` each, `bytes_per_thread` moved by each
/// thread, on one thread and then on two at once; best of `repeat` each.
inline StreamRates streamRates(std::size_t bytes_per_array, double bytes_per_thread, int repeat) {
  const std::size_t n = std::max<std::size_t>(1, bytes_per_array / sizeof(double));
  const long passes = std::max(1L, static_cast<long>(bytes_per_thread / (24.0 * n)));
  const double bytes = 24.0 * static_cast<double>(n) * static_cast<double>(passes);
  static volatile double sink = 0.0;
  auto best = [&](int threads) {
    double w = 1e300;
    for (int r = 0; r < repeat; ++r) {
      double wall = 0.0;
#pragma omp parallel num_threads(threads)
      {
#pragma omp barrier
        const double t0 = omp_get_wtime();
        const double v = triadWork(n, passes);
#pragma omp barrier
#pragma omp master
        {
          wall = omp_get_wtime() - t0;
          sink = sink + v;
        }
      }
      w = std::min(w, wall);
    }
    return w;
  };
  StreamRates r;
  r.one = bytes / best(1) / 1e9;
  r.two = 2.0 * bytes / best(2) / 1e9;
  return r;
}

/// The L1 probe dem_bench runs beside its figures (about 0.1 s).
inline double l1PairSpeedup() {
  return streamRates(8 * 1024, 4e8, 3).speedup();
}

}  // namespace powderbed::bench
