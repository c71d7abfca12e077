// What the process modules (dem, spread, aor) say while the engine's thread team is short
// of cores: a note on the progress line, and one warning in the log per module run; and
// one line of information when it runs on one thread by choice.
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
    const std::string one = oneThreadNote(eng.teamReport());
    if (!one.empty() && !told_one_) {
      ctx.info(one + " (the result does not change; only the speed does)");
      told_one_ = true;
    }
  }

 private:
  bool warned_ = false, told_one_ = false;
};

}  // namespace powderbed::dem
