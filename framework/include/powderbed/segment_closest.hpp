// Closest points of segments, inline: the DEM engine's fibre contacts call these for
// every segment pair at every step, and the generator's placement test uses them too.
#pragma once

#include <algorithm>
#include <array>

namespace powderbed {

/// Closest points of two segments P(s) = p0 + s (p1 - p0) and Q(t) = q0 + t (q1 - q0),
/// s, t in [0, 1]. Robust for parallel, crossing, touching and degenerate (zero-length)
/// segments; for parallel segments the midpoint of the overlapping range is returned so
/// the answer does not jump between the ends.
struct SegmentClosest {
  double s = 0.0, t = 0.0;
  double distance_squared = 0.0;
};

namespace segment_detail {
using V3 = std::array<double, 3>;
inline double dot3(const V3& a, const V3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
inline V3 sub3(const V3& a, const V3& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
}  // namespace segment_detail

/// Parameter in [0, 1] of the point of segment a-b closest to p.
inline double closestParameterOnSegment(const std::array<double, 3>& a,
                                        const std::array<double, 3>& b,
                                        const std::array<double, 3>& p) {
  using namespace segment_detail;
  const V3 ab = sub3(b, a);
  const double len2 = dot3(ab, ab);
  if (len2 <= 0.0) return 0.0;
  return std::clamp(dot3(sub3(p, a), ab) / len2, 0.0, 1.0);
}

inline SegmentClosest closestPointsOnSegments(const std::array<double, 3>& p0,
                                              const std::array<double, 3>& p1,
                                              const std::array<double, 3>& q0,
                                              const std::array<double, 3>& q1) {
  using namespace segment_detail;
  const V3 d1 = sub3(p1, p0), d2 = sub3(q1, q0), r = sub3(p0, q0);
  const double a = dot3(d1, d1), e = dot3(d2, d2), f = dot3(d2, r);
  const double tiny = 1e-300;
  double s = 0.0, t = 0.0;
  if (a <= tiny && e <= tiny) {
    s = t = 0.0;
  } else if (a <= tiny) {
    s = 0.0;
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = dot3(d1, r);
    if (e <= tiny) {
      t = 0.0;
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = dot3(d1, d2);
      const double denom = a * e - b * b;  // >= 0, ~0 when parallel
      if (denom > 1e-12 * a * e) {
        s = std::clamp((b * f - c * e) / denom, 0.0, 1.0);
        t = (b * s + f) / e;
        if (t < 0.0) {
          t = 0.0;
          s = std::clamp(-c / a, 0.0, 1.0);
        } else if (t > 1.0) {
          t = 1.0;
          s = std::clamp((b - c) / a, 0.0, 1.0);
        }
      } else {
        // Parallel: project Q's ends onto P and take the middle of the shared range.
        const double sa = -c / a, sb = (b - c) / a;
        const double lo = std::max(0.0, std::min(sa, sb)), hi = std::min(1.0, std::max(sa, sb));
        if (lo <= hi) {
          s = 0.5 * (lo + hi);
        } else {
          s = std::clamp(0.5 * (sa + sb), 0.0, 1.0);
        }
        // Point on Q closest to P(s).
        const V3 ps{p0[0] + s * d1[0], p0[1] + s * d1[1], p0[2] + s * d1[2]};
        t = closestParameterOnSegment(q0, q1, ps);
        // And back, so an end-to-end gap gets the true closest pair.
        const V3 qt{q0[0] + t * d2[0], q0[1] + t * d2[1], q0[2] + t * d2[2]};
        s = closestParameterOnSegment(p0, p1, qt);
      }
    }
  }
  SegmentClosest out;
  out.s = s;
  out.t = t;
  const V3 ps{p0[0] + s * d1[0], p0[1] + s * d1[1], p0[2] + s * d1[2]};
  const V3 qt{q0[0] + t * d2[0], q0[1] + t * d2[1], q0[2] + t * d2[2]};
  const V3 dd = sub3(ps, qt);
  out.distance_squared = dot3(dd, dd);
  return out;
}

}  // namespace powderbed
