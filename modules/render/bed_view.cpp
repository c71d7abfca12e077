#include "render/bed_view.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <vtkActor.h>
#include <vtkActor2D.h>
#include <vtkArrowSource.h>
#include <vtkBillboardTextActor3D.h>
#include <vtkCallbackCommand.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCommand.h>
#include <vtkCubeSource.h>
#include <vtkCylinderSource.h>
#include <vtkDataSetMapper.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkGlyph3DMapper.h>
#include <vtkImageData.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkLineSource.h>
#include <vtkLookupTable.h>
#include <vtkNew.h>
#include <vtkOutlineSource.h>
#include <vtkPNGWriter.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkPolyDataMapper2D.h>
#include <vtkProperty.h>
#include <vtkProperty2D.h>
#include <vtkRenderWindow.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkSphereSource.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkTransform.h>
#include <vtkTransformPolyDataFilter.h>
#include <vtkTubeFilter.h>
#include <vtkWindowToImageFilter.h>

#include "bed_analyser/bed_grids.hpp"
#include "charts.hpp"
#include "render/display.hpp"

namespace powderbed::render {

std::vector<std::string> viewNames() {
  return {"3d", "top", "side", "slab", "fibres", "vectors", "forces", "porosity"};
}

namespace {

constexpr double kUm = 1e6;

double norm3(const std::array<double, 3>& v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

// 1, 2 or 5 times a power of ten, at most x.
double niceBelow(double x) {
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * p <= x) return m * p;
  return p;
}

vtkNew<vtkLookupTable> rainbow(double lo, double hi) {
  vtkNew<vtkLookupTable> lut;
  lut->SetHueRange(0.667, 0.0);  // blue (low) to red (high), as the spec's figures
  lut->SetSaturationRange(1.0, 1.0);
  lut->SetValueRange(1.0, 1.0);
  lut->SetNumberOfTableValues(256);
  lut->SetTableRange(lo, hi);
  lut->Build();
  return lut;
}

struct Scene {
  vtkNew<vtkPoints> sphere_pts;
  vtkNew<vtkDoubleArray> sphere_r, sphere_c;
  vtkNew<vtkPoints> seg_pts;
  vtkNew<vtkDoubleArray> seg_dir, seg_scale, seg_c;
  std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  Scene() {
    sphere_r->SetName("radius");
    sphere_c->SetName("color");
    seg_dir->SetName("dir");
    seg_dir->SetNumberOfComponents(3);
    seg_scale->SetName("scale");
    seg_scale->SetNumberOfComponents(3);
    seg_c->SetName("color");
  }
  void grow(const std::array<double, 3>& p, double r) {
    for (int k = 0; k < 3; ++k) {
      lo[static_cast<std::size_t>(k)] =
          std::min(lo[static_cast<std::size_t>(k)], p[static_cast<std::size_t>(k)] - r);
      hi[static_cast<std::size_t>(k)] =
          std::max(hi[static_cast<std::size_t>(k)], p[static_cast<std::size_t>(k)] + r);
    }
  }
  void sphere(const std::array<double, 3>& p, double r, double c) {
    sphere_pts->InsertNextPoint(p.data());
    sphere_r->InsertNextValue(r);
    sphere_c->InsertNextValue(c);
    grow(p, r);
  }
  void segment(const std::array<double, 3>& a, const std::array<double, 3>& b, double r, double c) {
    const std::array<double, 3> d{b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double len = norm3(d);
    const std::array<double, 3> m{0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])};
    seg_pts->InsertNextPoint(m.data());
    if (len > 0)
      seg_dir->InsertNextTuple3(d[0] / len, d[1] / len, d[2] / len);
    else
      seg_dir->InsertNextTuple3(1, 0, 0);
    seg_scale->InsertNextTuple3(len, 2 * r, 2 * r);
    seg_c->InsertNextValue(c);
    sphere(a, r, c);  // rounded ends and joints
    sphere(b, r, c);
  }
};

vtkNew<vtkActor> glyphActor(vtkPolyData* pd, vtkAlgorithm* source, const char* scale,
                            bool by_components, const char* orient, vtkLookupTable* lut,
                            std::array<double, 2> range, double opacity) {
  vtkNew<vtkGlyph3DMapper> m;
  m->SetInputData(pd);
  m->SetSourceConnection(source->GetOutputPort());
  m->SetScaleArray(scale);
  if (by_components)
    m->SetScaleModeToScaleByVectorComponents();
  else
    m->SetScaleModeToScaleByMagnitude();
  m->SetScaleFactor(1.0);
  if (orient) {
    m->SetOrientationArray(orient);
    m->SetOrientationModeToDirection();
  } else {
    m->OrientOff();
  }
  m->SetScalarModeToUsePointFieldData();
  m->SelectColorArray("color");
  m->SetLookupTable(lut);
  m->SetScalarRange(range[0], range[1]);
  m->ScalarVisibilityOn();
  vtkNew<vtkActor> a;
  a->SetMapper(m);
  a->GetProperty()->SetOpacity(opacity);
  if (opacity < 1.0) {
    a->GetProperty()->SetColor(0.6, 0.6, 0.6);
    m->ScalarVisibilityOff();
  }
  a->GetProperty()->SetSpecular(0.3);
  a->GetProperty()->SetSpecularPower(20);
  return a;
}

void addWalls(vtkRenderer* ren, const BedProduct& bed, const Scene& s, bool see_through) {
  const double span = std::max(s.hi[0] - s.lo[0], s.hi[1] - s.lo[1]);
  // The substrate: the highest horizontal plane at or below the lowest particle; lower
  // ones (catch planes) are not drawn.
  double substrate = -1e300;
  for (const auto& w : bed.walls)
    if (w.shape == "plane" && std::abs(std::abs(w.direction[2]) - 1.0) < 1e-9 &&
        w.position[2] * kUm <= s.lo[2] + 1e-6 * span)
      substrate = std::max(substrate, w.position[2] * kUm);
  for (const auto& w : bed.walls) {
    const std::array<double, 3> p{w.position[0] * kUm, w.position[1] * kUm, w.position[2] * kUm};
    vtkNew<vtkActor> a;
    a->GetProperty()->SetColor(0.55, 0.57, 0.62);
    if (w.shape == "plane") {
      // Horizontal planes (the substrate, catch planes) as a thin plate under the scene.
      if (std::abs(std::abs(w.direction[2]) - 1.0) > 1e-9 || p[2] != substrate) continue;
      vtkNew<vtkCubeSource> c;
      c->SetBounds(s.lo[0] - 0.05 * span, s.hi[0] + 0.05 * span, s.lo[1], s.hi[1],
                   p[2] - 0.02 * span, p[2]);
      vtkNew<vtkPolyDataMapper> m;
      m->SetInputConnection(c->GetOutputPort());
      a->SetMapper(m);
    } else if (w.shape == "cylinder") {
      vtkNew<vtkCylinderSource> c;
      c->SetRadius(w.radius * kUm);
      c->SetHeight(w.half_length > 0 ? 2 * w.half_length * kUm : (s.hi[1] - s.lo[1]) * 1.2);
      c->SetResolution(w.radius * kUm > 2 * span ? 2048 : 96);
      c->SetCapping(!w.inside);
      // vtkCylinderSource's axis is y: turn it onto the wall's axis.
      const std::array<double, 3> y{0, 1, 0};
      const auto& d = w.direction;
      const double dn = norm3(d);
      std::array<double, 3> ax{y[1] * d[2] - y[2] * d[1], y[2] * d[0] - y[0] * d[2],
                               y[0] * d[1] - y[1] * d[0]};
      const double angle =
          std::acos(std::clamp(d[1] / (dn > 0 ? dn : 1.0), -1.0, 1.0)) * 180.0 / M_PI;
      vtkNew<vtkTransform> t;
      t->Translate(p.data());
      if (norm3(ax) > 1e-12) t->RotateWXYZ(angle, ax.data());
      vtkNew<vtkTransformPolyDataFilter> tf;
      tf->SetTransform(t);
      tf->SetInputConnection(c->GetOutputPort());
      vtkNew<vtkPolyDataMapper> m;
      m->SetInputConnection(tf->GetOutputPort());
      a->SetMapper(m);
      // A hollow tube, and the recoater in 3-D views, are see-through: they stand over the
      // powder they would hide.
      if (w.inside || see_through) a->GetProperty()->SetOpacity(0.3);
    } else if (w.shape == "box") {
      vtkNew<vtkCubeSource> c;
      c->SetCenter(p.data());
      c->SetXLength(2 * w.half_extent[0] * kUm);
      c->SetYLength(2 * w.half_extent[1] * kUm);
      c->SetZLength(2 * w.half_extent[2] * kUm);
      vtkNew<vtkPolyDataMapper> m;
      m->SetInputConnection(c->GetOutputPort());
      a->SetMapper(m);
      if (see_through) a->GetProperty()->SetOpacity(0.3);
    } else {
      continue;
    }
    ren->AddActor(a);
  }
}

}  // namespace

std::string removedNote(const ViewResult& r) {
  if (r.removed == 0) return "";
  return "; " + std::to_string(r.removed) + (r.removed == 1 ? " particle" : " particles") +
         " out of the domain, not drawn";
}

namespace {
ViewResult drawBedView(const BedProduct& bed, const ViewOptions& o, const std::string& png,
                       const vdb::BedGrids* grids, bool interactive) {
  const auto names = viewNames();
  if (std::find(names.begin(), names.end(), o.view) == names.end())
    throw std::runtime_error("unknown view '" + o.view +
                             "' (views: 3d, top, side, slab, fibres, "
                             "vectors, forces, porosity)");
  if (o.width < 16 || o.height < 16) throw std::runtime_error("image too small");
  ensureDisplay();
  const auto lock = lockRendering();
  const BodyStore& b = bed.bodies;
  vdb::PeriodicFrame frame;
  frame.periodic = bed.periodic;
  frame.lo = bed.domain_min;
  frame.hi = bed.domain_max;
  const auto parts = vdb::bedPrimitives(b, frame);

  // The slab: given, or the middle fifth of the bodies' y extent.
  double ylo = 1e300, yhi = -1e300;
  for (const auto& p : parts)
    for (const auto& q : p.prims)
      ylo = std::min(ylo, q.a[1] - q.r), yhi = std::max(yhi, q.a[1] + q.r);
  std::array<double, 2> slab{o.slab_y[0] * kUm, o.slab_y[1] * kUm};
  if (o.slab_auto) slab = {ylo + 0.4 * (yhi - ylo), ylo + 0.6 * (yhi - ylo)};
  const bool slabbed = o.view == "slab" || o.view == "vectors" || o.view == "porosity";
  auto inSlab = [&](const vdb::SolidPrimitive& q) {
    const double a = std::min(q.a[1], q.b[1]) - q.r, c = std::max(q.a[1], q.b[1]) + q.r;
    return c >= slab[0] && a <= slab[1];
  };

  // Colour value of a body.
  auto colourOf = [&](std::size_t i, const std::array<double, 3>& p) {
    if (o.color_by == "height") return p[2];
    if (o.color_by == "material") return static_cast<double>(b.material[i]);
    return std::sqrt(b.vx[i] * b.vx[i] + b.vy[i] * b.vy[i] + b.vz[i] * b.vz[i]);
  };
  Scene s;
  ViewResult res;
  res.file = png;
  res.removed = b.particleCount([&](std::size_t i) { return (b.flags[i] & kBodyRemoved) != 0; });
  std::vector<std::array<double, 6>> arrows;  // position, velocity
  for (const auto& p : parts) {
    const bool fibre = p.fibre >= 0;
    if (o.view == "fibres" && !fibre) continue;
    bool any = !slabbed;
    for (const auto& q : p.prims)
      any = any || inSlab(q);
    if (!any) continue;
    for (const auto& q : p.prims) {
      if (slabbed && !inSlab(q)) continue;
      const auto body = static_cast<std::size_t>(q.body);
      const double c = colourOf(body, q.a);
      if (fibre) {
        s.segment(q.a, q.b, q.r, c);
        ++res.fibre_segments;
      } else {
        s.sphere(q.a, q.r, c);
      }
    }
    if (o.view == "vectors") {
      const auto i = static_cast<std::size_t>(p.body);
      const auto& q = p.prims[p.prims.size() / 2];
      arrows.push_back({q.a[0], q.a[1], q.a[2], b.vx[i], b.vy[i], b.vz[i]});
    }
  }
  res.spheres = static_cast<std::size_t>(s.sphere_pts->GetNumberOfPoints());
  if (res.spheres == 0 && o.view != "porosity")
    throw NothingToDrawError("view '" + o.view + "' has nothing to draw (no " +
                             (o.view == "fibres" ? "fibres" : "bodies") +
                             (slabbed ? " in the slab)" : ")"));

  // Colour range.
  // color_max 0 is auto: the largest value in the scene. (Until 2026-12-18 the test was
  // cmax > cmin, so a bed reaching below z = 0, as any pressed onto its substrate, kept a
  // height scale topped at 0 and drew every body in its top colour.)
  double cmax = o.color_max;
  double cmin = 0.0;
  if (o.color_by == "height") cmin = s.lo[2];
  if (!(cmax > 0.0) || !(cmax > cmin)) {
    cmax = cmin;
    for (vtkIdType i = 0; i < s.sphere_c->GetNumberOfTuples(); ++i)
      cmax = std::max(cmax, s.sphere_c->GetValue(i));
    if (!(cmax > cmin)) cmax = cmin + (o.color_by == "velocity" ? 1e-3 : 1.0);
  }
  res.color_range = {cmin, cmax};
  auto lut = rainbow(cmin, cmax);

  vtkNew<vtkRenderer> ren;
  ren->SetBackground(1, 1, 1);
  vtkNew<vtkRenderWindow> win;
  win->SetOffScreenRendering(interactive ? 0 : 1);
  win->SetSize(o.width, o.height);
  win->SetMultiSamples(0);
  win->AddRenderer(ren);

  vtkNew<vtkSphereSource> sphere_src;
  sphere_src->SetRadius(1.0);
  // Fewer facets for large scenes: software OpenGL (Xvfb) pays per triangle.
  const bool big = res.spheres > 4000;
  sphere_src->SetThetaResolution(big ? 12 : 20);
  sphere_src->SetPhiResolution(big ? 8 : 14);
  vtkNew<vtkCylinderSource> cyl;
  cyl->SetRadius(0.5);
  cyl->SetHeight(1.0);
  cyl->SetResolution(big ? 10 : 16);
  cyl->CappingOff();
  vtkNew<vtkTransform> to_x;
  to_x->RotateZ(-90.0);
  vtkNew<vtkTransformPolyDataFilter> cyl_x;
  cyl_x->SetTransform(to_x);
  cyl_x->SetInputConnection(cyl->GetOutputPort());

  const bool faint = o.view == "vectors" || o.view == "forces";
  if (o.view != "porosity") {
    vtkNew<vtkPolyData> spd;
    spd->SetPoints(s.sphere_pts);
    spd->GetPointData()->AddArray(s.sphere_r);
    spd->GetPointData()->AddArray(s.sphere_c);
    ren->AddActor(glyphActor(spd, sphere_src, "radius", false, nullptr, lut, res.color_range,
                             faint ? 0.25 : 1.0));
    if (s.seg_pts->GetNumberOfPoints() > 0) {
      vtkNew<vtkPolyData> fpd;
      fpd->SetPoints(s.seg_pts);
      fpd->GetPointData()->AddArray(s.seg_dir);
      fpd->GetPointData()->AddArray(s.seg_scale);
      fpd->GetPointData()->AddArray(s.seg_c);
      ren->AddActor(
          glyphActor(fpd, cyl_x, "scale", true, "dir", lut, res.color_range, faint ? 0.25 : 1.0));
    }
  }

  std::string bar_title = o.color_by == "height"     ? "height [um]"
                          : o.color_by == "material" ? "material"
                                                     : "velocity [m/s]";
  vtkLookupTable* bar_lut = lut;
  vtkNew<vtkLookupTable> extra_lut;

  if (o.view == "vectors" && !arrows.empty()) {
    double vmax = 0;
    for (const auto& a : arrows)
      vmax = std::max(vmax, std::sqrt(a[3] * a[3] + a[4] * a[4] + a[5] * a[5]));
    vtkNew<vtkPoints> pts;
    vtkNew<vtkDoubleArray> vel, col;
    vel->SetName("velocity");
    vel->SetNumberOfComponents(3);
    col->SetName("color");
    for (const auto& a : arrows) {
      pts->InsertNextPoint(a[0], a[1], a[2]);
      vel->InsertNextTuple3(a[3], a[4], a[5]);
      col->InsertNextValue(std::sqrt(a[3] * a[3] + a[4] * a[4] + a[5] * a[5]));
    }
    vtkNew<vtkPolyData> apd;
    apd->SetPoints(pts);
    apd->GetPointData()->AddArray(vel);
    apd->GetPointData()->AddArray(col);
    vtkNew<vtkArrowSource> arrow;
    vtkNew<vtkGlyph3DMapper> m;
    m->SetInputData(apd);
    m->SetSourceConnection(arrow->GetOutputPort());
    m->SetOrientationArray("velocity");
    m->SetOrientationModeToDirection();
    m->SetScaleArray("velocity");
    m->SetScaleModeToScaleByMagnitude();
    // The fastest arrow is a tenth of the scene's length.
    m->SetScaleFactor(vmax > 0 ? 0.1 * (s.hi[0] - s.lo[0]) / vmax : 1.0);
    m->SetScalarModeToUsePointFieldData();
    m->SelectColorArray("color");
    extra_lut->DeepCopy(rainbow(0.0, vmax > 0 ? vmax : 1e-3));
    m->SetLookupTable(extra_lut);
    m->SetScalarRange(0.0, vmax > 0 ? vmax : 1e-3);
    vtkNew<vtkActor> a;
    a->SetMapper(m);
    ren->AddActor(a);
    res.arrows = arrows.size();
    bar_lut = extra_lut;
    bar_title = "velocity [m/s]";
  }

  if (o.view == "forces") {
    vtkNew<vtkPoints> pts;
    vtkNew<vtkCellArray> lines;
    vtkNew<vtkDoubleArray> fmag, radius;
    fmag->SetName("force");
    radius->SetName("tube");
    double fmax = 0;
    std::vector<double> f(bed.contacts.size());
    for (std::size_t c = 0; c < bed.contacts.size(); ++c) {
      const auto& n = bed.contacts.normal_force[c];
      const auto& t = bed.contacts.tangential_force[c];
      f[c] = norm3({n[0] + t[0], n[1] + t[1], n[2] + t[2]});
      fmax = std::max(fmax, f[c]);
    }
    double rmean = 0;
    for (vtkIdType i = 0; i < s.sphere_r->GetNumberOfTuples(); ++i)
      rmean += s.sphere_r->GetValue(i) / static_cast<double>(s.sphere_r->GetNumberOfTuples());
    for (std::size_t c = 0; c < bed.contacts.size(); ++c) {
      const auto ia = static_cast<std::size_t>(bed.contacts.body_a[c]);
      const auto ib = static_cast<std::size_t>(bed.contacts.body_b[c]);
      if (ia >= b.size() || ib >= b.size()) continue;
      // Centre of a, through the contact point, to centre of b (minimum image).
      std::array<double, 3> pa{b.px[ia] * kUm, b.py[ia] * kUm, b.pz[ia] * kUm};
      std::array<double, 3> pc{bed.contacts.point[c][0] * kUm, bed.contacts.point[c][1] * kUm,
                               bed.contacts.point[c][2] * kUm};
      std::array<double, 3> pb{b.px[ib] * kUm, b.py[ib] * kUm, b.pz[ib] * kUm};
      for (int k = 0; k < 3; ++k)
        if (bed.periodic[static_cast<std::size_t>(k)]) {
          const double L = (bed.domain_max[static_cast<std::size_t>(k)] -
                            bed.domain_min[static_cast<std::size_t>(k)]) *
                           kUm;
          if (L > 0) {
            pc[static_cast<std::size_t>(k)] -=
                std::round((pc[static_cast<std::size_t>(k)] - pa[static_cast<std::size_t>(k)]) /
                           L) *
                L;
            pb[static_cast<std::size_t>(k)] -=
                std::round((pb[static_cast<std::size_t>(k)] - pa[static_cast<std::size_t>(k)]) /
                           L) *
                L;
          }
        }
      const vtkIdType i0 = pts->InsertNextPoint(pa.data());
      const vtkIdType i1 = pts->InsertNextPoint(pc.data());
      const vtkIdType i2 = pts->InsertNextPoint(pb.data());
      const vtkIdType ids[3] = {i0, i1, i2};
      lines->InsertNextCell(3, ids);
      const double rr = 0.04 * rmean + 0.26 * rmean * (fmax > 0 ? f[c] / fmax : 0.0);
      for (int k = 0; k < 3; ++k) {
        fmag->InsertNextValue(f[c]);
        radius->InsertNextValue(rr);
      }
      ++res.force_lines;
    }
    if (res.force_lines > 0) {
      vtkNew<vtkPolyData> lpd;
      lpd->SetPoints(pts);
      lpd->SetLines(lines);
      lpd->GetPointData()->AddArray(fmag);
      lpd->GetPointData()->SetScalars(radius);
      vtkNew<vtkTubeFilter> tube;
      tube->SetInputData(lpd);
      tube->SetVaryRadiusToVaryRadiusByAbsoluteScalar();
      tube->SetNumberOfSides(8);
      vtkNew<vtkPolyDataMapper> m;
      m->SetInputConnection(tube->GetOutputPort());
      m->SetScalarModeToUsePointFieldData();
      m->SelectColorArray("force");
      extra_lut->DeepCopy(rainbow(0.0, fmax > 0 ? fmax : 1.0));
      m->SetLookupTable(extra_lut);
      m->SetScalarRange(0.0, fmax > 0 ? fmax : 1.0);
      vtkNew<vtkActor> a;
      a->SetMapper(m);
      ren->AddActor(a);
      bar_lut = extra_lut;
      bar_title = "contact force [N]";
    }
  }

  if (o.view == "porosity") {
    if (!grids || !grids->porosity)
      throw std::runtime_error("view 'porosity' needs the analyser's grids (bed_analyser.grids)");
    const auto& g = *grids->porosity;
    const auto bb = g.evalActiveVoxelBoundingBox();
    const double w = g.voxelSize()[0];
    const double ymid = 0.5 * (slab[0] + slab[1]);
    const auto ij = g.transform().worldToIndexCellCentered(openvdb::Vec3d(0, ymid, 0));
    const int j = std::clamp(ij.y(), bb.min().y(), bb.max().y());
    const int nx = bb.max().x() - bb.min().x() + 1, nz = bb.max().z() - bb.min().z() + 1;
    vtkNew<vtkImageData> img;
    img->SetDimensions(nx, 1, nz);
    const auto o0 = g.transform().indexToWorld(openvdb::Coord(bb.min().x(), j, bb.min().z()));
    img->SetOrigin(o0[0], o0[1], o0[2]);
    img->SetSpacing(w, w, w);
    vtkNew<vtkFloatArray> por;
    por->SetName("porosity");
    por->SetNumberOfValues(static_cast<vtkIdType>(nx) * nz);
    auto acc = g.getConstAccessor();
    for (int k = 0; k < nz; ++k)
      for (int i = 0; i < nx; ++i)
        por->SetValue(static_cast<vtkIdType>(k) * nx + i,
                      acc.getValue(openvdb::Coord(bb.min().x() + i, j, bb.min().z() + k)));
    img->GetPointData()->SetScalars(por);
    vtkNew<vtkDataSetMapper> m;
    m->SetInputData(img);
    extra_lut->DeepCopy(rainbow(0.0, 1.0));
    m->SetLookupTable(extra_lut);
    m->SetScalarRange(0.0, 1.0);
    vtkNew<vtkActor> a;
    a->SetMapper(m);
    ren->AddActor(a);
    s.grow({o0[0], o0[1], o0[2]}, 0);
    s.grow({o0[0] + (nx - 1) * w, o0[1], o0[2] + (nz - 1) * w}, 0);
    for (const auto& v : grids->voids) {
      if (v.lo[1] > ymid || v.hi[1] < ymid) continue;
      vtkNew<vtkOutlineSource> box;
      box->SetBounds(v.lo[0], v.hi[0], ymid - 1, ymid + 1, v.lo[2], v.hi[2]);
      vtkNew<vtkPolyDataMapper> bm;
      bm->SetInputConnection(box->GetOutputPort());
      vtkNew<vtkActor> ba;
      ba->SetMapper(bm);
      ba->GetProperty()->SetColor(0, 0, 0);
      ba->GetProperty()->SetLineWidth(2);
      ren->AddActor(ba);
    }
    bar_lut = extra_lut;
    bar_title = "porosity [1]";
  }

  const bool three_d = o.view == "3d" || o.view == "forces" || o.view == "top";
  if (o.walls && o.view != "porosity" && o.view != "fibres") addWalls(ren, bed, s, three_d);

  // Camera: parallel projections fit the scene; the 3-D views look obliquely from the
  // front left, above.
  vtkCamera* cam = ren->GetActiveCamera();
  const std::array<double, 3> c{0.5 * (s.lo[0] + s.hi[0]), 0.5 * (s.lo[1] + s.hi[1]),
                                0.5 * (s.lo[2] + s.hi[2])};
  const std::array<double, 3> ext{s.hi[0] - s.lo[0], s.hi[1] - s.lo[1], s.hi[2] - s.lo[2]};
  const double diag = norm3(ext);
  const double aspect = static_cast<double>(o.width) / o.height;
  const double usable = 0.82;  // of the width: the scalar bar takes the right edge
  cam->SetFocalPoint(c.data());
  bool parallel = true;
  double half_h = 0;
  if (o.view == "top") {
    cam->SetPosition(c[0], c[1], c[2] + 10 * diag);
    cam->SetViewUp(0, 1, 0);
    half_h = 0.5 * std::max(ext[1], ext[0] / (aspect * usable)) * 1.08;
  } else if (o.view == "side" || o.view == "slab" || o.view == "vectors" || o.view == "porosity") {
    cam->SetPosition(c[0], c[1] - 10 * diag, c[2]);
    cam->SetViewUp(0, 0, 1);
    half_h = 0.5 * std::max(ext[2], ext[0] / (aspect * usable)) * 1.15;
  } else {
    parallel = false;
    cam->SetPosition(c[0] - 0.9 * diag, c[1] - 1.6 * diag, c[2] + 1.1 * diag);
    cam->SetViewUp(0, 0, 1);
    cam->SetViewAngle(30);
  }
  cam->SetParallelProjection(parallel);
  if (parallel) {
    cam->SetParallelScale(half_h);
    ren->ResetCameraClippingRange();
  } else {
    ren->ResetCamera(s.lo[0], s.hi[0], s.lo[1], s.hi[1], s.lo[2], s.hi[2]);
    cam->Zoom(1.25);
  }
  // Clipping range from the particles only (a 10 mm roller must not push it out).
  cam->SetClippingRange(1e-3 * diag, 40 * diag);

  // Scalar bar with units.
  vtkNew<vtkScalarBarActor> bar;
  bar->SetLookupTable(bar_lut);
  bar->SetTitle(bar_title.c_str());
  bar->SetNumberOfLabels(5);
  bar->SetLabelFormat("%-#6.3g");
  bar->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  bar->GetPositionCoordinate()->SetValue(0.88, 0.1);
  bar->SetWidth(0.1);
  bar->SetHeight(0.8);
  bar->GetTitleTextProperty()->SetColor(0, 0, 0);
  bar->GetLabelTextProperty()->SetColor(0, 0, 0);
  bar->GetTitleTextProperty()->ShadowOff();
  bar->GetLabelTextProperty()->ShadowOff();
  bar->UnconstrainedFontSizeOn();
  bar->GetTitleTextProperty()->SetFontSize(std::max(12, o.height / 45));
  bar->GetLabelTextProperty()->SetFontSize(std::max(10, o.height / 55));
  ren->AddActor2D(bar);

  // Scale bar (parallel views): a nice length near a fifth of the visible width.
  vtkNew<vtkActor2D> scale_line;
  vtkNew<vtkTextActor> scale_text;
  if (parallel) {
    const double px_per_um = o.height / (2.0 * half_h);
    res.px_per_um = px_per_um;
    res.centre_um = c;
    const double L = niceBelow(0.2 * o.width / px_per_um);
    const double x0 = 0.04 * o.width, y0 = 0.05 * o.height, len = L * px_per_um;
    vtkNew<vtkPoints> lp;
    lp->InsertNextPoint(x0, y0, 0);
    lp->InsertNextPoint(x0 + len, y0, 0);
    lp->InsertNextPoint(x0, y0 - 5, 0);
    lp->InsertNextPoint(x0, y0 + 5, 0);
    lp->InsertNextPoint(x0 + len, y0 - 5, 0);
    lp->InsertNextPoint(x0 + len, y0 + 5, 0);
    vtkNew<vtkCellArray> ll;
    for (vtkIdType k = 0; k < 6; k += 2) {
      const vtkIdType ids[2] = {k, k + 1};
      ll->InsertNextCell(2, ids);
    }
    vtkNew<vtkPolyData> lpd;
    lpd->SetPoints(lp);
    lpd->SetLines(ll);
    vtkNew<vtkPolyDataMapper2D> lm;
    lm->SetInputData(lpd);
    scale_line->SetMapper(lm);
    scale_line->GetProperty()->SetColor(0, 0, 0);
    scale_line->GetProperty()->SetLineWidth(3);
    ren->AddActor2D(scale_line);
    char buf[64];
    std::snprintf(buf, sizeof buf, "%g um", L);
    scale_text->SetInput(buf);
    scale_text->SetPosition(x0, y0 + 8);
    scale_text->GetTextProperty()->SetColor(0, 0, 0);
    scale_text->GetTextProperty()->SetFontSize(std::max(12, o.height / 45));
    ren->AddActor2D(scale_text);
    res.scale_bar_um = L;
  }
  // Perspective views: a scale bar in the scene, along x at the front edge of the bed's
  // bottom, labelled with a text that always faces the camera.
  vtkNew<vtkActor> bar3d;
  vtkNew<vtkBillboardTextActor3D> bar3d_text;
  if (!parallel) {
    const double L = niceBelow(0.25 * ext[0]);
    const double y = s.lo[1] - 0.08 * std::max(ext[0], ext[1]);
    vtkNew<vtkLineSource> line;
    line->SetPoint1(s.lo[0], y, s.lo[2]);
    line->SetPoint2(s.lo[0] + L, y, s.lo[2]);
    vtkNew<vtkTubeFilter> tube;
    tube->SetInputConnection(line->GetOutputPort());
    tube->SetRadius(0.004 * diag);
    tube->SetNumberOfSides(8);
    vtkNew<vtkPolyDataMapper> m;
    m->SetInputConnection(tube->GetOutputPort());
    bar3d->SetMapper(m);
    bar3d->GetProperty()->SetColor(0, 0, 0);
    ren->AddActor(bar3d);
    char buf[64];
    std::snprintf(buf, sizeof buf, "%g um", L);
    bar3d_text->SetInput(buf);
    bar3d_text->SetPosition(s.lo[0] + 0.5 * L, y, s.lo[2] + 0.02 * diag);
    bar3d_text->GetTextProperty()->SetColor(0, 0, 0);
    bar3d_text->GetTextProperty()->SetFontSize(std::max(12, o.height / 45));
    bar3d_text->GetTextProperty()->SetJustificationToCentered();
    ren->AddActor(bar3d_text);
    res.scale_bar_um = L;
  }
  vtkNew<vtkTextActor> title;
  if (!o.title.empty()) {
    title->SetInput(o.title.c_str());
    title->SetPosition(0.02 * o.width, 0.94 * o.height);
    title->GetTextProperty()->SetColor(0, 0, 0);
    title->GetTextProperty()->SetFontSize(std::max(12, o.height / 40));
    ren->AddActor2D(title);
  }

  win->Render();
  if (interactive) {
    vtkNew<vtkRenderWindowInteractor> iren;
    vtkNew<vtkInteractorStyleTrackballCamera> style;
    iren->SetInteractorStyle(style);
    iren->SetRenderWindow(win);
    iren->Initialize();
    // An optional time limit: a one-shot timer ends the event loop.
    vtkNew<vtkCallbackCommand> close;
    // SetDone, not TerminateApp: in VTK 9.1 the X interactor's TerminateApp closes the
    // display while its event loop still polls it (a crash in XPending).
    close->SetCallback([](vtkObject* caller, unsigned long, void*, void*) {
      static_cast<vtkRenderWindowInteractor*>(caller)->SetDone(true);
    });
    if (o.close_after_s > 0) {
      iren->AddObserver(vtkCommand::TimerEvent, close);
      iren->CreateOneShotTimer(static_cast<unsigned long>(o.close_after_s * 1000));
    }
    iren->Start();
    res.spheres = static_cast<std::size_t>(s.sphere_pts->GetNumberOfPoints());
    return res;
  }
  saveWindowPng(win, png);
  return res;
}
}  // namespace

ViewResult renderBedView(const BedProduct& bed, const ViewOptions& o, const std::string& png,
                         const vdb::BedGrids* grids) {
  return drawBedView(bed, o, png, grids, false);
}

ViewResult showBedInteractive(const BedProduct& bed, const ViewOptions& o) {
  return drawBedView(bed, o, "", nullptr, true);
}

}  // namespace powderbed::render
