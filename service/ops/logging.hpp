// Logging through spdlog: text lines, or JSON lines for log collectors. Messages are formatted
// first and escaped for JSON, so a value from the wire can never break a line.
#pragma once

#include <chrono>
#include <string>
#include <utility>

#include <spdlog/spdlog.h>

namespace lanecast::service {

// Sets the default logger's level ("info", ...) and format. Returns false for an unknown level.
bool setup_logging(const std::string& level, bool json_format);
bool logging_json();
std::string json_escape(const std::string& text);

template <typename... Args>
void log(spdlog::level::level_enum level, fmt::format_string<Args...> format, Args&&... args) {
  if (!spdlog::should_log(level)) return;
  std::string message = fmt::format(format, std::forward<Args>(args)...);
  spdlog::log(level, "{}", logging_json() ? json_escape(message) : message);
}

// At most one line per period; counts what it held back and says so in the next line.
class RateLimitedLog {
 public:
  explicit RateLimitedLog(std::chrono::nanoseconds period) : period_(period) {}
  // True when a line may be written now; `suppressed` is set to the lines held back since.
  bool allow(std::chrono::steady_clock::time_point now, std::uint64_t& suppressed) {
    if (now - last_ < period_) {
      ++suppressed_;
      return false;
    }
    last_ = now;
    suppressed = suppressed_;
    suppressed_ = 0;
    return true;
  }

 private:
  std::chrono::nanoseconds period_;
  std::chrono::steady_clock::time_point last_{};
  std::uint64_t suppressed_ = 0;
};

}  // namespace lanecast::service
