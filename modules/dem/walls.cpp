// Walls: planes, boxes and cylinders with prescribed motion (wall_geometry.hpp), their
// contact history per (element, wall), and the loads on them.
#include "engine_impl.hpp"

namespace powderbed::dem {

using engine_detail::elementKey;

void Engine::Impl::clearWallContact(std::size_t k) {
  if (!wl.w_touch[k]) return;
  wl.w_touch[k] = 0;
  wl.w_ux[k] = wl.w_uy[k] = wl.w_uz[k] = 0.0;
  for (int d = 0; d < 3; ++d)
    wl.w_f[3 * k + d] = wl.w_t[3 * k + d] = 0.0;
}

// The force of wall w on element e, within its reach (on its body: force sf, torque st),
// and the wall's share in w_f / w_t for the wall totals.
inline void Engine::Impl::elementWallForce(std::size_t e, std::size_t w, double sf[3],
                                           double st[3]) {
  const std::size_t nw = wl.walls.size();
  const std::int32_t i = el.e_body[e];
  const double p[3] = {el.es[e].x, el.es[e].y, el.es[e].z};
  const std::size_t k = e * nw + w;
  const WallState& W = wl.walls[w];
  WallContact c;
  if (!wallContact(wl.wall_frames[w], p, el.e_r[e], c)) {
    clearWallContact(k);
    return;
  }
  wl.w_touch[k] = 1;
  // The wall is body b: n points from the element (a) to the wall.
  const WallPoint q = wallPoint(e, i, W.spec, p, c);
  const double *arm = q.arm, *rw = q.rw, *vrel = q.vrel;
  const double w_body[3] = {b.wx[i], b.wy[i], b.wz[i]};
  const auto& om = W.spec.angular_velocity;
  double u[3] = {wl.w_ux[k], wl.w_uy[k], wl.w_uz[k]};
  const ContactForce f =
      hertzMindlinForce(c.normal, c.overlap, vrel, el.e_r[e], b.mass[i],
                        mats.pair(b.material[i], W.spec.material), dt, s.cohesion, u);
  wl.w_ux[k] = u[0], wl.w_uy[k] = u[1], wl.w_uz[k] = u[2];
  for (int d = 0; d < 3; ++d)
    sf[d] += f.f[d];
  double t[3];
  momentOf(arm, f.f, t);
  for (int d = 0; d < 3; ++d)
    st[d] += t[d];
  // On the wall: the opposite force, torque about the wall's position.
  wl.w_f[3 * k] = -f.f[0], wl.w_f[3 * k + 1] = -f.f[1], wl.w_f[3 * k + 2] = -f.f[2];
  reactionMomentOf(rw, f.f, &wl.w_t[3 * k]);
  const MaterialPair& mp = mats.pair(b.material[i], W.spec.material);
  if (mp.rolling_friction > 0.0) {
    double ta[3] = {0, 0, 0}, tw[3] = {0, 0, 0};
    addRollingTorque(mp.rolling_friction, el.e_r[e], f.elastic, c.normal, w_body, om.data(), ta,
                     tw);
    for (int d = 0; d < 3; ++d)
      st[d] += ta[d], wl.w_t[3 * k + d] += tw[d];
  }
}

bool Engine::Impl::wallNearStale() const {
  if (!wl.wall_near_valid || wl.wall_pos_at_near.size() != wl.walls.size()) return true;
  const double limit = 0.25 * skin * skin;  // half the skin, squared
  for (std::size_t w = 0; w < wl.walls.size(); ++w) {
    const auto& p = wl.walls[w].spec.position;
    const auto& q = wl.wall_pos_at_near[w];
    const double dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
    if (dx * dx + dy * dy + dz * dz > limit) return true;
  }
  return false;
}

void Engine::Impl::refreshWallNear() {
  const std::size_t ne = el.e_body.size(), nw = wl.walls.size();
  std::uint64_t always = 0;
  for (std::size_t w = 0; w < nw && w < 64; ++w) {
    const auto& om = wl.walls[w].spec.angular_velocity;
    const double wn = std::sqrt(om[0] * om[0] + om[1] * om[1] + om[2] * om[2]);
    if (wn == 0.0) continue;
    bool own_axis = false;
    if (wl.walls[w].spec.shape == WallSpec::Shape::kCylinder) {
      const auto& a = wl.wall_frames[w].direction;
      const double along = (om[0] * a[0] + om[1] * a[1] + om[2] * a[2]) / wn;
      own_axis = std::abs(std::abs(along) - 1.0) < 1e-12;
    }
    if (!own_axis) always |= std::uint64_t{1} << w;
  }
  wl.e_wall_near.assign(ne, 0);
  forEach(ne, [&](std::size_t e) {
    const double p[3] = {el.es[e].x, el.es[e].y, el.es[e].z};
    std::uint64_t bits = always;
    WallContact c;
    for (std::size_t w = 0; w < nw && w < 64; ++w)
      if (wallContact(wl.wall_frames[w], p, el.e_r[e] + skin, c)) bits |= std::uint64_t{1} << w;
    wl.e_wall_near[e] = bits;
  });
  wl.wn_elem.clear(), wl.wn_wall.clear(), wl.wn_bodies.clear(), wl.wn_start.clear();
  for (std::size_t i = 0; i < b.size(); ++i) {
    const std::size_t before = wl.wn_elem.size();
    const std::int32_t e0 = el.body_e_first[i], e1 = e0 + el.body_e_count[i];
    for (std::int32_t e = e0; e < e1; ++e)
      for (std::size_t w = 0; w < nw; ++w)
        if (w >= 64 || ((wl.e_wall_near[static_cast<std::size_t>(e)] >> w) & 1u)) {
          wl.wn_elem.push_back(e);
          wl.wn_wall.push_back(static_cast<std::int32_t>(w));
        }
    if (wl.wn_elem.size() > before) {
      wl.wn_bodies.push_back(static_cast<std::int32_t>(i));
      wl.wn_start.push_back(static_cast<std::int32_t>(before));
    }
  }
  wl.wn_start.push_back(static_cast<std::int32_t>(wl.wn_elem.size()));
  // A touching pair out of reach now (a wall that jumped, or a rebuild that moved the
  // elements: reach covers every contact a step can make) ends its contact, as a pair
  // that misses does.
  for (std::size_t e = 0; e < ne; ++e)
    for (std::size_t w = 0; w < nw && w < 64; ++w)
      if (!((wl.e_wall_near[e] >> w) & 1u)) clearWallContact(e * nw + w);
  wl.wall_pos_at_near.resize(nw);
  for (std::size_t w = 0; w < nw; ++w)
    wl.wall_pos_at_near[w] = wl.walls[w].spec.position;
  wl.wall_near_valid = true;
}

// Wall totals, summed in element order (the same for any thread count).
// Wall totals, summed in element order (the same for any thread count): the pairs within
// reach are in that order, and only they can touch.
void Engine::Impl::sumWallLoads() {
  const std::size_t nw = wl.walls.size();
  for (auto& W : wl.walls)
    W.force = {0, 0, 0}, W.torque = {0, 0, 0};
  for (std::size_t r = 0; r < wl.wn_elem.size(); ++r) {
    const std::size_t w = static_cast<std::size_t>(wl.wn_wall[r]);
    const std::size_t k = static_cast<std::size_t>(wl.wn_elem[r]) * nw + w;
    if (!wl.w_touch[k]) continue;  // holds zeros
    auto& F = wl.walls[w].force;
    auto& T = wl.walls[w].torque;
    for (int d = 0; d < 3; ++d)
      F[d] += wl.w_f[3 * k + d], T[d] += wl.w_t[3 * k + d];
  }
}

void Engine::Impl::refreshWallFrames() {
  wl.wall_frames.resize(wl.walls.size());
  for (std::size_t w = 0; w < wl.walls.size(); ++w)
    wl.wall_frames[w] = wallFrame(wl.walls[w].spec, wl.walls[w].q);
}

// Wall forces, per body over its elements and walls in order, for the bodies within
// reach of a wall. A removed body's contacts end.
void Engine::Impl::addWallForces() {
  if (wl.walls.empty()) return;
  const std::size_t nw = wl.walls.size();
  // The bodies near a wall are a few hundred scattered over the body arrays, and each
  // reads a dozen of them: perf put most of this loop's time on those loads. The next
  // bodies' lines are asked for four bodies ahead (the walls' share of a --figure7 step:
  // 9.2 % -> 7.5 % and 7.7 % -> 7.2 % in two sets of alternating rounds).
  const std::size_t nq = wl.wn_bodies.size();
  forEach(nq, [&](std::size_t q) {
    if (q + 4 < nq) {
      const std::size_t i4 = static_cast<std::size_t>(wl.wn_bodies[q + 4]);
      const std::size_t e4 = static_cast<std::size_t>(wl.wn_elem[wl.wn_start[q + 4]]);
      for (const double* a : {&b.px[i4], &b.py[i4], &b.pz[i4], &b.vx[i4], &b.vy[i4], &b.vz[i4],
                              &b.wx[i4], &b.wy[i4], &b.wz[i4], &b.mass[i4]})
        __builtin_prefetch(a);
      __builtin_prefetch(&acc[i4]);
      __builtin_prefetch(&el.es[e4]);
      __builtin_prefetch(&wl.w_ux[e4 * nw]);
      __builtin_prefetch(&wl.w_uy[e4 * nw]);
      __builtin_prefetch(&wl.w_uz[e4 * nw]);
      __builtin_prefetch(&wl.w_f[3 * e4 * nw]);
      __builtin_prefetch(&wl.w_t[3 * e4 * nw]);
    }
    const std::size_t i = static_cast<std::size_t>(wl.wn_bodies[q]);
    const std::int32_t r0 = wl.wn_start[q], r1 = wl.wn_start[q + 1];
    if (b.flags[i] & kBodyRemoved) {
      for (std::int32_t r = r0; r < r1; ++r)
        clearWallContact(static_cast<std::size_t>(wl.wn_elem[r]) * nw +
                         static_cast<std::size_t>(wl.wn_wall[r]));
      return;
    }
    double F[3] = {acc[i].fx, acc[i].fy, acc[i].fz}, T[3] = {acc[i].tx, acc[i].ty, acc[i].tz};
    for (std::int32_t r = r0; r < r1; ++r)
      elementWallForce(static_cast<std::size_t>(wl.wn_elem[r]),
                       static_cast<std::size_t>(wl.wn_wall[r]), F, T);
    acc[i].fx = F[0], acc[i].fy = F[1], acc[i].fz = F[2];
    acc[i].tx = T[0], acc[i].ty = T[1], acc[i].tz = T[2];
  });
}

void Engine::Impl::moveWalls() {
  for (auto& W : wl.walls) {
    for (int k = 0; k < 3; ++k)
      W.spec.position[k] += dt * W.spec.velocity[k];
    const auto& w = W.spec.angular_velocity;
    const double wn = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    if (wn > 0) {
      const double a = 0.5 * wn * dt, sa = std::sin(a) / wn;
      const std::array<double, 4> r{std::cos(a), w[0] * sa, w[1] * sa, w[2] * sa};
      const auto& q = W.q;
      W.q = {r[0] * q[0] - r[1] * q[1] - r[2] * q[2] - r[3] * q[3],
             r[0] * q[1] + r[1] * q[0] + r[2] * q[3] - r[3] * q[2],
             r[0] * q[2] - r[1] * q[3] + r[2] * q[0] + r[3] * q[1],
             r[0] * q[3] + r[1] * q[2] - r[2] * q[1] + r[3] * q[0]};
    }
  }
}

}  // namespace powderbed::dem
