#include "powderbed/body_primitives.hpp"

#include <cmath>

#include "powderbed/geometry.hpp"
#include "powderbed/mass_properties.hpp"
#include "powderbed/vec3.hpp"

namespace powderbed {
namespace {
using V3 = Vec3;
using vec::add;
using vec::lerp;
using vec::norm;
using vec::sub;
}  // namespace

double primitiveGap(const Primitive& p, const Primitive& q, V3* normal) {
  double s = 0.0, t = 0.0;
  const bool ps = p.a == p.b, qs = q.a == q.b;
  if (ps && qs) {
  } else if (ps) {
    t = closestParameterOnSegment(q.a, q.b, p.a);
  } else if (qs) {
    s = closestParameterOnSegment(p.a, p.b, q.a);
  } else {
    const SegmentClosest c = closestPointsOnSegments(p.a, p.b, q.a, q.b);
    s = c.s, t = c.t;
  }
  const V3 d = sub(lerp(p.a, p.b, s), lerp(q.a, q.b, t));
  const double dist = norm(d);
  if (normal) *normal = dist > 0 ? V3{d[0] / dist, d[1] / dist, d[2] / dist} : V3{0, 0, 1};
  return dist - p.r - q.r;
}

std::vector<ParticlePrimitives> particlePrimitives(const BodyStore& b, const PeriodicFrame& frame,
                                                   double scale) {
  std::vector<ParticlePrimitives> out;
  out.reserve(b.size());
  // Wraps a particle into [lo, hi) on the periodic axes by its reference point.
  auto wrap = [&](ParticlePrimitives& p, const V3& ref) {
    for (int k = 0; k < 3; ++k) {
      if (!frame.periodic[k]) continue;
      const double lo = frame.lo[k] * scale, L = (frame.hi[k] - frame.lo[k]) * scale;
      if (!(L > 0.0)) continue;
      const double shift = -std::floor((ref[k] - lo) / L) * L;
      for (auto& q : p.prims)
        q.a[k] += shift, q.b[k] += shift;
    }
  };
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (b.flags[i] & kBodyRemoved) continue;
    // Fibre nodes go with their fibre's capsules; a fibre of one node (no bond) is a sphere.
    if (b.kind[i] == BodyKind::kFibreNode && b.fibre[i] >= 0 &&
        b.fibre_bond_count[static_cast<std::size_t>(b.fibre[i])] > 0)
      continue;
    const V3 c{b.px[i] * scale, b.py[i] * scale, b.pz[i] * scale};
    const auto body = static_cast<std::int32_t>(i);
    ParticlePrimitives p;
    p.body = body;
    if (b.kind[i] == BodyKind::kClump) {
      const auto first = static_cast<std::size_t>(b.member_first[i]);
      for (std::size_t m = first; m < first + static_cast<std::size_t>(b.member_count[i]); ++m) {
        const V3 o = rotate({b.qw[i], b.qx[i], b.qy[i], b.qz[i]},
                            {b.member_ox[m], b.member_oy[m], b.member_oz[m]});
        const V3 q{c[0] + o[0] * scale, c[1] + o[1] * scale, c[2] + o[2] * scale};
        p.prims.push_back({q, q, b.member_r[m] * scale, body});
      }
    } else {
      p.prims.push_back({c, c, b.radius[i] * scale, body});  // sphere, or a free node
    }
    wrap(p, c);
    out.push_back(std::move(p));
  }
  for (std::size_t f = 0; f < b.fibreCount(); ++f) {
    const auto first = static_cast<std::size_t>(b.fibre_first_bond[f]);
    const auto count = static_cast<std::size_t>(b.fibre_bond_count[f]);
    if (count == 0 || (b.flags[static_cast<std::size_t>(b.bond_a[first])] & kBodyRemoved)) continue;
    ParticlePrimitives p;
    p.fibre = static_cast<std::int32_t>(f);
    p.body = b.bond_a[first];
    const double r = b.fibre_radius[f] * scale;
    const auto n0 = static_cast<std::size_t>(b.bond_a[first]);
    V3 prev{b.px[n0] * scale, b.py[n0] * scale, b.pz[n0] * scale};
    const V3 ref = prev;
    for (std::size_t k = first; k < first + count; ++k) {
      const auto nb = static_cast<std::size_t>(b.bond_b[k]);
      V3 q{b.px[nb] * scale, b.py[nb] * scale, b.pz[nb] * scale};
      for (int ax = 0; ax < 3; ++ax)
        if (frame.periodic[ax]) {
          const double L = (frame.hi[ax] - frame.lo[ax]) * scale;
          if (L > 0.0) q[ax] -= std::round((q[ax] - prev[ax]) / L) * L;
        }
      p.prims.push_back({prev, q, r, b.bond_a[k]});
      prev = q;
    }
    wrap(p, ref);
    out.push_back(std::move(p));
  }
  return out;
}

void storePrimitives(const BodyStore& bodies, std::vector<Primitive>& prims,
                     std::vector<std::int32_t>& owner) {
  for (const auto& p : particlePrimitives(bodies))
    for (const Primitive& q : p.prims) {
      prims.push_back(q);
      owner.push_back(q.body);
    }
}

}  // namespace powderbed
