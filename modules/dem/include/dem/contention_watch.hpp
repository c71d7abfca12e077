// What the process modules (dem, spread, aor) say while the engine's thread team is short
// of cores: a note on the progress line, and one warning in the log per module run.
#pragma once

#include <string>

#include "dem/engine.hpp"
#include "powderbed/module.hpp"
#include "powderbed/progress.hpp"

namespace powderbed::dem {

class ContentionWatch {
 public:
  /// After each slice of steps.
  void operator()(const Engine& eng, Progress& progress, RunContext& ctx) {
    const std::string note = contentionNote(eng.teamReport());
    progress.setNote(note);
    if (!note.empty() && !warned_) {
      ctx.warn(note + " (the result does not change; only the speed does)");
      warned_ = true;
    }
  }

 private:
  bool warned_ = false;
};

}  // namespace powderbed::dem
