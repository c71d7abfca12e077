// The report's interactive 3-D view: the bed as shaded point sprites in WebGL (rotate
// with the mouse, zoom with the wheel, colour by speed or kind), written by the render
// node as a small binary file and embedded in report.html, which it needs no network or
// library for.
#pragma once

#include <cstddef>
#include <string>

#include "powderbed/products.hpp"

namespace powderbed::render {

/// Writes the bed's spheres for the view: x, y, z, r (micrometres), speed (m/s) and kind
/// (0 sphere, 1 clump member, 2 fibre), 6 little-endian float32 each; a fibre is a chain
/// of spheres of its radius, one radius apart. At most `max_spheres` (the rest are left
/// out, every k-th kept). Returns how many were written.
std::size_t writeWebViewPoints(const BedProduct& bed, const std::string& path,
                               std::size_t max_spheres = 400000);

/// The HTML of the view (a canvas, a colour choice and the script) for the file's bytes.
std::string webViewHtml(const std::string& points_bytes, const std::string& caption);

}  // namespace powderbed::render
