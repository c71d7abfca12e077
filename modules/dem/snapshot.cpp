// What the engine reports of its state: kinetic energy, contacts, the coordination
// number (Eq. 19) and the bed snapshot (bodies, contacts, walls) as a framework product.
#include "engine_impl.hpp"

namespace powderbed::dem {

double Engine::kineticEnergy() const {
  const Impl& m = *impl_;
  const BodyStore& b = m.b;
  double e = 0.0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    e += 0.5 * b.mass[i] * (b.vx[i] * b.vx[i] + b.vy[i] * b.vy[i] + b.vz[i] * b.vz[i]);
    if (b.kind[i] == BodyKind::kClump) {
      const double q[4] = {b.qw[i], b.qx[i], b.qy[i], b.qz[i]};
      const double L[3] = {m.lx[i], m.ly[i], m.lz[i]};
      double pi[3];
      toBody(q, L, pi);
      e += 0.5 * (pi[0] * pi[0] / b.ix[i] + pi[1] * pi[1] / b.iy[i] + pi[2] * pi[2] / b.iz[i]);
    } else {
      e += 0.5 * b.ix[i] * (b.wx[i] * b.wx[i] + b.wy[i] * b.wy[i] + b.wz[i] * b.wz[i]);
    }
  }
  return e;
}

double Engine::translationalKineticEnergy() const {
  const BodyStore& b = impl_->b;
  double e = 0.0;
  for (std::size_t i = 0; i < b.size(); ++i)
    e += 0.5 * b.mass[i] * (b.vx[i] * b.vx[i] + b.vy[i] * b.vy[i] + b.vz[i] * b.vz[i]);
  return e;
}

std::size_t Engine::contactCount() const {
  std::size_t c = 0;
  for (const auto& P : impl_->pl.pairs)
    c += P.touch;
  for (const auto& R : impl_->fib.es_res)
    c += R.touch;
  for (const auto& R : impl_->fib.ss_res)
    c += R.touch;
  return c;
}

Engine::Speeds Engine::particleSpeeds(double rolling_slip, double above_speed) const {
  const BodyStore& b = impl_->b;
  const std::vector<std::uint8_t> rolls =
      rolling_slip >= 0.0 ? impl_->rollingFreely(rolling_slip) : std::vector<std::uint8_t>();
  Speeds out;
  double sum = 0.0;
  auto add = [&](double vx, double vy, double vz, bool rolling, double x, double y, double z) {
    const double v = std::sqrt(vx * vx + vy * vy + vz * vz);
    if (rolling && v >= rolling_slip) {  // at rest on a wall is not rolling
      out.rolling_max = std::max(out.rolling_max, v);
      ++out.rolling;
      return;
    }
    if (v > out.max) out.max = v, out.fastest_at = {x, y, z};
    if (above_speed >= 0.0 && v >= above_speed) ++out.above;
    sum += v;
    ++out.particles;
  };
  auto rollsNow = [&](std::size_t i) { return !rolls.empty() && rolls[i] != 0; };
  // A fibre's mass and momentum, summed over its nodes in body order; where it is: its
  // first node (a mean over nodes on either side of a periodic edge would be neither).
  std::vector<double> fm(b.fibreCount(), 0.0), fp(3 * b.fibreCount(), 0.0),
      fx(3 * b.fibreCount(), 0.0);
  std::vector<char> fstill(b.fibreCount(), 0), frolls(b.fibreCount(), 0), fseen(b.fibreCount(), 0);
  for (std::size_t i = 0; i < b.size(); ++i) {
    const bool still = (b.flags[i] & (kBodyRemoved | kBodyFrozen)) != 0;
    if (b.kind[i] == BodyKind::kFibreNode && b.fibre[i] >= 0) {
      const auto f = static_cast<std::size_t>(b.fibre[i]);
      fstill[f] |= static_cast<char>(still);
      frolls[f] |= static_cast<char>(rollsNow(i));
      fm[f] += b.mass[i];
      fp[3 * f] += b.mass[i] * b.vx[i];
      fp[3 * f + 1] += b.mass[i] * b.vy[i];
      fp[3 * f + 2] += b.mass[i] * b.vz[i];
      if (!fseen[f]) {
        fseen[f] = 1;
        fx[3 * f] = b.px[i], fx[3 * f + 1] = b.py[i], fx[3 * f + 2] = b.pz[i];
      }
    } else if (!still) {
      add(b.vx[i], b.vy[i], b.vz[i], rollsNow(i), b.px[i], b.py[i], b.pz[i]);
    }
  }
  for (std::size_t f = 0; f < b.fibreCount(); ++f)
    if (fm[f] > 0 && !fstill[f])
      add(fp[3 * f] / fm[f], fp[3 * f + 1] / fm[f], fp[3 * f + 2] / fm[f], frolls[f] != 0,
          fx[3 * f], fx[3 * f + 1], fx[3 * f + 2]);
  out.mean = out.particles ? sum / static_cast<double>(out.particles) : 0.0;
  return out;
}

double Engine::coordinationNumber() const {
  const BodyStore& b = impl_->b;
  // Particles: every body still in, a fibre's nodes one particle (a fibre leaves whole).
  const std::size_t n =
      b.particleCount([&](std::size_t i) { return !(b.flags[i] & kBodyRemoved); });
  return n ? 2.0 * static_cast<double>(contactCount()) / static_cast<double>(n) : 0.0;
}

BedProduct Engine::snapshot() const {
  const Impl& m = *impl_;
  BedProduct bed;
  bed.bodies = m.b;
  bed.time = m.time;
  bed.engine_state = std::make_shared<const EngineState>(state());
  bed.periodic = m.s.periodic;
  for (int k = 0; k < 3; ++k) {
    bed.domain_min[k] = m.s.periodic[k] ? m.s.periodic_lo[k] : 0.0;
    bed.domain_max[k] = m.s.periodic[k] ? m.s.periodic_hi[k] : 0.0;
  }
  for (std::size_t p = 0; p < m.pl.pairs.size(); ++p) {
    const auto& P = m.pl.pairs[p];
    if (!P.touch) continue;
    const auto a = P.a, bb = P.b;
    const auto sh = m.shift(P);
    const double dx = m.el.es[bb].x + sh[0] - m.el.es[a].x,
                 dy = m.el.es[bb].y + sh[1] - m.el.es[a].y,
                 dz = m.el.es[bb].z + sh[2] - m.el.es[a].z;
    const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double n[3] = {dx / d, dy / d, dz / d};
    const double ca = m.el.e_r[a] - 0.5 * (m.el.e_r[a] + m.el.e_r[bb] - d);
    bed.contacts.body_a.push_back(m.el.e_body[a]);
    bed.contacts.body_b.push_back(m.el.e_body[bb]);
    bed.contacts.point.push_back(
        {m.el.es[a].x + n[0] * ca, m.el.es[a].y + n[1] * ca, m.el.es[a].z + n[2] * ca});
    // The tangential part is orthogonal to n, so the normal part is (F.n) n.
    const double* f = m.pl.pair_f[p].data();
    const double fn = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
    const std::array<double, 3> fnv{fn * n[0], fn * n[1], fn * n[2]};
    bed.contacts.normal_force.push_back(fnv);
    bed.contacts.tangential_force.push_back({f[0] - fnv[0], f[1] - fnv[1], f[2] - fnv[2]});
  }
  // Segment contacts: side b is the fibre node nearer the virtual sphere.
  auto addSeg = [&](std::int32_t body_a, std::size_t k, double xi, const Impl::SegResult& R) {
    const std::int32_t node = xi < 0.5 ? m.b.bond_a[k] : m.b.bond_b[k];
    bed.contacts.body_a.push_back(body_a);
    bed.contacts.body_b.push_back(node);
    bed.contacts.point.push_back({R.point[0], R.point[1], R.point[2]});
    const double* f = R.f;
    const double fn = f[0] * R.n[0] + f[1] * R.n[1] + f[2] * R.n[2];
    const std::array<double, 3> fnv{fn * R.n[0], fn * R.n[1], fn * R.n[2]};
    bed.contacts.normal_force.push_back(fnv);
    bed.contacts.tangential_force.push_back({f[0] - fnv[0], f[1] - fnv[1], f[2] - fnv[2]});
  };
  for (std::size_t p = 0; p < m.fib.es_pairs.size(); ++p)
    if (m.fib.es_res[p].touch)
      addSeg(m.el.e_body[m.fib.es_pairs[p].a], static_cast<std::size_t>(m.fib.es_pairs[p].s),
             m.fib.es_res[p].xb, m.fib.es_res[p]);
  for (std::size_t p = 0; p < m.fib.ss_pairs.size(); ++p)
    if (m.fib.ss_res[p].touch) {
      const std::size_t k1 = static_cast<std::size_t>(m.fib.ss_pairs[p].a);
      addSeg(m.fib.ss_res[p].xa < 0.5 ? m.b.bond_a[k1] : m.b.bond_b[k1],
             static_cast<std::size_t>(m.fib.ss_pairs[p].s), m.fib.ss_res[p].xb, m.fib.ss_res[p]);
    }
  for (const auto& w : m.wl.walls) {
    WallState ws;
    ws.name = w.spec.name;
    ws.shape = w.spec.shape == WallSpec::Shape::kPlane ? "plane"
               : w.spec.shape == WallSpec::Shape::kBox ? "box"
                                                       : "cylinder";
    ws.position = w.spec.position;
    ws.direction = w.spec.direction;
    ws.half_extent = w.spec.half_extent;
    ws.radius = w.spec.radius;
    ws.half_length = w.spec.half_length;
    ws.inside = w.spec.inside;
    ws.force = w.force;
    ws.torque = w.torque;
    bed.walls.push_back(ws);
  }
  return bed;
}

}  // namespace powderbed::dem
