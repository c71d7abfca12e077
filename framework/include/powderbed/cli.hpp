// The `powderbed` command line. The framework provides it; the application passes the
// registry its initialize() filled, so the framework names no module.
#pragma once

#include <iosfwd>

#include "powderbed/module.hpp"

namespace powderbed {

/// Exit codes of the command line.
enum ExitCode : int { kExitOk = 0, kExitRunFailed = 1, kExitBadInput = 2 };

/// Runs `powderbed <command> ...`; returns the exit code. Output goes to `out`,
/// diagnostics and logs to `err`.
int runCli(int argc, const char* const* argv, const ModuleRegistry& registry, std::ostream& out,
           std::ostream& err);

/// The version string ("0.1.0").
const char* versionString();
/// The git commit the build was made from ("unknown" outside a git checkout).
const char* commitString();

}  // namespace powderbed
