// `powderbed status RUN_DIR` (run_status.cpp), dispatched by cli.cpp.
#pragma once

#include <ostream>
#include <string>
#include <vector>

namespace powderbed {

/// Prints where the run or sweep in the folder args[0] stands; exit code as runCli's.
int cmdStatus(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace powderbed
