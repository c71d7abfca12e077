#include "powderbed/body_primitives.hpp"

#include <cmath>

#include "powderbed/geometry.hpp"
#include "powderbed/mass_properties.hpp"

namespace powderbed {
namespace {

using V3 = std::array<double, 3>;
inline V3 add(const V3& a, const V3& b) {
  return {a[0] + b[0], a[1] + b[1], a[2] + b[2]};
}
inline V3 sub(const V3& a, const V3& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
inline V3 lerp(const V3& a, const V3& b, double t) {
  return {a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])};
}
inline double norm(const V3& a) {
  return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
}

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

void storePrimitives(const BodyStore& bs, std::vector<Primitive>& prims,
                     std::vector<std::int32_t>& owner) {
  for (std::size_t i = 0; i < bs.size(); ++i) {
    const V3 c{bs.px[i], bs.py[i], bs.pz[i]};
    if (bs.kind[i] == BodyKind::kSphere) {
      prims.push_back({c, c, bs.radius[i]});
      owner.push_back(static_cast<std::int32_t>(i));
    } else if (bs.kind[i] == BodyKind::kClump) {
      const std::array<double, 4> q{bs.qw[i], bs.qx[i], bs.qy[i], bs.qz[i]};
      for (int m = bs.member_first[i]; m < bs.member_first[i] + bs.member_count[i]; ++m) {
        const V3 w = add(c, rotate(q, {bs.member_ox[m], bs.member_oy[m], bs.member_oz[m]}));
        prims.push_back({w, w, bs.member_r[m]});
        owner.push_back(static_cast<std::int32_t>(i));
      }
    }
  }
  for (std::size_t b = 0; b < bs.bondCount(); ++b) {
    const int i = bs.bond_a[b], j = bs.bond_b[b];
    prims.push_back({{bs.px[i], bs.py[i], bs.pz[i]}, {bs.px[j], bs.py[j], bs.pz[j]}, bs.radius[i]});
    owner.push_back(i);
  }
  // A fibre without bonds (one node) is still a sphere.
  for (std::size_t i = 0; i < bs.size(); ++i)
    if (bs.kind[i] == BodyKind::kFibreNode && bs.fibre[i] >= 0 &&
        bs.fibre_bond_count[bs.fibre[i]] == 0) {
      const V3 c{bs.px[i], bs.py[i], bs.pz[i]};
      prims.push_back({c, c, bs.radius[i]});
      owner.push_back(static_cast<std::int32_t>(i));
    }
}

}  // namespace powderbed
