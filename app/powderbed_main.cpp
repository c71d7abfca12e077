// The powderbed command line: every built-in module plus the framework's CLI.
#include <iostream>

#include "powderbed/builtin_modules.hpp"
#include "powderbed/cli.hpp"

int main(int argc, char** argv) {
  powderbed::ModuleRegistry registry;
  powderbed::initialize(registry);
  return powderbed::runCli(argc, argv, registry, std::cout, std::cerr);
}
