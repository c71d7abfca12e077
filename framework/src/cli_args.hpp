// The command line of a `powderbed` command: its options and one positional argument.
#pragma once

#include <boost/program_options.hpp>
#include <string>
#include <vector>

namespace powderbed::cli_detail {

/// Parses `args` against `opts` plus one positional value (`name`, into `value`);
/// throws boost::program_options::error on a bad command line.
inline boost::program_options::variables_map parseArgs(
    const std::vector<std::string>& args, const boost::program_options::options_description& opts,
    const char* name, std::string& value) {
  namespace po = boost::program_options;
  po::options_description hidden;
  hidden.add_options()(name, po::value(&value));
  po::options_description all;
  all.add(opts).add(hidden);
  po::positional_options_description pos;
  pos.add(name, 1);
  po::variables_map vm;
  po::store(po::command_line_parser(args).options(all).positional(pos).run(), vm);
  po::notify(vm);
  return vm;
}

}  // namespace powderbed::cli_detail
