// Command-line options for lanecast's subcommands: --name value, --name=value, --flag, and
// positional arguments. Every value is checked (type and range) with an error that names the
// option.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace lanecast::cli {

struct OptionSpec {
  std::string name;  // without the dashes
  bool takes_value = true;
  std::string help;  // one line, with the default
};

class Args {
 public:
  static core::Result<Args> parse(const std::vector<std::string>& argv,
                                  const std::vector<OptionSpec>& specs);

  const std::vector<std::string>& positional() const { return positional_; }
  bool has(const std::string& name) const { return values_.count(name) > 0; }
  // Every value given for `name` (options may repeat).
  std::vector<std::string> all(const std::string& name) const;

  core::Result<std::string> string(const std::string& name, const std::string& fallback) const;
  core::Result<int> integer(const std::string& name, int fallback, int min, int max) const;
  core::Result<double> number(const std::string& name, double fallback, double min,
                              double max) const;
  // Every value of a repeatable numeric option, each checked as number() checks it; `fallback`
  // when the option is not given.
  core::Result<std::vector<double>> numbers(const std::string& name, std::vector<double> fallback,
                                            double min, double max) const;
  core::Result<std::uint64_t> seed(const std::string& name, std::uint64_t fallback) const;

 private:
  std::vector<std::string> positional_;
  std::multimap<std::string, std::string> values_;
};

// The help text of a command: usage line, description, options.
std::string format_help(const std::string& usage, const std::string& description,
                        const std::vector<OptionSpec>& specs);

}  // namespace lanecast::cli
