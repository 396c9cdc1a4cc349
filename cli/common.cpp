#include "cli/common.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "core/data/number_text.hpp"

namespace lanecast::cli {

std::string decimals(double v, int digits) {
  return std::isfinite(v) ? core::format_text("%.*f", digits, v) : "-";
}

core::Status check_output_file(const Args& args, const std::string& option) {
  const std::string path = *args.string(option, "");
  if (path.empty()) return core::Status::ok();
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return core::Status::invalid_argument("--" + option + " " + path +
                                          ": is a folder, expected a file to write");
  }
  // The probe is the temporary file core::write_file writes first, removed at once.
  const std::string probe = path + ".tmp";
  std::FILE* f = std::fopen(probe.c_str(), "wb");
  if (f == nullptr) {
    return core::Status::invalid_argument("--" + option + " " + path +
                                          ": cannot be written: " + std::strerror(errno));
  }
  std::fclose(f);
  std::filesystem::remove(probe, ec);
  return core::Status::ok();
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
