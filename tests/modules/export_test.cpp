// Exports read back equal: OpenVDB, HDF5 (+ XDMF through libxdmf, the library behind
// ParaView's XDMF3 reader), VTK image and poly data through VTK's readers, the LIGGGHTS
// dump and the CSV particle list.
#include <gtest/gtest.h>

#include <hdf5.h>

#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <vtkDataArray.h>
#include <vtkDataObjectTreeIterator.h>
#ifdef POWDERBED_HAVE_VTK_GLTF
#include <vtkGLTFReader.h>
#endif
#include <vtkImageData.h>
#include <vtkMultiBlockDataSet.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkXMLImageDataReader.h>
#include <vtkXMLPolyDataReader.h>

#ifdef POWDERBED_HAVE_XDMF
#include <XdmfAttribute.hpp>
#include <XdmfDomain.hpp>
#include <XdmfGeometry.hpp>
#include <XdmfReader.hpp>
#include <XdmfRegularGrid.hpp>
#endif

#include "export/export.hpp"
#include "test_util.hpp"

namespace powderbed::exporter {
namespace {

namespace fs = std::filesystem;

BedProduct smallBed() {
  BedProduct bed;
  BodyStore& b = bed.bodies;
  b.addSphere({40e-6, 30e-6, 12e-6}, 10e-6, 0, 1000);
  const std::vector<ClumpMember> two{{{-6e-6, 0, 0}, 8e-6}, {{6e-6, 0, 0}, 7e-6}};
  b.addClump({80e-6, 30e-6, 10e-6}, {std::cos(0.3), 0, 0, std::sin(0.3)}, two,
             {1e-12, {1e-22, 1e-22, 1e-22}}, 0);
  b.addFibre({{20e-6, 60e-6, 5e-6}, {40e-6, 60e-6, 5e-6}, {60e-6, 60e-6, 5e-6}}, 4e-6, 1,
             {1e-13, 1e-13, 1e-13}, {1e-25, 1e-25, 1e-25});
  bed.periodic = {false, true, false};
  bed.domain_min = {0, 0, 0};
  bed.domain_max = {0, 100e-6, 0};
  bed.layer = 2;
  return bed;
}

vdb::PeriodicFrame frameOf(const BedProduct& bed) {
  vdb::PeriodicFrame f;
  f.periodic = bed.periodic;
  f.lo = bed.domain_min;
  f.hi = bed.domain_max;
  return f;
}

std::shared_ptr<vdb::BedGrids> gridsOf(const BedProduct& bed) {
  auto g = std::make_shared<vdb::BedGrids>();
  const auto vb =
      vdb::voxelise(vdb::solidPrimitives(bed.bodies, frameOf(bed)), vdb::VoxelOptions{});
  g->sdf = vb.sdf;
  g->fraction = vb.fraction;
  g->voxel_um = 1.5;
  g->layer = bed.layer;
  g->box = {{0, 0, 0}, {120, 100, 30}};
  const auto por = vdb::porosityFields(*g->fraction, 1.5, g->box, 10);
  g->porosity = por.porosity;
  g->porosity_voxel_um = por.window_um;
  return g;
}

TEST(Export, ParticleListsExpandClumpsAndFibresAndReadBack) {
  const BedProduct bed = smallBed();
  const auto s = expandToSpheres(bed.bodies, frameOf(bed), 1.0);
  // 1 sphere + 2 members + a 40 um fibre of radius 4 um: 20 um bonds, 5 steps each,
  // shared middle node: 11 spheres.
  ASSERT_EQ(s.size(), 1u + 2u + 11u);
  for (std::size_t i = 4; i < s.size(); ++i)
    EXPECT_NEAR(s[i].p[0] - s[i - 1].p[0], 4e-6, 1e-12);  // spacing = the fibre radius
  EXPECT_NEAR(s[3].p[0], 20e-6, 1e-15);
  EXPECT_NEAR(s.back().p[0], 60e-6, 1e-15);
  // Clump members at their world positions: rotated by 2 x 0.3 rad about z.
  EXPECT_NEAR(s[1].p[0], 80e-6 - 6e-6 * std::cos(0.6), 1e-15);
  EXPECT_NEAR(s[1].p[1], 30e-6 - 6e-6 * std::sin(0.6), 1e-15);

  const testing::TempDir tmp_export_lists("export_lists");
  const fs::path dir = tmp_export_lists.path();
  writeLiggghtsDump(s, bed, 1.0, (dir / "bed.liggghts").string());
  writeParticleCsv(s, 1e6, (dir / "bed.csv").string());
  std::ifstream d(dir / "bed.liggghts");
  std::string line;
  std::getline(d, line);
  EXPECT_EQ(line, "ITEM: TIMESTEP");
  std::getline(d, line);
  std::getline(d, line);
  EXPECT_EQ(line, "ITEM: NUMBER OF ATOMS");
  std::size_t n = 0;
  d >> n;
  EXPECT_EQ(n, s.size());
  std::getline(d, line);
  std::getline(d, line);
  EXPECT_EQ(line, "ITEM: BOX BOUNDS ff pp ff");
  double ylo, yhi;
  std::getline(d, line);
  d >> ylo >> yhi;
  EXPECT_DOUBLE_EQ(yhi, 100e-6);
  std::getline(d, line);
  std::getline(d, line);
  std::getline(d, line);
  EXPECT_EQ(line, "ITEM: ATOMS x y z radius id type");
  for (std::size_t i = 0; i < s.size(); ++i) {
    double x, y, z, r;
    long long id;
    int type;
    d >> x >> y >> z >> r >> id >> type;
    EXPECT_EQ(x, s[i].p[0]);
    EXPECT_EQ(z, s[i].p[2]);
    EXPECT_EQ(r, s[i].r);
    EXPECT_EQ(type, s[i].material + 1);
  }
  std::ifstream c(dir / "bed.csv");
  std::getline(c, line);
  EXPECT_EQ(line, "x,y,z,r");
  std::size_t rows = 0;
  while (std::getline(c, line)) {
    std::stringstream ss(line);
    double v[4];
    char comma;
    ss >> v[0] >> comma >> v[1] >> comma >> v[2] >> comma >> v[3];
    EXPECT_NEAR(v[3], s[rows].r * 1e6, 1e-9);
    EXPECT_NEAR(v[1], s[rows].p[1] * 1e6, 1e-9);
    ++rows;
  }
  EXPECT_EQ(rows, s.size());
}

TEST(Export, FibreChainHoldsTheStatedShareOfTheFibreVolume) {
  // Spheres of radius r every s along a straight 100 um fibre: the union's volume is
  // pi r^2 L (1 - s^2 / (12 r^2)) + 4/3 pi r^3 (average of pi (r^2 - u^2) over |u| < s/2).
  const double r = 4e-6, L = 100e-6;
  BodyStore b;
  b.addFibre({{0, 0, 0}, {L / 2, 0, 0}, {L, 0, 0}}, r, 0, {1e-13, 1e-13, 1e-13},
             {1e-25, 1e-25, 1e-25});
  for (double f : {0.5, 1.0}) {
    const auto s = expandToSpheres(b, vdb::PeriodicFrame{}, f);
    std::vector<vdb::SolidPrimitive> prims;
    for (const auto& q : s)
      prims.push_back({{q.p[0] * 1e6, q.p[1] * 1e6, q.p[2] * 1e6},
                       {q.p[0] * 1e6, q.p[1] * 1e6, q.p[2] * 1e6},
                       q.r * 1e6,
                       0});
    vdb::VoxelOptions vo;
    vo.voxel_um = 0.5;
    const auto vb = vdb::voxelise(prims, vo);
    double v = 0;
    for (auto it = vb.fraction->cbeginValueOn(); it; ++it)
      v += *it;
    v *= 0.125;
    // The spacing is the largest one <= f r that divides each 50 um bond evenly.
    const double ru = 4.0, Lu = 100.0, su = 50.0 / std::ceil(50.0 / (f * ru));
    const double want =
        M_PI * ru * ru * Lu * (1 - su * su / (12 * ru * ru)) + 4.0 / 3.0 * M_PI * ru * ru * ru;
    EXPECT_NEAR(v / want, 1.0, 0.005) << "spacing " << f << " r";
  }
}

TEST(Export, VdbReadsBackEqual) {
  const BedProduct bed = smallBed();
  const auto g = gridsOf(bed);
  const testing::TempDir tmp_export_vdb("export_vdb");
  const fs::path dir = tmp_export_vdb.path();
  writeVdb(*g, (dir / "bed.vdb").string());
  openvdb::io::File file((dir / "bed.vdb").string());
  file.open();
  auto meta = file.getMetadata();
  EXPECT_EQ(meta->metaValue<std::string>("units"), "um");
  EXPECT_EQ(meta->metaValue<int>("layer_index"), 2);
  for (const auto& orig : {g->sdf, g->fraction, g->porosity}) {
    auto back = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid(orig->getName()));
    ASSERT_TRUE(back) << orig->getName();
    EXPECT_EQ(back->activeVoxelCount(), orig->activeVoxelCount());
    EXPECT_EQ(back->getGridClass(), orig->getGridClass());
    EXPECT_EQ(back->transform(), orig->transform());
    auto acc = back->getConstAccessor();
    std::size_t diff = 0;
    for (auto it = orig->cbeginValueOn(); it; ++it)
      diff += acc.getValue(it.getCoord()) != *it;
    EXPECT_EQ(diff, 0u) << orig->getName();
  }
  file.close();
}

std::vector<float> readH5(const std::string& path, const std::string& name,
                          std::array<hsize_t, 3>& dims, std::array<double, 3>& origin) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  const hid_t d = H5Dopen2(f, name.c_str(), H5P_DEFAULT);
  const hid_t sp = H5Dget_space(d);
  H5Sget_simple_extent_dims(sp, dims.data(), nullptr);
  std::vector<float> v(dims[0] * dims[1] * dims[2]);
  H5Dread(d, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  const hid_t a = H5Aopen(d, "origin_um", H5P_DEFAULT);
  H5Aread(a, H5T_NATIVE_DOUBLE, origin.data());
  H5Aclose(a);
  H5Sclose(sp);
  H5Dclose(d);
  H5Fclose(f);
  return v;
}

TEST(Export, Hdf5XdmfAndVtiReadBackEqual) {
  const BedProduct bed = smallBed();
  const auto g = gridsOf(bed);
  const testing::TempDir tmp_export_h5("export_h5");
  const fs::path dir = tmp_export_h5.path();
  const std::vector<DenseBlock> fine{denseBlock(*g->fraction, g->box), denseBlock(*g->sdf, g->box)};
  std::vector<DenseBlock> all = fine;
  all.push_back(denseBlock(*g->porosity, g->box));
  // The block covers the box: 0..120 um at 1.5 um is voxels 0..80.
  EXPECT_EQ(fine[0].i0[0], 0);
  EXPECT_EQ(fine[0].n[0], 81);
  const auto h5 = (dir / "bed_grids.h5").string(), xdmf = (dir / "bed_grids.xdmf").string();
  writeHdf5WithXdmf(all, g->layer, h5, xdmf);
  writeVti(fine, (dir / "bed_grids.vti").string());

  // HDF5: every voxel equals the grid's value.
  for (const auto& b : all) {
    std::array<hsize_t, 3> dims{};
    std::array<double, 3> origin{};
    const auto v = readH5(h5, b.name, dims, origin);
    ASSERT_EQ(dims[0], static_cast<hsize_t>(b.n[2]));
    ASSERT_EQ(dims[2], static_cast<hsize_t>(b.n[0]));
    const auto& grid = b.name == "sdf"        ? *g->sdf
                       : b.name == "porosity" ? *g->porosity
                                              : *g->fraction;
    auto acc = grid.getConstAccessor();
    std::size_t diff = 0;
    for (int c = 0; c < b.n[2]; ++c)
      for (int bb = 0; bb < b.n[1]; ++bb)
        for (int a = 0; a < b.n[0]; ++a)
          diff += v[(static_cast<std::size_t>(c) * b.n[1] + bb) * b.n[0] + a] !=
                  acc.getValue(openvdb::Coord(b.i0[0] + a, b.i0[1] + bb, b.i0[2] + c));
    EXPECT_EQ(diff, 0u) << b.name;
    const auto w = grid.transform().indexToWorld(openvdb::Coord(b.i0[0], b.i0[1], b.i0[2]));
    EXPECT_DOUBLE_EQ(origin[0], w[0]);
    EXPECT_DOUBLE_EQ(origin[2], w[2]);
  }

#ifdef POWDERBED_HAVE_XDMF
  // XDMF: two uniform grids; the heavy data resolves to the same numbers.
  auto domain = shared_dynamic_cast<XdmfDomain>(XdmfReader::New()->read(xdmf));
  ASSERT_TRUE(domain);
  ASSERT_EQ(domain->getNumberRegularGrids(), 2u);
  auto grid = domain->getRegularGrid("voxel_grid");
  ASSERT_TRUE(grid);
  auto frac = grid->getAttribute("solid_fraction");
  ASSERT_TRUE(frac);
  frac->read();
  ASSERT_EQ(frac->getSize(), fine[0].values.size());
  std::size_t diff = 0;
  for (std::size_t i = 0; i < fine[0].values.size(); i += 7)
    diff += frac->getValue<float>(i) != fine[0].values[i];
  EXPECT_EQ(diff, 0u);
  auto dims = grid->getDimensions();
  dims->read();
  EXPECT_EQ(dims->getValue<unsigned int>(0), static_cast<unsigned int>(fine[0].n[2]));
  EXPECT_EQ(dims->getValue<unsigned int>(2), static_cast<unsigned int>(fine[0].n[0]));
  auto pgrid = domain->getRegularGrid("porosity_grid");
  ASSERT_TRUE(pgrid);
  ASSERT_TRUE(pgrid->getAttribute("porosity"));
  auto spacing = pgrid->getBrickSize();
  spacing->read();
  EXPECT_DOUBLE_EQ(spacing->getValue<double>(0), 15.0);
#else
  ADD_FAILURE() << "built without libxdmf (Debian: libxdmf-dev): the XDMF file is not checked";
#endif

  // VTK image data through VTK's reader.
  vtkNew<vtkXMLImageDataReader> r;
  r->SetFileName((dir / "bed_grids.vti").string().c_str());
  r->Update();
  vtkImageData* img = r->GetOutput();
  int d[3];
  img->GetDimensions(d);
  EXPECT_EQ(d[0], fine[0].n[0]);
  EXPECT_EQ(d[2], fine[0].n[2]);
  double o[3];
  img->GetOrigin(o);
  EXPECT_DOUBLE_EQ(o[2], fine[0].i0_world[2]);
  for (const auto& b : fine) {
    vtkDataArray* a = img->GetPointData()->GetArray(b.name.c_str());
    ASSERT_NE(a, nullptr) << b.name;
    std::size_t diff2 = 0;
    for (std::size_t i = 0; i < b.values.size(); ++i)
      diff2 += static_cast<float>(a->GetTuple1(static_cast<vtkIdType>(i))) != b.values[i];
    EXPECT_EQ(diff2, 0u) << b.name;
  }
}

TEST(Export, VtpHoldsEverySphereWithItsRadius) {
  const BedProduct bed = smallBed();
  const auto s = expandToSpheres(bed.bodies, frameOf(bed), 1.0);
  const testing::TempDir tmp_export_vtp("export_vtp");
  const fs::path dir = tmp_export_vtp.path();
  writeParticlesVtp(s, (dir / "p.vtp").string());
  vtkNew<vtkXMLPolyDataReader> r;
  r->SetFileName((dir / "p.vtp").string().c_str());
  r->Update();
  vtkPolyData* pd = r->GetOutput();
  ASSERT_EQ(pd->GetNumberOfPoints(), static_cast<vtkIdType>(s.size()));
  vtkDataArray* rad = pd->GetPointData()->GetArray("radius_um");
  ASSERT_NE(rad, nullptr);
  for (std::size_t i = 0; i < s.size(); ++i) {
    EXPECT_DOUBLE_EQ(rad->GetTuple1(static_cast<vtkIdType>(i)), s[i].r * 1e6);
    double p[3];
    pd->GetPoint(static_cast<vtkIdType>(i), p);
    EXPECT_DOUBLE_EQ(p[0], s[i].p[0] * 1e6);
  }
  EXPECT_NE(pd->GetPointData()->GetArray("velocity_m_per_s"), nullptr);
}

// The .glb is glTF 2.0 as VTK's own reader understands it: one mesh per sphere of the
// list, centred on it, of its radius (the icosphere reaches the unit sphere on the axes).
TEST(Export, GltfHoldsEverySphereWhereItIs) {
  const BedProduct bed = smallBed();
  const auto s = expandToSpheres(bed.bodies, frameOf(bed), 1.0);
  const testing::TempDir tmp_export_gltf("export_gltf");
  const fs::path file = tmp_export_gltf.path() / "bed.glb";
  writeGltf(s, file.string());
  const std::string bytes = testing::readFile(file);
  ASSERT_GE(bytes.size(), 28u);
  EXPECT_EQ(bytes.substr(0, 4), "glTF");
  std::uint32_t version = 0, length = 0;
  std::memcpy(&version, bytes.data() + 4, 4);
  std::memcpy(&length, bytes.data() + 8, 4);
  EXPECT_EQ(version, 2u);
  EXPECT_EQ(length, bytes.size());
  EXPECT_EQ(bytes.substr(16, 4), "JSON");
#ifdef POWDERBED_HAVE_VTK_GLTF
  vtkNew<vtkGLTFReader> r;
  r->SetFileName(file.string().c_str());
  r->Update();
  vtkNew<vtkDataObjectTreeIterator> it;
  it->SetDataSet(r->GetOutput());
  it->VisitOnlyLeavesOn();
  std::vector<std::array<double, 6>> boxes;
  for (it->InitTraversal(); !it->IsDoneWithTraversal(); it->GoToNextItem()) {
    auto* pd = vtkPolyData::SafeDownCast(it->GetCurrentDataObject());
    ASSERT_NE(pd, nullptr);
    EXPECT_EQ(pd->GetNumberOfPoints(), 42);
    EXPECT_EQ(pd->GetNumberOfPolys(), 80);
    std::array<double, 6> b{};
    pd->GetBounds(b.data());
    boxes.push_back(b);
  }
  ASSERT_EQ(boxes.size(), s.size());
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      const double lo = boxes[i][2 * k], hi = boxes[i][2 * k + 1];
      EXPECT_NEAR(0.5 * (lo + hi), s[i].p[k], 1e-6 * s[i].r) << i << " axis " << k;
      EXPECT_NEAR(0.5 * (hi - lo), s[i].r, 1e-6 * s[i].r) << i << " axis " << k;
    }
#endif
}

}  // namespace
}  // namespace powderbed::exporter
