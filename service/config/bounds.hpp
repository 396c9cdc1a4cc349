// What an option's value may be, as its line in the option tables (config.hpp) says it.
#pragma once

#include <string>

namespace lanecast::service {

struct Bounds {
  enum class Kind { kAny, kRange, kLength, kCpuPositions };
  Kind kind = Kind::kAny;
  double lo = 0.0;
  double hi = 0.0;
  bool or_zero = false;  // 0 is accepted beside lo..hi
  bool lo_open = false;  // lo itself is not
  // What the value must be, for error messages and --help: "1..4096", "0, or 0.1..100".
  std::string text() const;
  bool admits(double value) const;
};

namespace option_bounds {
inline Bounds anything() { return {}; }
inline Bounds between(double lo, double hi) { return {Bounds::Kind::kRange, lo, hi}; }
inline Bounds zero_or(double lo, double hi) { return {Bounds::Kind::kRange, lo, hi, true}; }
inline Bounds above(double lo, double hi) { return {Bounds::Kind::kRange, lo, hi, false, true}; }
inline Bounds length(double lo, double hi) { return {Bounds::Kind::kLength, lo, hi}; }
inline Bounds cpu_positions() { return {Bounds::Kind::kCpuPositions}; }
}  // namespace option_bounds

}  // namespace lanecast::service
