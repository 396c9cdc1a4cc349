#include "cli/args.hpp"

#include <charconv>
#include <cmath>

#include "core/data/number_text.hpp"

namespace lanecast::cli {

using core::Result;
using core::Status;

Result<Args> Args::parse(const std::vector<std::string>& argv,
                         const std::vector<OptionSpec>& specs) {
  Args args;
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a.size() < 3 || a.rfind("--", 0) != 0) {
      if (a.size() > 1 && a[0] == '-' && a != "-") {
        return Status::invalid_argument("unknown option '" + a + "' (options start with --)");
      }
      args.positional_.push_back(a);
      continue;
    }
    std::string name = a.substr(2);
    std::optional<std::string> value;
    if (const auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    const OptionSpec* spec = nullptr;
    for (const OptionSpec& s : specs) {
      if (s.name == name) spec = &s;
    }
    if (spec == nullptr) return Status::invalid_argument("unknown option '--" + name + "'");
    if (spec->takes_value && !value) {
      if (i + 1 >= argv.size())
        return Status::invalid_argument("option '--" + name + "' needs a value");
      if (argv[i + 1].rfind("--", 0) == 0) {  // a flag that follows is not this one's value
        return Status::invalid_argument("option '--" + name + "' needs a value, got the option '" +
                                        argv[i + 1] + "' (--" + name +
                                        "=VALUE for one that starts with --)");
      }
      value = argv[++i];
    }
    if (!spec->takes_value && value) {
      return Status::invalid_argument("option '--" + name + "' takes no value");
    }
    args.values_.emplace(name, value.value_or(""));
  }
  return args;
}

std::vector<std::string> Args::all(const std::string& name) const {
  std::vector<std::string> out;
  const auto [lo, hi] = values_.equal_range(name);
  for (auto it = lo; it != hi; ++it) out.push_back(it->second);
  return out;
}

Result<std::string> Args::string(const std::string& name, const std::string& fallback) const {
  const auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second;
}

Result<int> Args::integer(const std::string& name, int fallback, int min, int max) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  int v = 0;
  if (!core::parse_int(it->second, v) || v < min || v > max) {
    return Status::invalid_argument("--" + name + ": expected an integer in " +
                                    std::to_string(min) + ".." + std::to_string(max) + ", got '" +
                                    it->second + "'");
  }
  return v;
}

namespace {

Result<double> checked_number(const std::string& name, const std::string& text, double min,
                              double max) {
  double v = 0.0;
  if (!core::parse_double(text, v) || v < min || v > max) {
    char range[96];
    std::snprintf(range, sizeof range, "%g..%g", min, max);
    return Status::invalid_argument("--" + name + ": expected a number in " + range + ", got '" +
                                    text + "'");
  }
  return v;
}

}  // namespace

Result<double> Args::number(const std::string& name, double fallback, double min,
                            double max) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  return checked_number(name, it->second, min, max);
}

Result<std::vector<double>> Args::numbers(const std::string& name, std::vector<double> fallback,
                                          double min, double max) const {
  const std::vector<std::string> texts = all(name);
  if (texts.empty()) return fallback;
  std::vector<double> out;
  for (const std::string& text : texts) {
    Result<double> v = checked_number(name, text, min, max);
    if (!v) return v.status();
    out.push_back(*v);
  }
  return out;
}

Result<std::uint64_t> Args::seed(const std::string& name, std::uint64_t fallback) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  std::uint64_t v = 0;
  const char* end = it->second.data() + it->second.size();
  const auto r = std::from_chars(it->second.data(), end, v);
  if (r.ec != std::errc() || r.ptr != end) {
    return Status::invalid_argument("--" + name + ": expected a non-negative integer, got '" +
                                    it->second + "'");
  }
  return v;
}

std::string format_help(const std::string& usage, const std::string& description,
                        const std::vector<OptionSpec>& specs) {
  std::string out = "usage: " + usage + "\n\n" + description + "\n";
  if (!specs.empty()) out += "\noptions:\n";
  for (const OptionSpec& s : specs) {
    std::string left = "  --" + s.name + (s.takes_value ? " VALUE" : "");
    if (left.size() < 26) left.resize(26, ' ');
    out += left + " " + s.help + "\n";
  }
  return out;
}

}  // namespace lanecast::cli
