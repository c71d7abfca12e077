#include "bed_io/bed_io.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <vector>

namespace powderbed {
namespace {

constexpr int kFormatVersion = 1;

// RAII for HDF5 ids.
struct Id {
  hid_t id = -1;
  herr_t (*close)(hid_t) = nullptr;
  Id(hid_t i, herr_t (*c)(hid_t)) : id(i), close(c) {}
  ~Id() {
    if (id >= 0 && close) close(id);
  }
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  operator hid_t() const { return id; }
  hid_t release() {
    const hid_t i = id;
    id = -1;
    return i;
  }
};

struct Writer {
  hid_t file;
  std::string path;

  void check(herr_t r, const std::string& what) const {
    if (r < 0) throw std::runtime_error(path + ": cannot write " + what);
  }
  template <class T>
  void dataset(hid_t where, const char* name, hid_t type, const T* data, hsize_t rows,
               hsize_t cols) const {
    const hsize_t dims[2] = {rows, cols};
    Id space(H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr), H5Sclose);
    // No modification times in the file: the same bed gives the same bytes.
    Id dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    H5Pset_obj_track_times(dcpl, 0);
    Id ds(H5Dcreate2(where, name, type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT), H5Dclose);
    if (ds.id < 0) throw std::runtime_error(path + ": cannot create dataset " + name);
    if (rows * cols > 0) check(H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), name);
  }
  void doubles(hid_t where, const char* name, const std::vector<double>& v) const {
    dataset(where, name, H5T_NATIVE_DOUBLE, v.data(), v.size(), 1);
  }
  void vec3(hid_t where, const char* name, const std::vector<double>& x,
            const std::vector<double>& y, const std::vector<double>& z) const {
    std::vector<double> m(3 * x.size());
    for (std::size_t i = 0; i < x.size(); ++i)
      m[3 * i] = x[i], m[3 * i + 1] = y[i], m[3 * i + 2] = z[i];
    dataset(where, name, H5T_NATIVE_DOUBLE, m.data(), x.size(), 3);
  }
  void arrays3(hid_t where, const char* name, const std::vector<std::array<double, 3>>& v) const {
    dataset(where, name, H5T_NATIVE_DOUBLE, v.empty() ? nullptr : v[0].data(), v.size(), 3);
  }
  void ints(hid_t where, const char* name, const std::vector<std::int32_t>& v) const {
    dataset(where, name, H5T_NATIVE_INT32, v.data(), v.size(), 1);
  }
  void longs(hid_t where, const char* name, const std::vector<std::int64_t>& v) const {
    dataset(where, name, H5T_NATIVE_INT64, v.data(), v.size(), 1);
  }
  void bytes(hid_t where, const char* name, const std::vector<std::uint8_t>& v) const {
    dataset(where, name, H5T_NATIVE_UINT8, v.data(), v.size(), 1);
  }
  // A flat array of `cols` columns (rows = size / cols).
  template <class T>
  void table(hid_t where, const char* name, hid_t type, const std::vector<T>& v,
             hsize_t cols) const {
    dataset(where, name, type, v.data(), v.size() / cols, cols);
  }
  void attr(hid_t where, const char* name, const double* v, hsize_t n) const {
    Id space(H5Screate_simple(1, &n, nullptr), H5Sclose);
    Id a(H5Acreate2(where, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    check(H5Awrite(a, H5T_NATIVE_DOUBLE, v), name);
  }
  void attr(hid_t where, const char* name, const std::string& text) const {
    Id type(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(type, std::max<std::size_t>(1, text.size()));
    Id space(H5Screate(H5S_SCALAR), H5Sclose);
    Id a(H5Acreate2(where, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    check(H5Awrite(a, type, text.empty() ? " " : text.c_str()), name);
  }
};

// A group without modification times (see Writer::dataset).
hid_t makeGroup(hid_t where, const char* name) {
  Id gcpl(H5Pcreate(H5P_GROUP_CREATE), H5Pclose);
  H5Pset_obj_track_times(gcpl, 0);
  return H5Gcreate2(where, name, H5P_DEFAULT, gcpl, H5P_DEFAULT);
}

struct Reader {
  hid_t file;
  std::string path;

  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(path + ": " + what + " (is it a powderbed bed file?)");
  }
  hsize_t rows(const char* name) const {
    Id ds(H5Dopen2(file, name, H5P_DEFAULT), H5Dclose);
    if (ds.id < 0) fail(std::string("missing dataset ") + name);
    Id space(H5Dget_space(ds), H5Sclose);
    hsize_t dims[2] = {0, 0};
    H5Sget_simple_extent_dims(space, dims, nullptr);
    return dims[0];
  }
  // The rows of dataset `name` (open as `ds`) of `cols` columns of `bytes` each, after
  // checking its shape and that the file holds what its header claims.
  hsize_t shapeOf(hid_t ds, const char* name, hsize_t cols, std::size_t bytes) const {
    Id space(H5Dget_space(ds), H5Sclose);
    if (H5Sget_simple_extent_ndims(space) < 1 || H5Sget_simple_extent_ndims(space) > 2)
      fail(std::string("dataset ") + name + " has the wrong shape");
    hsize_t dims[2] = {0, 1};
    const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
    const hsize_t c = rank == 2 ? dims[1] : 1;
    if (c != cols) fail(std::string("dataset ") + name + " has the wrong shape");
    // A damaged header can claim any size: no more values than the file stores for the
    // dataset (bed files are not compressed; 1,100 is deflate's best ratio, for others).
    const double claimed = static_cast<double>(dims[0]) * static_cast<double>(c) * bytes;
    const double stored = static_cast<double>(H5Dget_storage_size(ds));
    if (claimed > 1100.0 * stored + 65536.0)
      fail(std::string("dataset ") + name + " claims " + std::to_string(dims[0]) +
           " rows, more than the file holds for it (a damaged file)");
    return dims[0];
  }
  // The same for a dataset by name, without reading it.
  hsize_t rowsChecked(const char* name, hsize_t cols, std::size_t bytes) const {
    Id ds(H5Dopen2(file, name, H5P_DEFAULT), H5Dclose);
    if (ds.id < 0) fail(std::string("missing dataset ") + name);
    return shapeOf(ds, name, cols, bytes);
  }
  template <class T>
  std::vector<T> read(const char* name, hid_t type, hsize_t cols) const {
    Id ds(H5Dopen2(file, name, H5P_DEFAULT), H5Dclose);
    if (ds.id < 0) fail(std::string("missing dataset ") + name);
    const hsize_t rows = shapeOf(ds, name, cols, sizeof(T));
    std::vector<T> v(rows * cols);
    if (!v.empty() && H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
      fail(std::string("cannot read ") + name);
    return v;
  }
  std::vector<double> doubles(const char* n) const { return read<double>(n, H5T_NATIVE_DOUBLE, 1); }
  std::vector<std::int32_t> ints(const char* n) const {
    return read<std::int32_t>(n, H5T_NATIVE_INT32, 1);
  }
  void vec3(const char* n, std::vector<double>& x, std::vector<double>& y,
            std::vector<double>& z) const {
    const auto m = read<double>(n, H5T_NATIVE_DOUBLE, 3);
    const std::size_t k = m.size() / 3;
    x.resize(k), y.resize(k), z.resize(k);
    for (std::size_t i = 0; i < k; ++i)
      x[i] = m[3 * i], y[i] = m[3 * i + 1], z[i] = m[3 * i + 2];
  }
  std::vector<std::array<double, 3>> arrays3(const char* n) const {
    const auto m = read<double>(n, H5T_NATIVE_DOUBLE, 3);
    std::vector<std::array<double, 3>> out(m.size() / 3);
    for (std::size_t i = 0; i < out.size(); ++i)
      out[i] = {m[3 * i], m[3 * i + 1], m[3 * i + 2]};
    return out;
  }
  std::vector<double> attr(const char* name, hsize_t n) const { return attrAt(file, name, n); }
  std::vector<double> attrAt(hid_t where, const char* name, hsize_t n) const {
    Id a(H5Aopen(where, name, H5P_DEFAULT), H5Aclose);
    if (a.id < 0) fail(std::string("missing attribute ") + name);
    {
      // Read only an attribute of exactly the size expected: H5Aread fills it whole.
      Id space(H5Aget_space(a), H5Sclose);
      if (space.id < 0 || H5Sget_simple_extent_npoints(space) != static_cast<hssize_t>(n))
        fail(std::string("attribute ") + name + " has the wrong size");
    }
    std::vector<double> v(n);
    if (H5Aread(a, H5T_NATIVE_DOUBLE, v.data()) < 0) fail(std::string("cannot read ") + name);
    return v;
  }
  std::string text(hid_t where, const char* name) const {
    Id a(H5Aopen(where, name, H5P_DEFAULT), H5Aclose);
    if (a.id < 0) fail(std::string("missing attribute ") + name);
    Id type(H5Aget_type(a), H5Tclose);
    Id space(H5Aget_space(a), H5Sclose);
    // One fixed-length string of a sane size, or the file is damaged.
    if (type.id < 0 || space.id < 0 || H5Tget_class(type) != H5T_STRING ||
        H5Tis_variable_str(type) != 0 || H5Sget_simple_extent_npoints(space) != 1 ||
        H5Tget_size(type) > (std::size_t{64} << 20))
      fail(std::string("attribute ") + name + " is not a text of the expected form");
    std::string s(H5Tget_size(type), '\0');
    if (H5Aread(a, type, s.data()) < 0) fail(std::string("cannot read ") + name);
    while (!s.empty() && (s.back() == '\0' || s.back() == ' '))
      s.pop_back();
    return s;
  }
};

std::vector<std::string> splitLines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);)
    out.push_back(l);
  return out;
}

// The engine's state (powderbed/engine_state.hpp), group engine_state.
void writeEngineState(const Writer& w, hid_t file, const EngineState& st) {
  Id g(makeGroup(file, "engine_state"), H5Gclose);
  const double counters[5] = {st.time, st.dt, static_cast<double>(st.steps),
                              static_cast<double>(st.rebuilds), st.force_rebuild ? 1.0 : 0.0};
  w.attr(g, "time_dt_steps_rebuilds_force_rebuild", counters, 5);
  std::string names;
  for (const auto& n : st.wall_name)
    names += n + "\n";
  w.attr(g, "wall_names", names);
  w.table(g, "body_id", H5T_NATIVE_INT64, st.body_id, 1);
  w.table(g, "body_angular_momentum", H5T_NATIVE_DOUBLE, st.body_angular_momentum, 3);
  w.table(g, "body_load", H5T_NATIVE_DOUBLE, st.body_load, 6);
  w.table(g, "body_external", H5T_NATIVE_DOUBLE, st.body_external, 6);
  w.table(g, "element_key", H5T_NATIVE_UINT64, st.element_key, 1);
  w.table(g, "element_reference", H5T_NATIVE_DOUBLE, st.element_reference, 3);
  w.table(g, "segment_key", H5T_NATIVE_UINT64, st.segment_key, 1);
  w.table(g, "wall_pose", H5T_NATIVE_DOUBLE, st.wall_pose, 13);
  w.table(g, "wall_history", H5T_NATIVE_DOUBLE, st.wall_history, 3);
  w.table(g, "wall_touch", H5T_NATIVE_UINT8, st.wall_touch, 1);
  w.table(g, "pair_elements", H5T_NATIVE_INT32, st.pair_elements, 2);
  w.table(g, "pair_image", H5T_NATIVE_INT8, st.pair_image, 3);
  w.table(g, "pair_touch", H5T_NATIVE_UINT8, st.pair_touch, 1);
  w.table(g, "pair_history", H5T_NATIVE_DOUBLE, st.pair_history, 3);
  w.table(g, "es_pairs", H5T_NATIVE_INT32, st.es_pairs, 2);
  w.table(g, "es_touch", H5T_NATIVE_UINT8, st.es_touch, 1);
  w.table(g, "es_history", H5T_NATIVE_DOUBLE, st.es_history, 3);
  w.table(g, "ss_pairs", H5T_NATIVE_INT32, st.ss_pairs, 2);
  w.table(g, "ss_touch", H5T_NATIVE_UINT8, st.ss_touch, 1);
  w.table(g, "ss_history", H5T_NATIVE_DOUBLE, st.ss_history, 3);
  w.table(g, "bond_state", H5T_NATIVE_DOUBLE, st.bond_state, 7);
}

std::shared_ptr<const EngineState> readEngineState(const Reader& r, hid_t file) {
  if (H5Lexists(file, "engine_state", H5P_DEFAULT) <= 0) return nullptr;  // older files
  Id g(H5Gopen2(file, "engine_state", H5P_DEFAULT), H5Gclose);
  if (g.id < 0) r.fail("cannot open group engine_state");
  auto st = std::make_shared<EngineState>();
  {
    const std::vector<double> c = r.attrAt(g, "time_dt_steps_rebuilds_force_rebuild", 5);
    st->time = c[0], st->dt = c[1];
    st->steps = static_cast<long long>(c[2]), st->rebuilds = static_cast<long long>(c[3]);
    st->force_rebuild = c[4] != 0.0;
  }
  st->wall_name = splitLines(r.text(g, "wall_names"));
  st->body_id = r.read<std::int64_t>("engine_state/body_id", H5T_NATIVE_INT64, 1);
  st->body_angular_momentum =
      r.read<double>("engine_state/body_angular_momentum", H5T_NATIVE_DOUBLE, 3);
  st->body_load = r.read<double>("engine_state/body_load", H5T_NATIVE_DOUBLE, 6);
  st->body_external = r.read<double>("engine_state/body_external", H5T_NATIVE_DOUBLE, 6);
  st->element_key = r.read<std::uint64_t>("engine_state/element_key", H5T_NATIVE_UINT64, 1);
  st->element_reference = r.read<double>("engine_state/element_reference", H5T_NATIVE_DOUBLE, 3);
  st->segment_key = r.read<std::uint64_t>("engine_state/segment_key", H5T_NATIVE_UINT64, 1);
  st->wall_pose = r.read<double>("engine_state/wall_pose", H5T_NATIVE_DOUBLE, 13);
  st->wall_history = r.read<double>("engine_state/wall_history", H5T_NATIVE_DOUBLE, 3);
  st->wall_touch = r.read<std::uint8_t>("engine_state/wall_touch", H5T_NATIVE_UINT8, 1);
  st->pair_elements = r.read<std::int32_t>("engine_state/pair_elements", H5T_NATIVE_INT32, 2);
  st->pair_image = r.read<std::int8_t>("engine_state/pair_image", H5T_NATIVE_INT8, 3);
  st->pair_touch = r.read<std::uint8_t>("engine_state/pair_touch", H5T_NATIVE_UINT8, 1);
  st->pair_history = r.read<double>("engine_state/pair_history", H5T_NATIVE_DOUBLE, 3);
  st->es_pairs = r.read<std::int32_t>("engine_state/es_pairs", H5T_NATIVE_INT32, 2);
  st->es_touch = r.read<std::uint8_t>("engine_state/es_touch", H5T_NATIVE_UINT8, 1);
  st->es_history = r.read<double>("engine_state/es_history", H5T_NATIVE_DOUBLE, 3);
  st->ss_pairs = r.read<std::int32_t>("engine_state/ss_pairs", H5T_NATIVE_INT32, 2);
  st->ss_touch = r.read<std::uint8_t>("engine_state/ss_touch", H5T_NATIVE_UINT8, 1);
  st->ss_history = r.read<double>("engine_state/ss_history", H5T_NATIVE_DOUBLE, 3);
  st->bond_state = r.read<double>("engine_state/bond_state", H5T_NATIVE_DOUBLE, 7);
  return st;
}

// Group `extra`: each text an attribute, each array a dataset; their order in attribute
// `order` (name and kind per line).
void writeExtra(const Writer& w, hid_t file, const BedExtra& x) {
  Id g(makeGroup(file, "extra"), H5Gclose);
  std::string order;
  for (const auto& [name, text] : x.texts) {
    w.attr(g, ("t_" + name).c_str(), text);
    order += "t " + name + "\n";
  }
  for (const auto& [name, v] : x.numbers) {
    w.doubles(g, ("n_" + name).c_str(), v);
    order += "n " + name + "\n";
  }
  w.attr(g, "order", order);
}

void readExtra(const Reader& r, hid_t file, BedExtra& x) {
  x = BedExtra{};
  if (H5Lexists(file, "extra", H5P_DEFAULT) <= 0) return;
  Id g(H5Gopen2(file, "extra", H5P_DEFAULT), H5Gclose);
  if (g.id < 0) r.fail("cannot open group extra");
  for (const auto& line : splitLines(r.text(g, "order"))) {
    if (line.size() < 3) continue;
    const std::string name = line.substr(2);
    if (line[0] == 't') {
      std::string t = r.text(g, ("t_" + name).c_str());
      x.texts.emplace_back(name, t == " " ? std::string() : t);
    } else {
      x.numbers.emplace_back(name, r.doubles(("extra/n_" + name).c_str()));
    }
  }
}

void syncFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  const bool ok = fd >= 0 && ::fsync(fd) == 0;
  if (fd >= 0) ::close(fd);
  if (!ok) throw std::runtime_error(path + ": cannot flush to the disk");
}

}  // namespace

const std::string* BedExtra::text(const std::string& name) const {
  for (const auto& [n, t] : texts)
    if (n == name) return &t;
  return nullptr;
}
const std::vector<double>* BedExtra::values(const std::string& name) const {
  for (const auto& [n, v] : numbers)
    if (n == name) return &v;
  return nullptr;
}

void writeBedFile(const BedProduct& bed, const MaterialTable& mats, const std::string& path,
                  const BedExtra* extra) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors become exceptions, not stderr noise
  // Write to a temporary name and rename, so an interrupted write never leaves a
  // truncated file under the real name.
  const std::string tmp = path + ".part";
  // A write that fails half-way (a full disk) leaves no partial file, and whatever was
  // under the real name before stays as it was.
  struct RemoveOnFailure {
    const std::string& p;
    bool done = false;
    ~RemoveOnFailure() {
      std::error_code ec;
      if (!done) std::filesystem::remove(p, ec);
    }
  } cleanup{tmp};
  {
    Id file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (file.id < 0) throw std::runtime_error(path + ": cannot create the file");
    Writer w{file, path};
    const BodyStore& b = bed.bodies;
    w.attr(file, "format", "powderbed-bed");
    const double version = kFormatVersion;
    w.attr(file, "format_version", &version, 1);
    w.attr(file, "units", "SI (m, kg, s, N, Pa)");
    w.attr(file, "time", &bed.time, 1);
    const double layer = bed.layer;
    w.attr(file, "layer", &layer, 1);
    w.attr(file, "domain_min", bed.domain_min.data(), 3);
    w.attr(file, "domain_max", bed.domain_max.data(), 3);
    const double periodic[3] = {double(bed.periodic[0]), double(bed.periodic[1]),
                                double(bed.periodic[2])};
    w.attr(file, "periodic", periodic, 3);
    {
      Id g(makeGroup(file, "bodies"), H5Gclose);
      w.longs(g, "id", b.id);
      std::vector<std::uint8_t> kind(b.size());
      for (std::size_t i = 0; i < b.size(); ++i)
        kind[i] = static_cast<std::uint8_t>(b.kind[i]);
      w.bytes(g, "kind", kind);
      w.ints(g, "material", b.material);
      w.bytes(g, "flags", b.flags);
      w.vec3(g, "position", b.px, b.py, b.pz);
      w.vec3(g, "velocity", b.vx, b.vy, b.vz);
      w.vec3(g, "angular_velocity", b.wx, b.wy, b.wz);
      std::vector<double> q(4 * b.size());
      for (std::size_t i = 0; i < b.size(); ++i)
        q[4 * i] = b.qw[i], q[4 * i + 1] = b.qx[i], q[4 * i + 2] = b.qy[i], q[4 * i + 3] = b.qz[i];
      w.dataset(g, "orientation", H5T_NATIVE_DOUBLE, q.data(), b.size(), 4);
      w.doubles(g, "mass", b.mass);
      w.vec3(g, "principal_inertia", b.ix, b.iy, b.iz);
      w.doubles(g, "radius", b.radius);
      w.ints(g, "member_first", b.member_first);
      w.ints(g, "member_count", b.member_count);
      w.ints(g, "fibre", b.fibre);
    }
    {
      Id g(makeGroup(file, "members"), H5Gclose);
      w.vec3(g, "offset", b.member_ox, b.member_oy, b.member_oz);
      w.doubles(g, "radius", b.member_r);
      w.ints(g, "body", b.member_body);
    }
    {
      Id g(makeGroup(file, "fibres"), H5Gclose);
      w.longs(g, "id", b.fibre_id);
      w.ints(g, "first_bond", b.fibre_first_bond);
      w.ints(g, "bond_count", b.fibre_bond_count);
      w.doubles(g, "radius", b.fibre_radius);
      w.ints(g, "material", b.fibre_material);
      w.ints(g, "bond_a", b.bond_a);
      w.ints(g, "bond_b", b.bond_b);
      w.doubles(g, "bond_rest_length", b.bond_rest_length);
      w.ints(g, "bond_fibre", b.bond_fibre);
    }
    {
      Id g(makeGroup(file, "contacts"), H5Gclose);
      const ContactList& c = bed.contacts;
      w.ints(g, "body_a", c.body_a);
      w.ints(g, "body_b", c.body_b);
      w.arrays3(g, "point", c.point);
      w.arrays3(g, "normal_force", c.normal_force);
      w.arrays3(g, "tangential_force", c.tangential_force);
    }
    {
      Id g(makeGroup(file, "walls"), H5Gclose);
      std::string names, shapes;
      std::vector<std::array<double, 3>> pos, force, torque, dir, half, geom;
      for (const auto& wall : bed.walls) {
        names += wall.name + "\n";
        shapes += wall.shape + "\n";
        pos.push_back(wall.position);
        force.push_back(wall.force);
        torque.push_back(wall.torque);
        dir.push_back(wall.direction);
        half.push_back(wall.half_extent);
        geom.push_back({wall.radius, wall.half_length, wall.inside ? 1.0 : 0.0});
      }
      w.arrays3(g, "direction", dir);
      w.arrays3(g, "half_extent", half);
      w.arrays3(g, "radius_half_length_inside", geom);
      w.attr(g, "names", names);
      w.attr(g, "shapes", shapes);
      w.arrays3(g, "position", pos);
      w.arrays3(g, "force", force);
      w.arrays3(g, "torque", torque);
    }
    {
      Id g(makeGroup(file, "materials"), H5Gclose);
      std::string names;
      std::vector<double> rho, e, nu, rest, mu, gamma, mur;
      for (std::size_t i = 0; i < mats.size(); ++i) {
        const Material& m = mats[static_cast<std::int32_t>(i)];
        names += m.name + "\n";
        rho.push_back(m.density), e.push_back(m.youngs_modulus), nu.push_back(m.poisson_ratio);
        rest.push_back(m.restitution), mu.push_back(m.friction), gamma.push_back(m.surface_energy);
        mur.push_back(m.rolling_friction);
      }
      w.attr(g, "names", names);
      w.doubles(g, "density", rho);
      w.doubles(g, "youngs_modulus", e);
      w.doubles(g, "poisson_ratio", nu);
      w.doubles(g, "restitution", rest);
      w.doubles(g, "friction", mu);
      w.doubles(g, "surface_energy", gamma);
      w.doubles(g, "rolling_friction", mur);
    }
    if (bed.engine_state) writeEngineState(w, file, *bed.engine_state);
    if (extra) writeExtra(w, file, *extra);
    if (H5Fflush(file, H5F_SCOPE_GLOBAL) < 0)
      throw std::runtime_error(path + ": cannot be written (" + std::strerror(errno) +
                               "; a full disk?)");
    if (H5Fclose(file.release()) < 0)
      throw std::runtime_error(path + ": cannot be closed (" + std::strerror(errno) + ")");
  }
  if (extra) syncFile(tmp);
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec)
    throw std::runtime_error(path + ": cannot move the finished file into place: " + ec.message());
  cleanup.done = true;
}

namespace {

// The root attributes every bed file has: the format and a version this build reads.
void checkHeader(const Reader& r, hid_t file, const std::string& path) {
  if (r.text(file, "format") != "powderbed-bed") r.fail("wrong format attribute");
  const double version = r.attr("format_version", 1)[0];
  if (!(version >= 1 && version <= kFormatVersion)) {
    char v[32];
    std::snprintf(v, sizeof v, "%g", version);
    throw std::runtime_error(path + ": bed file format version " + v +
                             " is not one this build reads (1 to " +
                             std::to_string(kFormatVersion) + "); use a newer powderbed");
  }
}

// Opens a bed file for reading, its header checked; the caller closes it.
hid_t openBed(const std::string& path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  if (!std::filesystem::exists(path)) throw std::runtime_error(path + ": no such bed file");
  Id file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (file.id < 0) throw std::runtime_error(path + ": not an HDF5 file");
  checkHeader(Reader{file, path}, file, path);
  return file.release();
}

}  // namespace

void checkBedFileHeader(const std::string& path) {
  Id file(openBed(path), H5Fclose);
  Reader r{file, path};
  for (const char* group : {"bodies", "materials", "members", "fibres", "contacts", "walls"})
    if (H5Lexists(file, group, H5P_DEFAULT) <= 0) r.fail(std::string("missing group ") + group);
  // Every dataset's shape and claimed size, and that those of a group agree in length:
  // what a damaged file gets wrong, known without reading the bodies.
  struct Set {
    const char* name;
    hsize_t cols;
    std::size_t bytes;
  };
  const std::vector<std::pair<const char*, std::vector<Set>>> groups = {
      {"body",
       {{"bodies/id", 1, 8},
        {"bodies/kind", 1, 1},
        {"bodies/material", 1, 4},
        {"bodies/flags", 1, 1},
        {"bodies/position", 3, 8},
        {"bodies/velocity", 3, 8},
        {"bodies/angular_velocity", 3, 8},
        {"bodies/orientation", 4, 8},
        {"bodies/mass", 1, 8},
        {"bodies/principal_inertia", 3, 8},
        {"bodies/radius", 1, 8},
        {"bodies/member_first", 1, 4},
        {"bodies/member_count", 1, 4},
        {"bodies/fibre", 1, 4}}},
      {"member", {{"members/offset", 3, 8}, {"members/radius", 1, 8}, {"members/body", 1, 4}}},
      {"fibre",
       {{"fibres/id", 1, 8},
        {"fibres/first_bond", 1, 4},
        {"fibres/bond_count", 1, 4},
        {"fibres/radius", 1, 8},
        {"fibres/material", 1, 4}}},
      {"bond",
       {{"fibres/bond_a", 1, 4},
        {"fibres/bond_b", 1, 4},
        {"fibres/bond_rest_length", 1, 8},
        {"fibres/bond_fibre", 1, 4}}},
      {"contact",
       {{"contacts/body_a", 1, 4},
        {"contacts/body_b", 1, 4},
        {"contacts/point", 3, 8},
        {"contacts/normal_force", 3, 8},
        {"contacts/tangential_force", 3, 8}}}};
  for (const auto& [what, sets] : groups) {
    const hsize_t n = r.rowsChecked(sets[0].name, sets[0].cols, sets[0].bytes);
    for (const Set& d : sets)
      if (r.rowsChecked(d.name, d.cols, d.bytes) != n)
        r.fail(std::string("the ") + what + " datasets differ in length (" + sets[0].name +
               " and " + d.name + ")");
  }
}

BedProduct readBedFile(const std::string& path, MaterialTable& mats, BedExtra* extra) {
  Id file(openBed(path), H5Fclose);
  Reader r{file, path};
  BedProduct bed;
  bed.time = r.attr("time", 1)[0];
  bed.layer = static_cast<int>(r.attr("layer", 1)[0]);
  const auto lo = r.attr("domain_min", 3), hi = r.attr("domain_max", 3),
             per = r.attr("periodic", 3);
  for (int k = 0; k < 3; ++k) {
    bed.domain_min[k] = lo[k];
    bed.domain_max[k] = hi[k];
    bed.periodic[k] = per[k] != 0.0;
  }
  // Materials: by name into the run's table.
  std::vector<std::int32_t> remap;
  {
    Id g(H5Gopen2(file, "materials", H5P_DEFAULT), H5Gclose);
    if (g.id < 0) r.fail("missing group materials");
    const auto names = splitLines(r.text(g, "names"));
    const auto rho = r.doubles("materials/density"), e = r.doubles("materials/youngs_modulus"),
               nu = r.doubles("materials/poisson_ratio"), rest = r.doubles("materials/restitution"),
               mu = r.doubles("materials/friction"), gamma = r.doubles("materials/surface_energy");
    // Rolling friction came in later: older files have none (0).
    std::vector<double> mur(names.size(), 0.0);
    if (H5Lexists(g.id, "rolling_friction", H5P_DEFAULT) > 0)
      mur = r.doubles("materials/rolling_friction");
    for (const std::size_t count :
         {rho.size(), e.size(), nu.size(), rest.size(), mu.size(), gamma.size(), mur.size()})
      if (count != names.size()) r.fail("material names and properties differ in count");
    for (std::size_t i = 0; i < names.size(); ++i) {
      std::int32_t id = static_cast<const MaterialTable&>(mats).find(names[i]);
      if (id < 0)
        id = mats.add({names[i],
                       rho[i],
                       e[i],
                       nu[i],
                       rest[i],
                       mu[i],
                       gamma[i],
                       {},
                       i < mur.size() ? mur[i] : 0.0});
      remap.push_back(id);
    }
  }
  BodyStore& b = bed.bodies;
  const hsize_t n = r.rows("bodies/id");
  b.id = r.read<std::int64_t>("bodies/id", H5T_NATIVE_INT64, 1);
  const auto kind = r.read<std::uint8_t>("bodies/kind", H5T_NATIVE_UINT8, 1);
  for (auto k : kind) {
    if (k > 2) r.fail("unknown body kind");
    b.kind.push_back(static_cast<BodyKind>(k));
  }
  b.material = r.ints("bodies/material");
  for (auto& m : b.material) {
    if (m < 0 || static_cast<std::size_t>(m) >= remap.size()) r.fail("body material out of range");
    m = remap[m];
  }
  b.flags = r.read<std::uint8_t>("bodies/flags", H5T_NATIVE_UINT8, 1);
  r.vec3("bodies/position", b.px, b.py, b.pz);
  r.vec3("bodies/velocity", b.vx, b.vy, b.vz);
  r.vec3("bodies/angular_velocity", b.wx, b.wy, b.wz);
  const auto q = r.read<double>("bodies/orientation", H5T_NATIVE_DOUBLE, 4);
  if (b.id.size() != n || kind.size() != n || b.material.size() != n || b.flags.size() != n ||
      b.px.size() != n || b.vx.size() != n || b.wx.size() != n || q.size() != 4 * n)
    r.fail("the body datasets differ in length");
  for (std::size_t i = 0; i < n; ++i) {
    b.qw.push_back(q[4 * i]), b.qx.push_back(q[4 * i + 1]);
    b.qy.push_back(q[4 * i + 2]), b.qz.push_back(q[4 * i + 3]);
  }
  b.mass = r.doubles("bodies/mass");
  r.vec3("bodies/principal_inertia", b.ix, b.iy, b.iz);
  b.radius = r.doubles("bodies/radius");
  b.member_first = r.ints("bodies/member_first");
  b.member_count = r.ints("bodies/member_count");
  b.fibre = r.ints("bodies/fibre");
  r.vec3("members/offset", b.member_ox, b.member_oy, b.member_oz);
  b.member_r = r.doubles("members/radius");
  b.member_body = r.ints("members/body");
  b.fibre_id = r.read<std::int64_t>("fibres/id", H5T_NATIVE_INT64, 1);
  b.fibre_first_bond = r.ints("fibres/first_bond");
  b.fibre_bond_count = r.ints("fibres/bond_count");
  b.fibre_radius = r.doubles("fibres/radius");
  b.fibre_material = r.ints("fibres/material");
  for (auto& m : b.fibre_material) {
    if (m < 0 || static_cast<std::size_t>(m) >= remap.size()) r.fail("fibre material out of range");
    m = remap[m];
  }
  b.bond_a = r.ints("fibres/bond_a");
  b.bond_b = r.ints("fibres/bond_b");
  b.bond_rest_length = r.doubles("fibres/bond_rest_length");
  b.bond_fibre = r.ints("fibres/bond_fibre");
  // Every dataset of a group has the group's length (a damaged file may not).
  if (b.mass.size() != n || b.ix.size() != n || b.radius.size() != n ||
      b.member_first.size() != n || b.member_count.size() != n || b.fibre.size() != n)
    r.fail("the body datasets differ in length");
  if (b.member_oy.size() != b.member_ox.size() || b.member_r.size() != b.member_ox.size() ||
      b.member_body.size() != b.member_ox.size())
    r.fail("the member datasets differ in length");
  const std::size_t nf = b.fibre_id.size(), nbond = b.bond_a.size();
  if (b.fibre_first_bond.size() != nf || b.fibre_bond_count.size() != nf ||
      b.fibre_radius.size() != nf || b.fibre_material.size() != nf || b.bond_b.size() != nbond ||
      b.bond_rest_length.size() != nbond || b.bond_fibre.size() != nbond)
    r.fail("the fibre datasets differ in length");
  try {
    b.validate();
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  b.restoreIdCounters();
  ContactList& c = bed.contacts;
  c.body_a = r.ints("contacts/body_a");
  c.body_b = r.ints("contacts/body_b");
  c.point = r.arrays3("contacts/point");
  c.normal_force = r.arrays3("contacts/normal_force");
  c.tangential_force = r.arrays3("contacts/tangential_force");
  if (c.body_b.size() != c.body_a.size() || c.point.size() != c.body_a.size() ||
      c.normal_force.size() != c.body_a.size() || c.tangential_force.size() != c.body_a.size())
    r.fail("the contact datasets differ in length");
  for (std::size_t k = 0; k < c.body_a.size(); ++k)
    for (const std::int32_t i : {c.body_a[k], c.body_b[k]})
      if (i < 0 || static_cast<std::size_t>(i) >= b.size())
        throw std::runtime_error(path + ": contact " + std::to_string(k) + " names body index " +
                                 std::to_string(i) + ", but the file has " +
                                 std::to_string(b.size()) + " bodies");
  {
    Id g(H5Gopen2(file, "walls", H5P_DEFAULT), H5Gclose);
    if (g.id < 0) r.fail("missing group walls");
    const auto names = splitLines(r.text(g, "names")), shapes = splitLines(r.text(g, "shapes"));
    const auto pos = r.arrays3("walls/position"), force = r.arrays3("walls/force"),
               torque = r.arrays3("walls/torque");
    if (force.size() != pos.size() || torque.size() != pos.size())
      r.fail("the wall datasets differ in length");
    // Wall geometry came in later: files without it keep the defaults.
    const bool geom = H5Lexists(g.id, "direction", H5P_DEFAULT) > 0;
    std::vector<std::array<double, 3>> dir, half, rhl;
    if (geom) {
      dir = r.arrays3("walls/direction");
      half = r.arrays3("walls/half_extent");
      rhl = r.arrays3("walls/radius_half_length_inside");
    }
    for (std::size_t i = 0; i < pos.size(); ++i) {
      WallState ws;
      ws.name = i < names.size() ? names[i] : "";
      ws.shape = i < shapes.size() ? shapes[i] : "";
      ws.position = pos[i];
      ws.force = force[i];
      ws.torque = torque[i];
      if (geom && i < dir.size() && i < half.size() && i < rhl.size()) {
        ws.direction = dir[i];
        ws.half_extent = half[i];
        ws.radius = rhl[i][0];
        ws.half_length = rhl[i][1];
        ws.inside = rhl[i][2] != 0.0;
      }
      bed.walls.push_back(ws);
    }
  }
  bed.engine_state = readEngineState(r, file);
  if (extra) readExtra(r, file, *extra);
  return bed;
}

void registerBedCodecs(ModuleRegistry& registry) {
  ProductCodec bed;
  bed.extension = ".h5";
  bed.save = [](const Product& p, const MaterialTable& mats, const std::filesystem::path& f) {
    writeBedFile(dynamic_cast<const BedProduct&>(p), mats, f.string());
  };
  bed.load = [](const std::filesystem::path& f,
                MaterialTable& mats) -> std::shared_ptr<const Product> {
    return std::make_shared<BedProduct>(readBedFile(f.string(), mats));
  };
  registry.addProductCodec(product::kBed, bed);
  // Particles: their bodies as a bed with nothing else.
  ProductCodec particles;
  particles.extension = ".h5";
  particles.save = [](const Product& p, const MaterialTable& mats, const std::filesystem::path& f) {
    BedProduct b;
    b.bodies = dynamic_cast<const ParticlesProduct&>(p).bodies;
    writeBedFile(b, mats, f.string());
  };
  particles.load = [](const std::filesystem::path& f,
                      MaterialTable& mats) -> std::shared_ptr<const Product> {
    auto out = std::make_shared<ParticlesProduct>();
    out->bodies = readBedFile(f.string(), mats).bodies;
    return out;
  };
  registry.addProductCodec(product::kParticles, particles);
}

}  // namespace powderbed
