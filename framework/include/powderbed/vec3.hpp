// A point or vector in 3-D as the framework passes it (std::array<double, 3>) and the few
// operations the geometry outside the engine needs, inline. The engine keeps its
// coordinates in separate x, y, z arrays (structure of arrays, for vectorised loops) and
// does its arithmetic on scalars.
#pragma once

#include <array>
#include <cmath>

namespace powderbed {

using Vec3 = std::array<double, 3>;

namespace vec {
inline Vec3 add(const Vec3& a, const Vec3& b) {
  return {a[0] + b[0], a[1] + b[1], a[2] + b[2]};
}
inline Vec3 sub(const Vec3& a, const Vec3& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
inline double dot(const Vec3& a, const Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
inline double norm(const Vec3& a) {
  return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
}
/// a + t (b - a).
inline Vec3 lerp(const Vec3& a, const Vec3& b, double t) {
  return {a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])};
}
}  // namespace vec

}  // namespace powderbed
