// What the two cores a benchmark runs on are right now, in two probes of about 0.1 s:
// - the same streaming through L1-sized arrays on one thread and on two at once: two
//   cores give 2x, two hardware threads of one core (a hypervisor may put a guest's two
//   vCPUs there) share its L1 and give about 1x;
// - the one-way latency of a cache line handed between the two threads: tens of ns
//   between cores that share a last-level cache, about 250 ns between dies.
// A hypervisor moves vCPUs between minutes, and the DEM engine's two-thread speed-up on
// this project's machine followed the handoff (bench/README.md), so core_bench prints
// both and dem_bench puts them on each two-thread line (`l1_pair_speedup=`, `handoff_ns=`).
#pragma once

#include <omp.h>

#include <algorithm>
#include <atomic>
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

/// The wall time of `threads` threads each running work() at once (a double it returns
/// is kept, so that the work is not optimised away), best of `repeat`.
template <class Work>
double bestWallOnThreads(int threads, int repeat, Work&& work) {
  static volatile double sink = 0.0;
  double best = 1e300;
  for (int r = 0; r < repeat; ++r) {
    double wall = 0.0;
#pragma omp parallel num_threads(threads)
    {
#pragma omp barrier
      const double t0 = omp_get_wtime();
      const double v = work();
#pragma omp barrier
#pragma omp master
      {
        wall = omp_get_wtime() - t0;
        sink = sink + v;
      }
    }
    best = std::min(best, wall);
  }
  return best;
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
  auto best = [&](int threads) {
    return bestWallOnThreads(threads, repeat, [&] { return triadWork(n, passes); });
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

// One cache line handed back and forth between the two threads: the one-way latency, in
// ns, of the transfers every parallel loop makes where a thread reads what the other wrote
// (two cores sharing a last-level cache hand over in tens of ns, cores on different
// dies of a chip in over a hundred).
inline double handoffNs(long round_trips, int repeat) {
  double best = 1e300;
  for (int r = 0; r < repeat; ++r) {
    alignas(64) std::atomic<long> turn{0};
    double wall = 0.0;
#pragma omp parallel num_threads(2)
    {
      const long me = omp_get_thread_num();
#pragma omp barrier
      const double t0 = omp_get_wtime();
      for (long k = me; k < 2 * round_trips; k += 2) {
        while (turn.load(std::memory_order_acquire) != k) {
        }
        turn.store(k + 1, std::memory_order_release);
      }
#pragma omp barrier
#pragma omp master
      wall = omp_get_wtime() - t0;
    }
    best = std::min(best, wall);
  }
  return best / (2.0 * static_cast<double>(round_trips)) * 1e9;
}

/// The handoff probe dem_bench runs beside its figures (about 0.1 s).
inline double handoffNsNow() {
  return handoffNs(100000, 3);
}

}  // namespace powderbed::bench
