// The Fast DDS examples' command line: "--name value" pairs, numbers checked against a range.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>

namespace lanecast_examples {

// True when `text` is a whole number in [min, max], stored in `out`.
inline bool parse_number(const char* text, double min, double max, double& out) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !(v >= min && v <= max)) return false;
  out = v;
  return true;
}

// Hands each "--name value" pair to `take`; false, after saying on stderr what was expected, when
// a value is missing, `take` refuses a pair, or --help asks for the options.
inline bool for_each_option(int argc, char** argv, const char* expected,
                            const std::function<bool(const std::string&, const char*)>& take) {
  for (int i = 1; i < argc; ++i) {
    const std::string name = argv[i];
    if (name == "--help") {
      std::fprintf(stderr, "options: %s\n", expected);
      return false;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "%s: expected a value\n", name.c_str());
      return false;
    }
    const char* value = argv[++i];
    if (!take(name, value)) {
      std::fprintf(stderr, "%s %s: expected %s\n", name.c_str(), value, expected);
      return false;
    }
  }
  return true;
}

}  // namespace lanecast_examples
