// libFuzzer target: lanecastd's configuration. The input is read twice: as a JSON config file
// (parse_config_text, merged over the defaults, config_from_json) and as command-line flags, one
// per line (load_config; --config is skipped, as it would read a file). Either ends in a config or
// a Status, never a crash; a config that loads must print and load again to the same config.
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "service/config/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace service = lanecast::service;
  const std::string text(reinterpret_cast<const char*>(data), size);

  // As a config file is read: checked (depth, known keys), merged over the defaults, loaded.
  const lanecast::core::Result<nlohmann::json> parsed = service::parse_config_text(text, "input");
  if (parsed) {
    nlohmann::json merged = service::config_to_json(service::ServiceConfig{});
    merged.merge_patch(*parsed);
    lanecast::core::Result<service::ServiceConfig> config = service::config_from_json(merged);
    if (config) {
      const nlohmann::json printed = service::config_to_json(config.value());
      lanecast::core::Result<service::ServiceConfig> again = service::config_from_json(printed);
      if (!again || service::config_to_json(again.value()) != printed) std::abort();
    }
  }

  std::vector<std::string> args;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    if (line.find("--config") != std::string::npos) continue;
    args.push_back(line);
  }
  const std::vector<std::string> environment = {"LANECAST_LOG_LEVEL=warn"};
  (void)service::load_config(args, environment);
  return 0;
}
