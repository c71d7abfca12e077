// What two threads can gain on this machine at best, whatever the code: the same work on
// one thread and on two at once (each thread its own copy), for floating-point throughput
// and for streaming through L1-, L2- and memory-sized arrays. Two independent cores give
// 2x on all of them; two hardware threads of one core (SMT siblings behind two vCPUs), a
// host that shares the cores with other guests, or one memory channel give less, and the
// DEM engine cannot beat the figure of the resource it is bound by.
//
//   build/bin/core_bench [--repeat N]
//
// prints, per case, `case=core_<what> threads=T rate=R unit=U speedup=S` (S = two
// threads' total rate over one thread's; best of N runs each), and the one-way latency of
// a cache line handed between the two threads (`case=core_handoff`).
#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "core_probe.hpp"

using namespace powderbed;

namespace {

volatile double g_sink = 0.0;

// 32 independent multiply-add chains: bound by the FP units' throughput, not latency.
double fmaWork(long iterations) {
  double a[32];
  for (int k = 0; k < 32; ++k)
    a[k] = 1.0 + 1e-3 * k;
  const double x = 0.999999, y = 1e-7;
  for (long i = 0; i < iterations; ++i)
    for (int k = 0; k < 32; ++k)
      a[k] = a[k] * x + y;
  double s = 0.0;
  for (double v : a)
    s += v;
  return s;
}

// Wall time of `threads` threads each doing fmaWork(iterations) at once, best of `repeat`.
double bestFmaWall(long iterations, int threads, int repeat) {
  return bench::bestWallOnThreads(threads, repeat, [&] { return fmaWork(iterations); });
}

// The FMA work in `regions` parallel regions of `per` iterations each (a fork and a join each, as a
// DEM step has about a dozen): what the team's start and end cost, and how evenly the two threads
// run over tens of microseconds, which the long runs above average out.
double bestWallInRegions(long per, long regions, int threads, int repeat) {
  double best = 1e300;
  for (int r = 0; r < repeat; ++r) {
    const double t0 = omp_get_wtime();
    double v = 0.0;
    for (long k = 0; k < regions; ++k) {
#pragma omp parallel num_threads(threads) reduction(+ : v)
      v += fmaWork(per);
    }
    best = std::min(best, omp_get_wtime() - t0);
    g_sink = g_sink + v;
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  int repeat = 5;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) {
      repeat = std::max(1, std::atoi(argv[++i]));
    } else {
      std::fprintf(stderr, "usage: core_bench [--repeat N]\n");
      return 2;
    }
  }
  const long fma_it = 20000000;
  const double flop = 2.0 * 32.0 * static_cast<double>(fma_it) / 1e9;
  const double w1 = bestFmaWall(fma_it, 1, repeat);
  {
    const double r1 = flop / w1, r2 = 2.0 * flop / bestFmaWall(fma_it, 2, repeat);
    std::printf("case=core_fma threads=1 rate=%.4g unit=gflop_per_s\n", r1);
    std::printf("case=core_fma threads=2 rate=%.4g unit=gflop_per_s speedup=%.3f\n", r2, r2 / r1);
    std::fflush(stdout);
  }
  const struct {
    const char* name;
    std::size_t bytes_per_array;
    double bytes_per_thread;
  } streams[] = {{"core_stream_l1", 8 * 1024, 2e10},
                 {"core_stream_l2", 128 * 1024, 2e10},
                 {"core_stream_memory", 64 * 1024 * 1024, 6e9}};
  for (const auto& c : streams) {
    const bench::StreamRates r = bench::streamRates(c.bytes_per_array, c.bytes_per_thread, repeat);
    std::printf("case=%s threads=1 rate=%.4g unit=gb_per_s\n", c.name, r.one);
    std::printf("case=%s threads=2 rate=%.4g unit=gb_per_s speedup=%.3f\n", c.name, r.two,
                r.speedup());
    std::fflush(stdout);
  }
  // The FMA work in regions of about 5, 20 and 100 us each on one thread.
  const double ns_per_iteration = w1 / static_cast<double>(fma_it) * 1e9;
  for (double us : {5.0, 20.0, 100.0}) {
    const long per = std::max(1L, static_cast<long>(us * 1e3 / ns_per_iteration));
    const long regions = std::max(1L, fma_it / 4 / per);  // a quarter of the long run's work
    const double work = 2.0 * 32.0 * static_cast<double>(per * regions) / 1e9;
    const double r1 = work / bestWallInRegions(per, regions, 1, repeat);
    const double r2 = 2.0 * work / bestWallInRegions(per, regions, 2, repeat);
    std::printf("case=core_fma_regions_%gus threads=1 rate=%.4g unit=gflop_per_s regions=%ld\n", us,
                r1, regions);
    std::printf(
        "case=core_fma_regions_%gus threads=2 rate=%.4g unit=gflop_per_s regions=%ld "
        "speedup=%.3f\n",
        us, r2, regions, r2 / r1);
    std::fflush(stdout);
  }
  std::printf("case=core_handoff threads=2 rate=%.4g unit=ns_one_way\n",
              bench::handoffNs(1000000, repeat));
  return 0;
}
