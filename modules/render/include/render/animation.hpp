// An animation of the spreading from saved bed snapshots: one rendered frame per bed
// file, joined into an MP4 by ffmpeg when it is installed.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "render/bed_view.hpp"

namespace powderbed::render {

struct Animation {
  std::vector<std::string> frames;  // PNG files, in order
  std::string movie;                // the MP4, or empty when ffmpeg is not installed
  std::string note;                 // why there is no movie
};

/// The bed files (bed_*.h5) in `dir`, sorted by name.
std::vector<std::filesystem::path> snapshotFiles(const std::filesystem::path& dir);

/// Renders every bed file with `view` into <out_dir>/frame_NNNN.png (the colour scale fixed
/// over all frames when color_max is 0: the fastest body of any frame) and, if ffmpeg is
/// on PATH, encodes <out_dir>/<name>.mp4 at `fps`. Throws naming the file that fails.
/// `on_frame(k)` is called after frame k; when it returns false the frames so far are kept
/// and no movie is made (an interrupted run).
Animation animateBeds(const std::vector<std::filesystem::path>& beds, ViewOptions view,
                      const std::filesystem::path& out_dir, const std::string& name, int fps,
                      const std::function<bool(std::size_t)>& on_frame = {});

}  // namespace powderbed::render
