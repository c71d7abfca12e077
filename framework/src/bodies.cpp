#include "powderbed/bodies.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace powderbed {

std::string_view bodyKindName(BodyKind k) {
  switch (k) {
    case BodyKind::kSphere:
      return "sphere";
    case BodyKind::kClump:
      return "clump";
    case BodyKind::kFibreNode:
      return "fibre node";
  }
  return "?";
}

std::size_t BodyStore::pushBody(BodyKind k, std::array<double, 3> p, double r, std::int32_t mat,
                                double m, std::array<double, 3> inertia) {
  const std::size_t i = id.size();
  id.push_back(next_id_++);
  kind.push_back(k);
  material.push_back(mat);
  flags.push_back(0);
  px.push_back(p[0]);
  py.push_back(p[1]);
  pz.push_back(p[2]);
  for (auto* v : {&vx, &vy, &vz, &wx, &wy, &wz, &qx, &qy, &qz})
    v->push_back(0.0);
  qw.push_back(1.0);
  mass.push_back(m);
  ix.push_back(inertia[0]);
  iy.push_back(inertia[1]);
  iz.push_back(inertia[2]);
  radius.push_back(r);
  member_first.push_back(-1);
  member_count.push_back(0);
  fibre.push_back(-1);
  if (index_valid_) index_of_[id.back()] = i;
  return i;
}

std::size_t BodyStore::addSphere(std::array<double, 3> position, double r, std::int32_t mat,
                                 double density) {
  const double m = density * 4.0 / 3.0 * M_PI * r * r * r;
  const double inertia = 0.4 * m * r * r;
  return pushBody(BodyKind::kSphere, position, r, mat, m, {inertia, inertia, inertia});
}

std::size_t BodyStore::addClump(std::array<double, 3> position, std::array<double, 4> q,
                                const std::vector<ClumpMember>& members,
                                const MassProperties& props, std::int32_t mat) {
  if (members.empty()) throw std::invalid_argument("a clump needs at least one member sphere");
  double bounding = 0.0;
  for (const auto& m : members) {
    const double d = std::sqrt(m.offset[0] * m.offset[0] + m.offset[1] * m.offset[1] +
                               m.offset[2] * m.offset[2]);
    bounding = std::max(bounding, d + m.radius);
  }
  const std::size_t i =
      pushBody(BodyKind::kClump, position, bounding, mat, props.mass, props.principal_inertia);
  qw[i] = q[0];
  qx[i] = q[1];
  qy[i] = q[2];
  qz[i] = q[3];
  member_first[i] = static_cast<std::int32_t>(member_r.size());
  member_count[i] = static_cast<std::int32_t>(members.size());
  for (const auto& m : members) {
    member_ox.push_back(m.offset[0]);
    member_oy.push_back(m.offset[1]);
    member_oz.push_back(m.offset[2]);
    member_r.push_back(m.radius);
    member_body.push_back(static_cast<std::int32_t>(i));
  }
  return i;
}

std::size_t BodyStore::addFibre(const std::vector<std::array<double, 3>>& nodes, double r,
                                std::int32_t mat, const std::vector<double>& node_mass,
                                const std::vector<double>& node_inertia) {
  if (nodes.size() < 2) throw std::invalid_argument("a fibre needs at least two nodes");
  if (node_mass.size() != nodes.size() || node_inertia.size() != nodes.size())
    throw std::invalid_argument("a fibre needs one mass and one inertia per node");
  const auto f = static_cast<std::int32_t>(fibre_id.size());
  fibre_id.push_back(next_fibre_id_++);
  fibre_first_bond.push_back(static_cast<std::int32_t>(bond_a.size()));
  fibre_bond_count.push_back(static_cast<std::int32_t>(nodes.size() - 1));
  fibre_radius.push_back(r);
  fibre_material.push_back(mat);
  std::size_t prev = 0;
  for (std::size_t k = 0; k < nodes.size(); ++k) {
    const double j = node_inertia[k];
    const std::size_t b = pushBody(BodyKind::kFibreNode, nodes[k], r, mat, node_mass[k], {j, j, j});
    fibre[b] = f;
    if (k > 0) {
      bond_a.push_back(static_cast<std::int32_t>(prev));
      bond_b.push_back(static_cast<std::int32_t>(b));
      const double dx = nodes[k][0] - nodes[k - 1][0], dy = nodes[k][1] - nodes[k - 1][1],
                   dz = nodes[k][2] - nodes[k - 1][2];
      bond_rest_length.push_back(std::sqrt(dx * dx + dy * dy + dz * dz));
      bond_fibre.push_back(f);
    }
    prev = b;
  }
  return static_cast<std::size_t>(f);
}

void BodyStore::restoreIdCounters() {
  next_id_ = 0;
  for (auto i : id)
    next_id_ = std::max(next_id_, i + 1);
  next_fibre_id_ = 0;
  for (auto i : fibre_id)
    next_fibre_id_ = std::max(next_fibre_id_, i + 1);
  index_valid_ = false;
}

void BodyStore::rebuildIndex() const {
  index_of_.clear();
  index_of_.reserve(id.size());
  for (std::size_t i = 0; i < id.size(); ++i)
    index_of_[id[i]] = i;
  index_valid_ = true;
}

std::size_t BodyStore::indexOf(std::int64_t body_id) const {
  if (!index_valid_) rebuildIndex();
  auto it = index_of_.find(body_id);
  if (it == index_of_.end()) throw std::out_of_range("no body with id " + std::to_string(body_id));
  return it->second;
}

void BodyStore::append(const BodyStore& o) {
  const auto body_shift = static_cast<std::int32_t>(size());
  const auto member_shift = static_cast<std::int32_t>(memberCount());
  const auto fibre_shift = static_cast<std::int32_t>(fibreCount());
  const auto bond_shift = static_cast<std::int32_t>(bondCount());
  for (std::size_t i = 0; i < o.size(); ++i)
    id.push_back(next_id_++);
  auto cat = [](auto& a, const auto& b) { a.insert(a.end(), b.begin(), b.end()); };
  cat(kind, o.kind);
  cat(material, o.material);
  cat(flags, o.flags);
  cat(px, o.px), cat(py, o.py), cat(pz, o.pz);
  cat(vx, o.vx), cat(vy, o.vy), cat(vz, o.vz);
  cat(wx, o.wx), cat(wy, o.wy), cat(wz, o.wz);
  cat(qw, o.qw), cat(qx, o.qx), cat(qy, o.qy), cat(qz, o.qz);
  cat(mass, o.mass);
  cat(ix, o.ix), cat(iy, o.iy), cat(iz, o.iz);
  cat(radius, o.radius);
  for (std::size_t i = 0; i < o.size(); ++i) {
    member_first.push_back(o.member_first[i] < 0 ? -1 : o.member_first[i] + member_shift);
    member_count.push_back(o.member_count[i]);
    fibre.push_back(o.fibre[i] < 0 ? -1 : o.fibre[i] + fibre_shift);
  }
  cat(member_ox, o.member_ox), cat(member_oy, o.member_oy), cat(member_oz, o.member_oz);
  cat(member_r, o.member_r);
  for (auto b : o.member_body)
    member_body.push_back(b + body_shift);
  for (std::size_t f = 0; f < o.fibreCount(); ++f) {
    fibre_id.push_back(next_fibre_id_++);
    fibre_first_bond.push_back(o.fibre_first_bond[f] + bond_shift);
  }
  cat(fibre_bond_count, o.fibre_bond_count);
  cat(fibre_radius, o.fibre_radius);
  cat(fibre_material, o.fibre_material);
  for (std::size_t k = 0; k < o.bondCount(); ++k) {
    bond_a.push_back(o.bond_a[k] + body_shift);
    bond_b.push_back(o.bond_b[k] + body_shift);
    bond_fibre.push_back(o.bond_fibre[k] + fibre_shift);
  }
  cat(bond_rest_length, o.bond_rest_length);
  index_valid_ = false;
}

BodyStore BodyStore::select(std::vector<char> keep) const {
  const std::size_t n = size();
  if (keep.size() != n) throw std::invalid_argument("keep mask size differs from body count");
  std::vector<char> fibre_kept(fibreCount(), 0);
  for (std::size_t i = 0; i < n; ++i)
    if (keep[i] && fibre[i] >= 0) fibre_kept[static_cast<std::size_t>(fibre[i])] = 1;
  for (std::size_t i = 0; i < n; ++i)
    if (fibre[i] >= 0 && fibre_kept[static_cast<std::size_t>(fibre[i])]) keep[i] = 1;
  BodyStore out;
  std::vector<std::int32_t> new_index(n, -1), new_fibre(fibreCount(), -1);
  for (std::size_t f = 0, k = 0; f < fibreCount(); ++f)
    if (fibre_kept[f]) new_fibre[f] = static_cast<std::int32_t>(k++);
  for (std::size_t i = 0; i < n; ++i) {
    if (!keep[i]) continue;
    new_index[i] = static_cast<std::int32_t>(out.id.size());
    out.id.push_back(id[i]), out.kind.push_back(kind[i]), out.material.push_back(material[i]);
    out.flags.push_back(flags[i]);
    out.px.push_back(px[i]), out.py.push_back(py[i]), out.pz.push_back(pz[i]);
    out.vx.push_back(vx[i]), out.vy.push_back(vy[i]), out.vz.push_back(vz[i]);
    out.wx.push_back(wx[i]), out.wy.push_back(wy[i]), out.wz.push_back(wz[i]);
    out.qw.push_back(qw[i]), out.qx.push_back(qx[i]), out.qy.push_back(qy[i]),
        out.qz.push_back(qz[i]);
    out.mass.push_back(mass[i]), out.ix.push_back(ix[i]), out.iy.push_back(iy[i]);
    out.iz.push_back(iz[i]), out.radius.push_back(radius[i]);
    out.fibre.push_back(fibre[i] >= 0 ? new_fibre[static_cast<std::size_t>(fibre[i])] : -1);
    if (kind[i] == BodyKind::kClump) {
      out.member_first.push_back(static_cast<std::int32_t>(out.member_r.size()));
      out.member_count.push_back(member_count[i]);
      for (int m = member_first[i]; m < member_first[i] + member_count[i]; ++m) {
        out.member_ox.push_back(member_ox[m]), out.member_oy.push_back(member_oy[m]);
        out.member_oz.push_back(member_oz[m]), out.member_r.push_back(member_r[m]);
        out.member_body.push_back(new_index[i]);
      }
    } else {
      out.member_first.push_back(-1);
      out.member_count.push_back(0);
    }
  }
  for (std::size_t f = 0; f < fibreCount(); ++f) {
    if (!fibre_kept[f]) continue;
    out.fibre_id.push_back(fibre_id[f]);
    out.fibre_first_bond.push_back(static_cast<std::int32_t>(out.bond_a.size()));
    out.fibre_bond_count.push_back(fibre_bond_count[f]);
    out.fibre_radius.push_back(fibre_radius[f]);
    out.fibre_material.push_back(fibre_material[f]);
    for (int k = fibre_first_bond[f]; k < fibre_first_bond[f] + fibre_bond_count[f]; ++k) {
      out.bond_a.push_back(new_index[bond_a[k]]);
      out.bond_b.push_back(new_index[bond_b[k]]);
      out.bond_rest_length.push_back(bond_rest_length[k]);
      out.bond_fibre.push_back(new_fibre[f]);
    }
  }
  out.restoreIdCounters();
  return out;
}

void BodyStore::permute(const std::vector<std::int32_t>& order) {
  const std::size_t n = size();
  if (order.size() != n) throw std::invalid_argument("permutation size differs from body count");
  std::vector<std::int32_t> new_index(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    const auto o = order[i];
    if (o < 0 || static_cast<std::size_t>(o) >= n || new_index[o] != -1)
      throw std::invalid_argument("not a permutation");
    new_index[o] = static_cast<std::int32_t>(i);
  }
  auto apply = [&](auto& v) {
    auto tmp = v;
    for (std::size_t i = 0; i < n; ++i)
      v[i] = tmp[order[i]];
  };
  apply(id), apply(kind), apply(material), apply(flags);
  apply(px), apply(py), apply(pz), apply(vx), apply(vy), apply(vz);
  apply(wx), apply(wy), apply(wz), apply(qw), apply(qx), apply(qy), apply(qz);
  apply(mass), apply(ix), apply(iy), apply(iz), apply(radius);
  apply(member_first), apply(member_count), apply(fibre);
  for (auto& b : member_body)
    b = new_index[b];
  for (auto& b : bond_a)
    b = new_index[b];
  for (auto& b : bond_b)
    b = new_index[b];
  index_valid_ = false;
}

void BodyStore::validate() const {
  const std::size_t n = size();
  auto sized = [n](const auto& v) { return v.size() == n; };
  if (!(sized(kind) && sized(material) && sized(flags) && sized(px) && sized(py) && sized(pz) &&
        sized(vx) && sized(vy) && sized(vz) && sized(wx) && sized(wy) && sized(wz) && sized(qw) &&
        sized(qx) && sized(qy) && sized(qz) && sized(mass) && sized(ix) && sized(iy) && sized(iz) &&
        sized(radius) && sized(member_first) && sized(member_count) && sized(fibre)))
    throw std::runtime_error("body store arrays have inconsistent sizes");
  for (std::size_t i = 0; i < n; ++i) {
    const std::string who = std::string(bodyKindName(kind[i])) + " id " + std::to_string(id[i]);
    // Ids count up from 0 (the next is the largest plus one): a file's must leave room.
    if (id[i] < 0 || id[i] >= kMaxBodyId)
      throw std::runtime_error(who + " lies outside the ids 0 .. 2^62 - 1");
    const double vals[] = {px[i], py[i], pz[i], vx[i], vy[i], vz[i], wx[i], wy[i], wz[i]};
    for (double v : vals)
      if (!std::isfinite(v))
        throw std::runtime_error(who + " has a non-finite position, velocity or spin");
    if (!(radius[i] > 0.0)) throw std::runtime_error(who + " has a non-positive radius");
    if (!(mass[i] > 0.0)) throw std::runtime_error(who + " has a non-positive mass");
    if (!(ix[i] > 0.0 && iy[i] > 0.0 && iz[i] > 0.0))
      throw std::runtime_error(who + " has a non-positive moment of inertia");
    const double qn = qw[i] * qw[i] + qx[i] * qx[i] + qy[i] * qy[i] + qz[i] * qz[i];
    if (!(std::abs(qn - 1.0) < 1e-6))
      throw std::runtime_error(who + " has an orientation that is not a unit quaternion");
    if (kind[i] == BodyKind::kClump) {
      if (member_first[i] < 0 || member_count[i] <= 0 ||
          static_cast<std::size_t>(static_cast<std::int64_t>(member_first[i]) + member_count[i]) >
              memberCount())
        throw std::runtime_error(who + " has an invalid member range");
      for (int k = member_first[i]; k < member_first[i] + member_count[i]; ++k)
        if (!(member_r[k] > 0.0)) throw std::runtime_error(who + " has a member of radius <= 0");
    }
    if (kind[i] == BodyKind::kFibreNode &&
        (fibre[i] < 0 || static_cast<std::size_t>(fibre[i]) >= fibreCount()))
      throw std::runtime_error(who + " belongs to no fibre");
  }
  for (std::size_t k = 0; k < bondCount(); ++k)
    if (bond_a[k] < 0 || bond_b[k] < 0 || static_cast<std::size_t>(bond_a[k]) >= n ||
        static_cast<std::size_t>(bond_b[k]) >= n || !(bond_rest_length[k] > 0.0))
      throw std::runtime_error("bond " + std::to_string(k) + " is invalid");
  for (std::size_t f = 0; f < fibreCount(); ++f) {
    const std::string who = "fibre id " + std::to_string(fibre_id[f]);
    if (fibre_id[f] < 0 || fibre_id[f] >= kMaxBodyId)
      throw std::runtime_error(who + " lies outside the ids 0 .. 2^62 - 1");
    if (fibre_bond_count[f] > 0 &&
        (fibre_first_bond[f] < 0 ||
         static_cast<std::size_t>(static_cast<std::int64_t>(fibre_first_bond[f]) +
                                  fibre_bond_count[f]) > bondCount()))
      throw std::runtime_error(who + " has an invalid bond range");
  }
}

}  // namespace powderbed
