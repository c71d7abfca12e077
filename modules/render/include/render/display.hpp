// Headless rendering: Debian's VTK renders only through X and aborts without a display,
// so when DISPLAY is unset the renderer starts its own Xvfb (stopped at exit).
#pragma once

#include <mutex>
#include <string>

namespace powderbed::render {

/// Returns the display to render on; starts Xvfb on a free display number and sets
/// DISPLAY when none is set. Throws std::runtime_error with one sentence if Xvfb is
/// missing or does not start. Thread-safe; starts at most one Xvfb per process.
std::string ensureDisplay();

/// The full path of an executable found on PATH, or "" (Xvfb, ffmpeg).
std::string findOnPath(const std::string& exe);

/// VTK's X/OpenGL rendering is not thread-safe (two Mesa contexts rendering at once crash,
/// as sweep cases run in parallel would): every render takes this process-wide lock.
std::unique_lock<std::recursive_mutex> lockRendering();

}  // namespace powderbed::render
