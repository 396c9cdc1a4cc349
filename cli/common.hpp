// Helpers shared by the subcommands: error reporting and data loading.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "cli/args.hpp"
#include "core/data/highd_io.hpp"
#include "core/status.hpp"

namespace lanecast::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;
inline constexpr int kExitUsage = 2;

inline int fail(const std::string& command, const core::Status& status, int code = kExitFailed) {
  std::fprintf(stderr, "lanecast %s: %s\n", command.c_str(), status.message().c_str());
  return code;
}

// `v` with `digits` decimals, or "-" when it is not a number (a figure that could not be made).
std::string decimals(double v, int digits);

// Whether the file option `--option` names (when given) can be written, checked before the work
// whose result it is to hold: a typo in a folder fails at once, not after an hour of training.
core::Status check_output_file(const Args& args, const std::string& option);

// Parses `--recording N` options (repeatable) into ids.
core::Result<std::vector<int>> recording_ids(const Args& args);

}  // namespace lanecast::cli
