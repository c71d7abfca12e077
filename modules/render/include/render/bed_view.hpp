// Off-screen views of a bed with VTK, as the spec's Figures 7, 10, 12 and 14 show it.
// Everything is drawn in micrometres with glyphs (one mapper for all spheres, one for all
// fibre segments), so 10,000 particles render in about a second.
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <vector>

#include "powderbed/products.hpp"  // declares vdb::BedGrids

namespace powderbed::render {

/// The views: "3d" (oblique), "top" (x-y), "side" (x-z, the whole width), "slab" (x-z of
/// the y-slab), "fibres" (3-D, fibres only), "vectors" (velocity arrows in the slab),
/// "forces" (contact force network, 3-D), "porosity" (the analyser's porosity in the x-z
/// plane through the slab's middle, with its voids).
std::vector<std::string> viewNames();

struct ViewOptions {
  std::string view = "3d";
  int width = 1600, height = 1000;
  bool slab_auto = true;
  std::array<double, 2> slab_y{};     // m
  std::string color_by = "velocity";  // velocity | height | material
  double color_max = 0.0;             // 0: the largest value in the scene
  bool walls = true;                  // draw the roller / blade / plates
  std::string title;
  double close_after_s = 0.0;  // interactive window: close after this long (0: never)
};

/// What one rendered view shows, for a caller that checks it.
struct ViewResult {
  std::string file;
  std::size_t spheres = 0, fibre_segments = 0, arrows = 0, force_lines = 0;
  std::size_t removed = 0;  // particles that left the domain: in the bed, not drawn
  std::array<double, 2> color_range{};
  double scale_bar_um = 0.0;          // the scale bar's length (in the scene for perspective views)
  double px_per_um = 0.0;             // parallel views: image pixels per micrometre
  std::array<double, 3> centre_um{};  // parallel views: the world point at the image centre
};

/// "; 645 particles out of the domain, not drawn" where the bed holds any, else "": so
/// that powder taken out (over the substrate's edge, say) is not simply missing.
std::string removedNote(const ViewResult& r);

/// The view has nothing to draw (a fibres view of a bed without fibres, a slab with no
/// body in it): the render module skips such a view instead of failing the run.
class NothingToDrawError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Renders `bed` into a PNG at `png`. `grids` (optional) carries the porosity grid and the
/// voids for the "porosity" view. Starts Xvfb if there is no display. Throws
/// NothingToDrawError for an empty view, std::runtime_error naming the view or the file
/// for the rest.
ViewResult renderBedView(const BedProduct& bed, const ViewOptions& options, const std::string& png,
                         const vdb::BedGrids* grids = nullptr);
/// The same view in an interactive window (needs a display); returns when it is closed
/// (or after options.close_after_s).
ViewResult showBedInteractive(const BedProduct& bed, const ViewOptions& options);

}  // namespace powderbed::render
