#include "export/export.hpp"

#include "powderbed/output_file.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <vtkCellArray.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkTypeInt64Array.h>
#include <vtkXMLImageDataWriter.h>
#include <vtkXMLPolyDataWriter.h>

namespace powderbed::exporter {

namespace {
constexpr double kUm = 1e6;

std::runtime_error fileError(const std::string& path, const std::string& what) {
  return std::runtime_error(path + ": " + what);
}
}  // namespace

std::vector<ListSphere> expandToSpheres(const BodyStore& b, const vdb::PeriodicFrame& frame,
                                        double factor) {
  if (!(factor > 0.0) || factor > 2.0)
    throw std::invalid_argument("the fibre sphere spacing must be in (0, 2] fibre radii");
  std::vector<ListSphere> out;
  for (const auto& p : vdb::bedPrimitives(b, frame)) {
    const auto i = static_cast<std::size_t>(p.body);
    ListSphere base;
    base.body_id = b.id[i];
    base.material = b.material[i];
    base.v = {b.vx[i], b.vy[i], b.vz[i]};
    if (p.fibre < 0) {
      base.kind = b.kind[i] == BodyKind::kClump ? 1 : 0;
      for (const auto& q : p.prims) {
        ListSphere s = base;
        s.p = {q.a[0] / kUm, q.a[1] / kUm, q.a[2] / kUm};
        s.r = q.r / kUm;
        out.push_back(s);
      }
      continue;
    }
    base.kind = 2;
    for (std::size_t k = 0; k < p.prims.size(); ++k) {
      const auto& q = p.prims[k];
      const double len =
          std::sqrt((q.b[0] - q.a[0]) * (q.b[0] - q.a[0]) + (q.b[1] - q.a[1]) * (q.b[1] - q.a[1]) +
                    (q.b[2] - q.a[2]) * (q.b[2] - q.a[2]));
      const int n = std::max(1, static_cast<int>(std::ceil(len / (factor * q.r) - 1e-9)));
      // The bond's velocity varies from node to node; the nearer node's is given.
      const auto na = static_cast<std::size_t>(
          b.bond_a[static_cast<std::size_t>(b.fibre_first_bond[static_cast<std::size_t>(p.fibre)]) +
                   k]);
      const auto nb = static_cast<std::size_t>(
          b.bond_b[static_cast<std::size_t>(b.fibre_first_bond[static_cast<std::size_t>(p.fibre)]) +
                   k]);
      for (int j = (k == 0 ? 0 : 1); j <= n; ++j) {
        const double t = static_cast<double>(j) / n;
        ListSphere s = base;
        for (int ax = 0; ax < 3; ++ax)
          s.p[static_cast<std::size_t>(ax)] = (q.a[ax] + t * (q.b[ax] - q.a[ax])) / kUm;
        s.r = q.r / kUm;
        const std::size_t node = t < 0.5 ? na : nb;
        s.v = {b.vx[node], b.vy[node], b.vz[node]};
        out.push_back(s);
      }
    }
  }
  return out;
}

void writeLiggghtsDump(const std::vector<ListSphere>& s, const BedProduct& bed, double scale,
                       const std::string& path) {
  OutputFile f(path);
  std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const auto& q : s)
    for (int k = 0; k < 3; ++k) {
      lo[static_cast<std::size_t>(k)] =
          std::min(lo[static_cast<std::size_t>(k)], q.p[static_cast<std::size_t>(k)] - q.r);
      hi[static_cast<std::size_t>(k)] =
          std::max(hi[static_cast<std::size_t>(k)], q.p[static_cast<std::size_t>(k)] + q.r);
    }
  for (int k = 0; k < 3; ++k)
    if (bed.periodic[static_cast<std::size_t>(k)] &&
        bed.domain_max[static_cast<std::size_t>(k)] > bed.domain_min[static_cast<std::size_t>(k)])
      lo[static_cast<std::size_t>(k)] = bed.domain_min[static_cast<std::size_t>(k)],
      hi[static_cast<std::size_t>(k)] = bed.domain_max[static_cast<std::size_t>(k)];
  if (s.empty()) lo = hi = {0, 0, 0};
  char buf[256];
  f << "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n" << s.size() << "\nITEM: BOX BOUNDS";
  for (int k = 0; k < 3; ++k)
    f << (bed.periodic[static_cast<std::size_t>(k)] ? " pp" : " ff");
  f << "\n";
  for (int k = 0; k < 3; ++k) {
    std::snprintf(buf, sizeof buf, "%.17g %.17g\n", lo[static_cast<std::size_t>(k)] * scale,
                  hi[static_cast<std::size_t>(k)] * scale);
    f << buf;
  }
  f << "ITEM: ATOMS x y z radius id type\n";
  for (const auto& q : s) {
    std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g %.17g %lld %d\n", q.p[0] * scale,
                  q.p[1] * scale, q.p[2] * scale, q.r * scale, static_cast<long long>(q.body_id),
                  q.material + 1);
    f << buf;
  }
  f.commit();
}

void writeParticleCsv(const std::vector<ListSphere>& s, double scale, const std::string& path) {
  OutputFile f(path);
  f << "x,y,z,r\n";
  char buf[160];
  for (const auto& q : s) {
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g\n", q.p[0] * scale, q.p[1] * scale,
                  q.p[2] * scale, q.r * scale);
    f << buf;
  }
  f.commit();
}

void writeParticlesVtp(const std::vector<ListSphere>& s, const std::string& path) {
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  vtkNew<vtkDoubleArray> radius, vel;
  radius->SetName("radius_um");
  vel->SetName("velocity_m_per_s");
  vel->SetNumberOfComponents(3);
  vtkNew<vtkTypeInt64Array> ids;
  ids->SetName("body_id");
  vtkNew<vtkIntArray> kind, mat;
  kind->SetName("kind");
  mat->SetName("material");
  vtkNew<vtkCellArray> verts;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto& q = s[i];
    pts->InsertNextPoint(q.p[0] * kUm, q.p[1] * kUm, q.p[2] * kUm);
    radius->InsertNextValue(q.r * kUm);
    vel->InsertNextTuple3(q.v[0], q.v[1], q.v[2]);
    ids->InsertNextValue(q.body_id);
    kind->InsertNextValue(q.kind);
    mat->InsertNextValue(q.material);
    const vtkIdType id = static_cast<vtkIdType>(i);
    verts->InsertNextCell(1, &id);
  }
  vtkNew<vtkPolyData> pd;
  pd->SetPoints(pts);
  pd->SetVerts(verts);
  pd->GetPointData()->AddArray(radius);
  pd->GetPointData()->SetScalars(radius);
  pd->GetPointData()->AddArray(vel);
  pd->GetPointData()->AddArray(ids);
  pd->GetPointData()->AddArray(kind);
  pd->GetPointData()->AddArray(mat);
  vtkNew<vtkXMLPolyDataWriter> w;
  w->SetInputData(pd);
  w->SetDataModeToAppended();
  w->SetCompressorTypeToZLib();
  w->WriteToOutputStringOn();  // then written whole, or not at all
  if (w->Write() != 1) throw fileError(path, "VTK could not write it");
  writeFileAtomically(path, w->GetOutputString());
}

DenseBlock denseBlock(const openvdb::FloatGrid& grid, const vdb::BoxUm& box) {
  DenseBlock d;
  d.name = grid.getName();
  d.voxel_um = grid.voxelSize()[0];
  // Index of the voxel whose centre is nearest each face (grids may carry a translation,
  // e.g. the coarse porosity grid).
  const auto& xf = grid.transform();
  const openvdb::Vec3d ilo = xf.worldToIndex(openvdb::Vec3d(box.lo[0], box.lo[1], box.lo[2]));
  const openvdb::Vec3d ihi = xf.worldToIndex(openvdb::Vec3d(box.hi[0], box.hi[1], box.hi[2]));
  for (int k = 0; k < 3; ++k) {
    d.i0[static_cast<std::size_t>(k)] = static_cast<int>(std::floor(ilo[k] + 0.5));
    const int i1 = static_cast<int>(std::ceil(ihi[k] - 0.5));
    d.n[static_cast<std::size_t>(k)] = std::max(0, i1 - d.i0[static_cast<std::size_t>(k)] + 1);
  }
  d.values.resize(static_cast<std::size_t>(d.n[0]) * d.n[1] * d.n[2]);
  tbb::parallel_for(tbb::blocked_range<int>(0, d.n[2]), [&](const tbb::blocked_range<int>& r) {
    auto acc = grid.getConstAccessor();
    for (int c = r.begin(); c != r.end(); ++c)
      for (int b = 0; b < d.n[1]; ++b)
        for (int a = 0; a < d.n[0]; ++a)
          d.values[(static_cast<std::size_t>(c) * d.n[1] + b) * d.n[0] + a] =
              acc.getValue(openvdb::Coord(d.i0[0] + a, d.i0[1] + b, d.i0[2] + c));
  });
  // Record the world origin through the transform (the coarse grid is translated).
  const auto o = xf.indexToWorld(openvdb::Coord(d.i0[0], d.i0[1], d.i0[2]));
  d.i0_world = {o[0], o[1], o[2]};
  return d;
}

void writeVdb(const vdb::BedGrids& g, const std::string& path) {
  vdb::ensureOpenVdb();
  openvdb::GridPtrVec grids;
  for (const auto& p : {g.sdf, g.fraction, g.porosity})
    if (p) grids.push_back(p);
  openvdb::MetaMap meta;
  meta.insertMeta("units", openvdb::StringMetadata("um"));
  meta.insertMeta("layer_index", openvdb::Int32Metadata(g.layer));
  meta.insertMeta("voxel_size_um", openvdb::DoubleMetadata(g.voxel_um));
  meta.insertMeta("analysis_box_min_um",
                  openvdb::Vec3DMetadata(openvdb::Vec3d(g.box.lo[0], g.box.lo[1], g.box.lo[2])));
  meta.insertMeta("analysis_box_max_um",
                  openvdb::Vec3DMetadata(openvdb::Vec3d(g.box.hi[0], g.box.hi[1], g.box.hi[2])));
  meta.insertMeta("writer", openvdb::StringMetadata("powderbed"));
  // Written under a temporary name and read back (its header, metadata and grid
  // descriptors) before it takes the real name: a full disk leaves no truncated file.
  const std::string part = path + ".part";
  try {
    {
      openvdb::io::File file(part);
      file.setCompression(openvdb::io::COMPRESS_ZIP | openvdb::io::COMPRESS_ACTIVE_MASK);
      file.write(grids, meta);
      file.close();
    }
    std::size_t found = 0;
    try {
      openvdb::io::File check(part);
      check.open(/*delayLoad=*/true);
      found = check.readAllGridMetadata()->size();
      check.close();
    } catch (const openvdb::Exception&) {
      // What a truncated file makes the reader say is no help (and may hold its bytes).
    }
    if (found != grids.size())
      throw openvdb::IoError("it does not read back whole (" + std::to_string(found) + " of " +
                             std::to_string(grids.size()) + " grids; a full disk?)");
  } catch (const openvdb::Exception& e) {
    std::error_code ec;
    std::filesystem::remove(part, ec);
    throw fileError(path, std::string("OpenVDB could not write it: ") + e.what());
  }
  std::error_code ec;
  std::filesystem::rename(part, path, ec);
  if (ec) throw fileError(path, "cannot be moved into place: " + ec.message());
}

namespace {

void h5Attr(hid_t obj, const char* name, const double* v, hsize_t n) {
  const hid_t sp = H5Screate_simple(1, &n, nullptr);
  const hid_t a = H5Acreate2(obj, name, H5T_NATIVE_DOUBLE, sp, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, H5T_NATIVE_DOUBLE, v);
  H5Aclose(a);
  H5Sclose(sp);
}
void h5Attr(hid_t obj, const char* name, const std::string& s) {
  const hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, s.size() + 1);
  const hid_t sp = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name, t, sp, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, t, s.c_str());
  H5Aclose(a);
  H5Sclose(sp);
  H5Tclose(t);
}

}  // namespace

void writeHdf5WithXdmf(const std::vector<DenseBlock>& blocks, int layer, const std::string& h5_path,
                       const std::string& xdmf_path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // failures are reported by exception
  // Under a temporary name until HDF5 has closed it without error.
  const std::string part = h5_path + ".part";
  const hid_t f = H5Fcreate(part.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f < 0) throw fileError(h5_path, "HDF5 could not create it");
  auto dropPart = [&]() {
    std::error_code ec;
    std::filesystem::remove(part, ec);
  };
  h5Attr(f, "units", std::string("um"));
  const double lay = layer;
  h5Attr(f, "layer_index", &lay, 1);
  h5Attr(f, "layout",
         std::string("datasets [nz][ny][nx], x fastest; value of voxel (i, j, k) "
                     "at origin_um + (i, j, k) * spacing_um (voxel centres)"));
  for (const auto& b : blocks) {
    const hsize_t dims[3] = {static_cast<hsize_t>(b.n[2]), static_cast<hsize_t>(b.n[1]),
                             static_cast<hsize_t>(b.n[0])};
    const hid_t sp = H5Screate_simple(3, dims, nullptr);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    if (dims[0] && dims[1] && dims[2]) {
      const hsize_t chunk[3] = {std::min<hsize_t>(dims[0], 16), std::min<hsize_t>(dims[1], 64),
                                std::min<hsize_t>(dims[2], 64)};
      H5Pset_chunk(dcpl, 3, chunk);
      H5Pset_deflate(dcpl, 4);
    }
    const hid_t d =
        H5Dcreate2(f, b.name.c_str(), H5T_NATIVE_FLOAT, sp, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    if (d < 0 ||
        H5Dwrite(d, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, b.values.data()) < 0) {
      H5Fclose(f);
      dropPart();
      throw fileError(h5_path, "HDF5 could not write dataset " + b.name + " (a full disk?)");
    }
    const double spacing[3] = {b.voxel_um, b.voxel_um, b.voxel_um};
    h5Attr(d, "origin_um", b.i0_world.data(), 3);
    h5Attr(d, "spacing_um", spacing, 3);
    h5Attr(d, "units",
           b.name == "sdf" ? std::string("um (signed distance, negative inside)")
                           : std::string("1 (volume fraction)"));
    H5Dclose(d);
    H5Pclose(dcpl);
    H5Sclose(sp);
  }
  if (H5Fclose(f) < 0) {
    dropPart();
    throw fileError(h5_path, std::string("HDF5 could not finish it (") + std::strerror(errno) +
                                 "; a full disk?)");
  }
  {
    std::error_code ec;
    std::filesystem::rename(part, h5_path, ec);
    if (ec) throw fileError(h5_path, "cannot be moved into place: " + ec.message());
  }

  // XDMF 2 (read by ParaView's XDMF readers): one uniform grid per resolution.
  OutputFile x(xdmf_path);
  const std::string h5_name = std::filesystem::path(h5_path).filename().string();
  x << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
    << "<Xdmf Version=\"2.0\">\n  <Domain>\n";
  std::vector<bool> done(blocks.size(), false);
  char buf[512];
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    if (done[i]) continue;
    const auto& b = blocks[i];
    const std::string dims =
        std::to_string(b.n[2]) + " " + std::to_string(b.n[1]) + " " + std::to_string(b.n[0]);
    x << "    <Grid Name=\"" << (b.name == "porosity" ? "porosity_grid" : "voxel_grid")
      << "\" GridType=\"Uniform\">\n"
      << "      <Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"" << dims << "\"/>\n"
      << "      <Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n";
    std::snprintf(buf, sizeof buf,
                  "        <DataItem Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" "
                  "Format=\"XML\">%.17g %.17g %.17g</DataItem>\n"
                  "        <DataItem Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" "
                  "Format=\"XML\">%.17g %.17g %.17g</DataItem>\n",
                  b.i0_world[2], b.i0_world[1], b.i0_world[0], b.voxel_um, b.voxel_um, b.voxel_um);
    x << buf << "      </Geometry>\n";
    for (std::size_t j = i; j < blocks.size(); ++j) {
      const auto& c = blocks[j];
      if (done[j] || c.n != b.n || c.voxel_um != b.voxel_um || c.i0_world != b.i0_world) continue;
      done[j] = true;
      x << "      <Attribute Name=\"" << c.name << "\" AttributeType=\"Scalar\" Center=\"Node\">\n"
        << "        <DataItem Dimensions=\"" << dims
        << "\" NumberType=\"Float\" Precision=\"4\" Format=\"HDF\">" << h5_name << ":/" << c.name
        << "</DataItem>\n      </Attribute>\n";
    }
    x << "    </Grid>\n";
  }
  x << "  </Domain>\n</Xdmf>\n";
  x.commit();
}

void writeVti(const std::vector<DenseBlock>& blocks, const std::string& path) {
  if (blocks.empty()) throw fileError(path, "no grid to write");
  const auto& b0 = blocks.front();
  vtkNew<vtkImageData> img;
  img->SetDimensions(b0.n[0], b0.n[1], b0.n[2]);
  img->SetOrigin(b0.i0_world[0], b0.i0_world[1], b0.i0_world[2]);
  img->SetSpacing(b0.voxel_um, b0.voxel_um, b0.voxel_um);
  for (const auto& b : blocks) {
    if (b.n != b0.n || b.i0_world != b0.i0_world)
      throw fileError(path, "grids of different extent cannot share one image");
    vtkNew<vtkFloatArray> a;
    a->SetName(b.name.c_str());
    a->SetNumberOfValues(static_cast<vtkIdType>(b.values.size()));
    for (std::size_t i = 0; i < b.values.size(); ++i)
      a->SetValue(static_cast<vtkIdType>(i), b.values[i]);
    img->GetPointData()->AddArray(a);
  }
  vtkNew<vtkXMLImageDataWriter> w;
  w->SetInputData(img);
  w->SetDataModeToAppended();
  w->SetCompressorTypeToZLib();
  w->WriteToOutputStringOn();  // then written whole, or not at all
  if (w->Write() != 1) throw fileError(path, "VTK could not write it");
  writeFileAtomically(path, w->GetOutputString());
}

}  // namespace powderbed::exporter
