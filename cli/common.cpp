#include "cli/common.hpp"

#include <cmath>

#include "core/data/number_text.hpp"

namespace lanecast::cli {

std::string decimals(double v, int digits) {
  return std::isfinite(v) ? core::format_text("%.*f", digits, v) : "-";
}

core::Status check_output_file(const Args& args, const std::string& option) {
  const std::string path = *args.string(option, "");
  if (path.empty()) return core::Status::ok();
  return core::check_writable(path).with_context("--" + option);
}

core::Result<std::vector<int>> recording_ids(const Args& args) {
  std::vector<int> ids;
  for (const std::string& v : args.all("recording")) {
    int id = 0;
    if (!core::parse_int(v, id) || id < 1 || id > 9999) {
      return core::Status::invalid_argument("--recording: expected a recording id 1..9999, got '" +
                                            v + "'");
    }
    ids.push_back(id);
  }
  return ids;
}

}  // namespace lanecast::cli
