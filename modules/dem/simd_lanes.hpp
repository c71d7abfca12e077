// One vector register of doubles for the engine's batched loops (GCC vector extensions):
// two lanes in SSE2 on the baseline x86-64, four where the target has AVX. Every operation
// is the IEEE operation of each lane, so a batched loop that does one body's or one
// contact's operations in the same order gives each lane the bits of the one-at-a-time
// code (the dem module is built with -ffp-contract=off: no fused multiply-adds).
#pragma once

#include <cmath>
#include <cstring>

namespace powderbed::dem::lanes {

#ifdef __AVX__
inline constexpr int kLanes = 4;
#else
inline constexpr int kLanes = 2;
#endif

using Vec = double __attribute__((vector_size(sizeof(double) * kLanes)));

inline Vec load(const double* p) {
  Vec v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store(double* p, Vec v) {
  std::memcpy(p, &v, sizeof v);
}
inline Vec splat(double x) {
  return Vec{} + x;
}
inline Vec sqrtOf(Vec x) {
  for (int k = 0; k < kLanes; ++k)
    x[k] = std::sqrt(x[k]);
  return x;
}

}  // namespace powderbed::dem::lanes
