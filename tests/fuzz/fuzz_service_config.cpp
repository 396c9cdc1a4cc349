// libFuzzer target: lanecastd's configuration. The input is read twice: as a JSON config file
// (config_from_json) and as command-line flags, one per line (load_config; --config is skipped,
// as it would read a file). Either ends in a config or a Status, never a crash; a config that
// loads must print and load again to the same config.
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "service/config/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace service = lanecast::service;
  const std::string text(reinterpret_cast<const char*>(data), size);

  const nlohmann::json parsed = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!parsed.is_discarded()) {
    lanecast::core::Result<service::ServiceConfig> config = service::config_from_json(parsed);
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
