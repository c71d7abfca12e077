// Contacts by overlap (overlap_contacts.hpp): the contact pieces on a hash grid, each
// piece tested against the pieces in the cells its box touches, in every periodic image
// its box reaches.
#include "bed_analyser/overlap_contacts.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "powderbed/cell_grid.hpp"
#include "powderbed/segment_closest.hpp"

namespace powderbed::vdb {

ContactList contactsByOverlap(const BodyStore& bodies, const PeriodicFrame& frame, double gap) {
  // Pieces in world coordinates (m), one periodic image, with their particle.
  struct Piece {
    Primitive p;
    std::size_t particle;
    std::array<double, 3> lo, hi;  // bounding box
  };
  std::vector<Piece> pieces;
  double largest = 0.0;
  const auto particles = particlePrimitives(bodies, frame);
  for (std::size_t k = 0; k < particles.size(); ++k)
    for (const Primitive& q : particles[k].prims) {
      Piece x{q, k, {}, {}};
      for (int c = 0; c < 3; ++c) {
        x.lo[c] = std::min(q.a[c], q.b[c]) - q.r;
        x.hi[c] = std::max(q.a[c], q.b[c]) + q.r;
        largest = std::max(largest, x.hi[c] - x.lo[c]);
      }
      pieces.push_back(x);
    }
  ContactList out;
  if (pieces.empty()) return out;
  CellGrid grid(largest + gap);
  for (std::size_t i = 0; i < pieces.size(); ++i)
    grid.insert(static_cast<int>(i), pieces[i].lo, pieces[i].hi);
  std::array<double, 3> len{};
  for (int c = 0; c < 3; ++c)
    len[c] = frame.periodic[c] ? frame.hi[c] - frame.lo[c] : 0.0;
  std::vector<std::pair<std::size_t, std::size_t>> found;  // (i, j), i < j, one image each
  std::vector<std::array<double, 3>> shift_of;
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    const Piece& P = pieces[i];
    // The images of P whose box, widened by the gap, reaches into the frame.
    for (int sx = -1; sx <= 1; ++sx)
      for (int sy = -1; sy <= 1; ++sy)
        for (int sz = -1; sz <= 1; ++sz) {
          const int s[3] = {sx, sy, sz};
          std::array<double, 3> sh{}, lo{}, hi{};
          bool image = true;
          for (int c = 0; c < 3; ++c) {
            if (s[c] != 0 && len[c] <= 0.0) image = false;
            sh[c] = s[c] * len[c];
            lo[c] = P.lo[c] + sh[c] - gap, hi[c] = P.hi[c] + sh[c] + gap;
          }
          if (!image) continue;
          std::vector<int> seen;
          grid.forCells(lo, hi, [&](std::uint64_t key) {
            const std::vector<int>* ids = grid.at(key);
            if (!ids) return;
            for (int id : *ids) {
              const auto j = static_cast<std::size_t>(id);
              if (j <= i || pieces[j].particle == P.particle) continue;
              if (std::find(seen.begin(), seen.end(), id) != seen.end()) continue;
              seen.push_back(id);
              const Piece& Q = pieces[j];
              Primitive moved = P.p;
              for (int c = 0; c < 3; ++c)
                moved.a[c] += sh[c], moved.b[c] += sh[c];
              std::array<double, 3> n{};
              const double g = primitiveGap(moved, Q.p, &n);
              if (!(g <= gap)) continue;
              // The point midway across the gap, from Q's closest axis point along n.
              const SegmentClosest cl = closestPointsOnSegments(moved.a, moved.b, Q.p.a, Q.p.b);
              std::array<double, 3> point{};
              for (int c = 0; c < 3; ++c) {
                const double q = Q.p.a[c] + cl.t * (Q.p.b[c] - Q.p.a[c]);
                point[c] = q + n[c] * (Q.p.r + 0.5 * g);
              }
              out.body_a.push_back(P.p.body);
              out.body_b.push_back(Q.p.body);
              out.point.push_back(point);
              out.normal_force.push_back({0.0, 0.0, 0.0});
              out.tangential_force.push_back({0.0, 0.0, 0.0});
            }
          });
        }
  }
  return out;
}

}  // namespace powderbed::vdb
