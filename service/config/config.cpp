#include "service/config/config.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <sstream>

#include "core/data/file_read.hpp"
#include "core/data/number_text.hpp"
#include "service/ops/cpus.hpp"

namespace lanecast::service {

using nlohmann::json;
using namespace option_bounds;  // the tables' bounds

namespace {

constexpr std::array<std::string_view, 7> kLogLevelNames = {"trace", "debug",    "info", "warn",
                                                            "error", "critical", "off"};

std::string number_text(double v) {
  if (v == std::floor(v) && std::fabs(v) < 1e7) return std::to_string(static_cast<long long>(v));
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

template <typename T>
struct IsDuration : std::false_type {};
template <typename Rep, typename Period>
struct IsDuration<std::chrono::duration<Rep, Period>> : std::true_type {};

// One option's value: to JSON, from JSON (type and bounds checked), and from a flag's text.
template <typename T>
json value_json(const T& v) {
  if constexpr (IsDuration<T>::value) {
    return v.count();
  } else if constexpr (std::is_same_v<T, Precision>) {
    return std::string(precision_name(v));
  } else if constexpr (std::is_same_v<T, LogLevel>) {
    return std::string(log_level_name(v));
  } else {
    return v;
  }
}

core::Status expected(const std::string& path, const std::string& what, const json& got) {
  return core::Status::invalid_argument(path + ": expected " + what + ", got " + got.dump());
}

template <typename T>
core::Status read_value(const json& j, const std::string& path, T& out) {
  if constexpr (std::is_same_v<T, bool>) {
    if (!j.is_boolean()) return expected(path, "a boolean", j);
    out = j.get<bool>();
  } else if constexpr (std::is_integral_v<T>) {
    if (!j.is_number_integer() || j.get<double>() < std::numeric_limits<T>::min() ||
        j.get<double>() > std::numeric_limits<T>::max()) {
      return expected(path, "an integer", j);
    }
    out = j.get<T>();
  } else if constexpr (std::is_floating_point_v<T> || IsDuration<T>::value) {
    if (!j.is_number()) return expected(path, "a number", j);
    out = T(j.get<double>());
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!j.is_string()) return expected(path, "a string", j);
    out = j.get<std::string>();
  } else if constexpr (std::is_same_v<T, Precision>) {
    if (!j.is_string() || !parse_precision(j.get<std::string>(), out)) {
      return expected(path, "one of fp32, bf16, int8", j);
    }
  } else if constexpr (std::is_same_v<T, LogLevel>) {
    const auto it = j.is_string() ? std::find(kLogLevelNames.begin(), kLogLevelNames.end(),
                                              j.get<std::string>())
                                  : kLogLevelNames.end();
    if (it == kLogLevelNames.end()) {
      return expected(path, "one of trace, debug, info, warn, error, critical, off", j);
    }
    out = static_cast<LogLevel>(it - kLogLevelNames.begin());
  } else {
    static_assert(std::is_same_v<T, Strings>);
    if (!j.is_array()) return expected(path, "an array of strings", j);
    Strings list;
    for (const json& e : j) {
      if (!e.is_string()) return expected(path, "an array of strings", j);
      list.push_back(e.get<std::string>());
    }
    out = std::move(list);
  }
  return core::Status::ok();
}

template <typename T>
core::Status check_bounds(const T& v, const Bounds& b, const std::string& path) {
  bool ok = true;
  if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
    ok = b.admits(static_cast<double>(v));
  } else if constexpr (IsDuration<T>::value) {
    ok = b.admits(v.count());
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (b.kind == Bounds::Kind::kCpuPositions) return parse_cpu_positions(v, path).status();
    ok = b.admits(static_cast<double>(v.size()));
  }
  if (ok) return core::Status::ok();
  return core::Status::invalid_argument(path + ": expected " + b.text());
}

// Text (from a flag or the environment) to the option's JSON value.
template <typename T>
core::Result<json> json_from_text(const std::string& path, const std::string& text) {
  const auto bad = [&](const char* what) -> core::Result<json> {
    return core::Status::invalid_argument(path + ": expected " + what + ", got '" + text + "'");
  };
  if constexpr (std::is_same_v<T, bool>) {
    if (text == "true" || text == "1") return json(true);
    if (text == "false" || text == "0") return json(false);
    return bad("true or false");
  } else if constexpr (std::is_integral_v<T>) {
    int v = 0;
    if (!core::parse_int(text, v)) return bad("an integer");
    return json(v);
  } else if constexpr (std::is_floating_point_v<T> || IsDuration<T>::value) {
    double v = 0;
    if (!core::parse_double(text, v)) return bad("a number");
    return json(v);
  } else if constexpr (std::is_same_v<T, Strings>) {
    json list = json::array();
    std::stringstream stream(text);
    std::string item;
    while (std::getline(stream, item, ',')) {
      if (!item.empty()) list.push_back(item);
    }
    return list;
  } else {
    return json(text);
  }
}

struct Option {
  OptionInfo info;
  std::string section;
  std::string key;
  std::function<json(const ServiceConfig&)> get;
  std::function<core::Status(const json&, ServiceConfig&)> set;  // type and bounds checked
  std::function<core::Result<json>(const std::string&)> from_text;
};

template <typename Section, typename T>
Option make_option(const char* section, const char* key, Section ServiceConfig::*of_config,
                   T Section::*member, Bounds bounds, const char* doc) {
  Option o;
  o.section = section;
  o.key = key;
  const std::string path = o.section + "." + o.key;
  const ServiceConfig defaults;
  o.info = {path, doc, bounds, value_json((defaults.*of_config).*member)};
  o.get = [of_config, member](const ServiceConfig& c) {
    return value_json((c.*of_config).*member);
  };
  o.set = [of_config, member, bounds, path](const json& j, ServiceConfig& c) {
    T value{};
    LANECAST_RETURN_IF_ERROR(read_value(j, path, value));
    LANECAST_RETURN_IF_ERROR(check_bounds(value, bounds, path));
    (c.*of_config).*member = std::move(value);
    return core::Status::ok();
  };
  o.from_text = [path](const std::string& text) { return json_from_text<T>(path, text); };
  return o;
}

const std::vector<Option>& all_options() {
  static const std::vector<Option> options = [] {
    std::vector<Option> all;
#define LANECAST_OPTION_ROW(key, type, default_value, bounds, doc) \
  all.push_back(make_option(section_name, #key, of_config, &Section::key, bounds, doc));
#define LANECAST_SECTION_ROWS(section, Struct, OPTIONS) \
  {                                                     \
    using Section = ServiceConfig::Struct;              \
    const char* section_name = #section;                \
    auto of_config = &ServiceConfig::section;           \
    OPTIONS(LANECAST_OPTION_ROW)                        \
  }
    LANECAST_CONFIG_SECTIONS(LANECAST_SECTION_ROWS)
#undef LANECAST_SECTION_ROWS
#undef LANECAST_OPTION_ROW
    return all;
  }();
  return options;
}

const Option* find_option(const std::string& section, const std::string& key) {
  for (const Option& o : all_options()) {
    if (o.section == section && o.key == key) return &o;
  }
  return nullptr;
}

bool known_section(const std::string& section) {
  return std::any_of(all_options().begin(), all_options().end(),
                     [&](const Option& o) { return o.section == section; });
}

// Unknown sections or keys are errors (a typo must not silently keep a default).
core::Status check_known_keys(const json& j) {
  if (!j.is_object()) return core::Status::invalid_argument("config: expected a JSON object");
  for (const auto& [section, values] : j.items()) {
    if (!known_section(section)) {
      return core::Status::invalid_argument("config: unknown section '" + section + "'");
    }
    if (!values.is_object()) {
      return core::Status::invalid_argument(section + ": expected an object");
    }
    for (const auto& [key, value] : values.items()) {
      if (find_option(section, key) == nullptr) {
        return core::Status::invalid_argument("config: unknown option '" + section + "." + key +
                                              "'");
      }
    }
  }
  return core::Status::ok();
}

// What no single option's bounds can say.
core::Status check_relations(const ServiceConfig& c) {
  if (c.session.shard_index >= c.session.shard_count) {
    return core::Status::invalid_argument("session.shard_index: expected 0..shard_count-1");
  }
  return core::Status::ok();
}

}  // namespace

std::string Bounds::text() const {
  const std::string range = number_text(lo) + ".." + number_text(hi);
  switch (kind) {
    case Kind::kAny:
    case Kind::kCpuPositions:
      return "a valid value";
    case Kind::kLength:
      return range + " characters";
    case Kind::kRange:
      break;
  }
  if (or_zero) return "0, or " + range;
  if (lo_open) return range + " (exclusive of " + number_text(lo) + ")";
  return range;
}

bool Bounds::admits(double v) const {
  if (kind != Kind::kRange && kind != Kind::kLength) return true;
  if (or_zero && v == 0.0) return true;
  return (lo_open ? v > lo : v >= lo) && v <= hi;
}

std::string_view log_level_name(LogLevel level) {
  return kLogLevelNames[static_cast<std::size_t>(level)];
}

SessionOptions ServiceConfig::session_options() const {
  SessionOptions o;
  o.frame_period_s = Seconds(session.frame_period_ms).count();
  o.max_window_frames = session.max_window_frames;
  o.staleness_s = Seconds(session.staleness_ms).count();
  o.alignment_wait_s = Seconds(session.alignment_wait_ms).count();
  o.newcomer_wait_s = Seconds(session.newcomer_wait_ms).count();
  o.vehicle_timeout_s = Seconds(session.vehicle_timeout_ms).count();
  o.max_vehicles = static_cast<std::size_t>(session.max_vehicles);
  o.new_vehicles_per_s = session.new_vehicles_per_s;
  o.new_vehicle_burst = session.new_vehicle_burst;
  o.predict_every = session.predict_every;
  o.shard_count = session.shard_count;
  o.shard_index = session.shard_index;
  o.limits = validation_limits();
  return o;
}

ValidationLimits ServiceConfig::validation_limits() const {
  return {validation.max_abs_position_m, validation.max_speed_mps, validation.max_acceleration_mps2,
          validation.max_length_m,       validation.max_width_m,   validation.max_lane_id};
}

SensorView ServiceConfig::sensor_view_options() const {
  SensorView v;
  v.enabled = sensor_view.enabled;
  v.range_m = sensor_view.range_m;
  v.field_of_view_deg = sensor_view.field_of_view_deg;
  v.presets = sensor_view.presets;
  v.sensing = sensor_view.sensing;
  return v;
}

const std::vector<OptionInfo>& config_options() {
  static const std::vector<OptionInfo> infos = [] {
    std::vector<OptionInfo> all;
    for (const Option& o : all_options()) all.push_back(o.info);
    return all;
  }();
  return infos;
}

json config_to_json(const ServiceConfig& c) {
  json j = json::object();
  for (const Option& o : all_options()) j[o.section][o.key] = o.get(c);
  return j;
}

core::Result<ServiceConfig> config_from_json(const json& j) {
  LANECAST_RETURN_IF_ERROR(check_known_keys(j));
  ServiceConfig c;
  for (const Option& o : all_options()) {
    const auto section = j.find(o.section);
    if (section == j.end()) continue;
    const auto value = section->find(o.key);
    if (value != section->end()) LANECAST_RETURN_IF_ERROR(o.set(*value, c));
  }
  LANECAST_RETURN_IF_ERROR(check_relations(c));
  return c;
}

namespace {

std::string env_name(const std::string& path) {
  std::string name = "LANECAST_";
  for (char c : path) {
    name += c == '.' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  return name;
}

// Short forms of the flags used most.
const std::map<std::string, std::string>& flag_aliases() {
  static const std::map<std::string, std::string> aliases = {
      {"model", "service.model"},  {"instance", "service.instance"}, {"workers", "service.workers"},
      {"domain", "dds.domain_id"}, {"partition", "dds.partitions"},  {"http-port", "http.port"},
      {"log-level", "log.level"},
  };
  return aliases;
}

core::Status set_option(json& merged, const std::string& path, const std::string& text,
                        const std::string& source, bool append) {
  const auto dot = path.find('.');
  const Option* option =
      dot == std::string::npos ? nullptr : find_option(path.substr(0, dot), path.substr(dot + 1));
  if (option == nullptr) {
    return core::Status::invalid_argument(source + ": unknown option '" + path + "'");
  }
  core::Result<json> value = option->from_text(text);
  if (!value) return value.status().with_context(source);
  json& slot = merged[option->section][option->key];
  if (append && slot.is_array()) {
    for (const json& v : value.value()) slot.push_back(v);
  } else {
    slot = value.value();
  }
  return core::Status::ok();
}

// The options' LANECAST_* variables. One named like an option of a known section but matching
// none (a misspelling, or an option that no longer exists) is refused as an unknown key is;
// other LANECAST_* variables belong to other tools and are left alone.
core::Status apply_environment(const std::vector<std::string>& environment, json& merged) {
  std::map<std::string, std::string> options;  // variable name -> option path
  for (const Option& o : all_options()) options[env_name(o.info.path)] = o.info.path;
  for (const std::string& entry : environment) {
    const std::string name = entry.substr(0, entry.find('='));
    if (entry.find('=') == std::string::npos) continue;
    const auto it = options.find(name);
    if (it == options.end()) {
      for (const Option& o : all_options()) {
        if (name.rfind(env_name(o.section) + "_", 0) == 0) {
          return core::Status::invalid_argument("environment variable " + name +
                                                ": no such option (the " + o.section +
                                                " section's are listed by --help)");
        }
      }
      continue;
    }
    LANECAST_RETURN_IF_ERROR(
        set_option(merged, it->second, entry.substr(name.size() + 1), name, false));
  }
  return core::Status::ok();
}

}  // namespace

core::Result<json> parse_config_text(std::string_view text, const std::string& name) {
  // A merge of a deep tree recurses: refuse one before parsing it.
  if (core::Status s = core::check_json_depth(text); !s) return s.with_context(name);
  json parsed = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (parsed.is_discarded()) return core::Status::parse_error(name + ": not valid JSON");
  if (core::Status s = check_known_keys(parsed); !s) return s.with_context(name);
  return parsed;
}

core::Result<ConfigRequest> load_config(const std::vector<std::string>& args,
                                        const std::vector<std::string>& environment) {
  ConfigRequest request;
  json merged = config_to_json(ServiceConfig{});
  // The file first (wherever --config appears), then the environment, then the other flags.
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string file;
    if (args[i] == "--config" && i + 1 < args.size()) file = args[i + 1];
    if (args[i].rfind("--config=", 0) == 0) file = args[i].substr(9);
    if (args[i] == "--config" && i + 1 >= args.size()) {
      return core::Status::invalid_argument("--config: expected a file name");
    }
    if (file.empty()) continue;
    const core::Result<std::string> text = core::read_regular_file(file, core::kConfigFileLimit);
    if (!text) return text.status().with_context("the config file");
    const core::Result<json> parsed = parse_config_text(*text, file);
    if (!parsed) return parsed.status();
    merged.merge_patch(*parsed);
  }
  LANECAST_RETURN_IF_ERROR(apply_environment(environment, merged));
  std::map<std::string, bool> appended;  // list flags given several times accumulate
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--config") {
      ++i;
      continue;
    }
    if (arg.rfind("--config=", 0) == 0) continue;
    if (arg == "--print-config") {
      request.print_config = true;
      continue;
    }
    if (arg == "--help" || arg == "-h") {
      request.help = true;
      continue;
    }
    if (arg.rfind("--", 0) != 0) {
      return core::Status::invalid_argument("unexpected argument '" + arg + "' (see --help)");
    }
    std::string name = arg.substr(2);
    std::string value;
    if (const auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    } else if (i + 1 < args.size() && args[i + 1].rfind("--", 0) != 0) {
      value = args[++i];
    } else {  // a flag that follows is not taken for this one's value (--name=--x still is)
      return core::Status::invalid_argument(
          "--" + name + ": expected a value" +
          (i + 1 < args.size() ? ", got the option '" + args[i + 1] + "'" : std::string()));
    }
    if (const auto alias = flag_aliases().find(name); alias != flag_aliases().end()) {
      name = alias->second;
    }
    // The first time a list flag is given it replaces the file's or environment's list; later
    // ones append.
    LANECAST_RETURN_IF_ERROR(set_option(merged, name, value, "--" + name, appended[name]));
    appended[name] = true;
  }
  core::Result<ServiceConfig> config = config_from_json(merged);
  if (!config) return config.status();
  request.config = std::move(config.value());
  return request;
}

std::string config_help() {
  std::ostringstream out;
  out << "usage: lanecastd [--model PATH] [--config FILE] [--section.key=VALUE ...] "
         "[--print-config]\n"
         "\nOptions (JSON key / flag --key=VALUE / environment variable, default):\n";
  for (const OptionInfo& o : config_options()) {
    out << "  " << o.path << " / " << env_name(o.path) << " (default " << o.default_value.dump();
    if (o.bounds.kind == Bounds::Kind::kRange) out << "; " << o.bounds.text();
    out << ")\n";
    std::istringstream words(o.doc);
    std::string line, word;
    while (words >> word) {  // wrapped at 96 columns
      if (!line.empty() && line.size() + word.size() > 89) {
        out << "      " << line << "\n";
        line.clear();
      }
      line += (line.empty() ? "" : " ") + word;
    }
    out << "      " << line << "\n";
  }
  out << "\nShort flags: --model, --instance, --workers, --domain, --partition (repeatable),\n"
         "--http-port, --log-level. Precedence: flags > environment > --config file > defaults.\n";
  return out.str();
}

}  // namespace lanecast::service
