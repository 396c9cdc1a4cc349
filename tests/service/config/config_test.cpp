#include "service/config/config.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

namespace lanecast::service {
namespace {

// A config file in the temporary directory, removed when the test is done with it.
class TempFile {
 public:
  TempFile(const std::string& name, const std::string& text)
      : path_((std::filesystem::temp_directory_path() /
               ("lanecast-config-" + std::to_string(getpid()) + "-" + name))
                  .string()) {
    std::ofstream(path_) << text;
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  ~TempFile() {
    std::error_code ignored;
    std::filesystem::remove(path_, ignored);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

TEST(Config, DefaultsRoundTripThroughJson) {
  const core::Result<ServiceConfig> c = config_from_json(config_to_json(ServiceConfig{}));
  ASSERT_TRUE(c.is_ok()) << c.status().message();
  EXPECT_EQ(config_to_json(c.value()), config_to_json(ServiceConfig{}));
}

TEST(Config, EveryOptionIsDocumentedOnceAndItsJsonKeyIsItsPath) {
  const nlohmann::json j = config_to_json(ServiceConfig{});
  std::set<std::string> paths;
  for (const OptionInfo& o : config_options()) {
    EXPECT_TRUE(paths.insert(o.path).second) << o.path;
    EXPECT_FALSE(o.doc.empty()) << o.path;
    const std::string section = o.path.substr(0, o.path.find('.'));
    EXPECT_EQ(j[section][o.path.substr(section.size() + 1)], o.default_value) << o.path;
  }
  std::size_t in_json = 0;
  for (const auto& [section, values] : j.items()) in_json += values.size();
  EXPECT_EQ(in_json, config_options().size());
}

// Every bounded option: its default within, a value past either end refused by a message naming
// the option and what it expected, on the command line as in a file.
TEST(Config, EveryBoundedOptionRefusesValuesPastItsBoundsNamingItself) {
  for (const OptionInfo& o : config_options()) {
    if (o.bounds.kind != Bounds::Kind::kRange) continue;
    EXPECT_TRUE(o.bounds.admits(o.default_value.get<double>())) << o.path;
    const double span = o.bounds.hi - o.bounds.lo;
    for (const double bad :
         {o.bounds.hi + std::max(1.0, span), o.bounds.lo - std::max(1.0, span)}) {
      if (o.bounds.or_zero && bad == 0.0) continue;
      std::ostringstream text;
      text << std::setprecision(17)
           << (o.default_value.is_number_integer() ? std::round(bad) : bad);
      const core::Result<ConfigRequest> r = load_config({"--" + o.path + "=" + text.str()}, {});
      ASSERT_FALSE(r.is_ok()) << o.path << " = " << text.str();
      EXPECT_NE(r.status().message().find(o.path + ": expected"), std::string::npos)
          << r.status().message();
    }
  }
}

// The components' option structs keep defaults for their own tests; they must be lanecastd's.
TEST(Config, TheComponentsDefaultsAreTheConfigs) {
  const ServiceConfig config;
  const SessionOptions from_config = config.session_options();
  const SessionOptions session;
  EXPECT_EQ(session.frame_period_s, from_config.frame_period_s);
  EXPECT_EQ(session.max_window_frames, from_config.max_window_frames);
  EXPECT_EQ(session.staleness_s, from_config.staleness_s);
  EXPECT_EQ(session.alignment_wait_s, from_config.alignment_wait_s);
  EXPECT_EQ(session.newcomer_wait_s, from_config.newcomer_wait_s);
  EXPECT_EQ(session.vehicle_timeout_s, from_config.vehicle_timeout_s);
  EXPECT_EQ(session.max_vehicles, from_config.max_vehicles);
  EXPECT_EQ(session.new_vehicles_per_s, from_config.new_vehicles_per_s);
  EXPECT_EQ(session.new_vehicle_burst, from_config.new_vehicle_burst);
  EXPECT_EQ(session.predict_every, from_config.predict_every);
  EXPECT_EQ(session.shard_count, from_config.shard_count);
  EXPECT_EQ(session.shard_index, from_config.shard_index);
  const ValidationLimits limits = config.validation_limits();
  EXPECT_EQ(session.limits.max_abs_position_m, limits.max_abs_position_m);
  EXPECT_EQ(session.limits.max_speed_mps, limits.max_speed_mps);
  EXPECT_EQ(session.limits.max_acceleration_mps2, limits.max_acceleration_mps2);
  EXPECT_EQ(session.limits.max_length_m, limits.max_length_m);
  EXPECT_EQ(session.limits.max_width_m, limits.max_width_m);
  EXPECT_EQ(session.limits.max_lane_id, limits.max_lane_id);
  const SensorView view = config.sensor_view_options();
  EXPECT_EQ(SensorView{}.enabled, view.enabled);
  EXPECT_EQ(SensorView{}.range_m, view.range_m);
  EXPECT_EQ(SensorView{}.field_of_view_deg, view.field_of_view_deg);
  EXPECT_EQ(SensorView{}.presets, view.presets);
  EXPECT_EQ(SensorView{}.sensing, view.sensing);
  const WorkerOptions workers;
  EXPECT_EQ(workers.max_batch, static_cast<std::size_t>(config.service.max_batch));
  EXPECT_EQ(workers.max_delay, config.service.max_delay_ms);
  EXPECT_EQ(workers.precision, config.service.precision);
  EXPECT_EQ(workers.supersede, config.service.supersede);
  EXPECT_EQ(workers.supersede_backlog, config.service.supersede_backlog_ms);
}

TEST(Config, FlagsBeatTheEnvironmentWhichBeatsTheFile) {
  const TempFile file(
      "precedence.json",
      R"({"service": {"model": "from-file.json", "workers": 3}, "dds": {"domain_id": 4}})");
  const core::Result<ConfigRequest> r =
      load_config({"--config", file.path(), "--workers", "2", "--partition", "a", "--partition=b"},
                  {"LANECAST_SERVICE_WORKERS=5", "LANECAST_DDS_DOMAIN_ID=9", "PATH=/bin"});
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  const ServiceConfig& c = r.value().config;
  EXPECT_EQ(c.service.model, "from-file.json");                       // file
  EXPECT_EQ(c.dds.domain_id, 9);                                      // environment over file
  EXPECT_EQ(c.service.workers, 2);                                    // flag over environment
  EXPECT_EQ(c.dds.partitions, (std::vector<std::string>{"a", "b"}));  // repeated flag appends
}

TEST(Config, BadInputNamesTheOptionAndWhatWasExpected) {
  const auto message = [](const std::vector<std::string>& args,
                          const std::vector<std::string>& env = {}) {
    const core::Result<ConfigRequest> r = load_config(args, env);
    return r.is_ok() ? std::string("ok") : r.status().message();
  };
  EXPECT_NE(message({"--nope=1"}).find("unknown option 'nope'"), std::string::npos);
  EXPECT_NE(message({"--workers", "many"}).find("service.workers: expected an integer"),
            std::string::npos);
  EXPECT_NE(message({"--workers", "99"}).find("service.workers: expected 0..64"),
            std::string::npos);
  EXPECT_NE(message({"--log-level", "loud"}).find("log.level"), std::string::npos);
  EXPECT_NE(message({"--service.precision=fp16"})
                .find("service.precision: expected one of fp32, bf16, int8"),
            std::string::npos);
  EXPECT_NE(message({"--service.bf16=true"}).find("unknown option 'service.bf16'"),
            std::string::npos);  // replaced by service.precision=bf16
  EXPECT_NE(message({}, {"LANECAST_HTTP_PORT=x"}).find("LANECAST_HTTP_PORT"), std::string::npos);
  EXPECT_NE(message({"--session.shard_index=2"}).find("session.shard_index"), std::string::npos);
  EXPECT_NE(message({"--dds.heartbeat_interval_ms=0.1"})
                .find("dds.heartbeat_interval_ms: expected 0, or 0.2..10000"),
            std::string::npos);
  EXPECT_NE(message({"--service.heap_trim_period_s=0.5"})
                .find("service.heap_trim_period_s: expected 0, or 1..86400"),
            std::string::npos);
  EXPECT_NE(message({"--service.heap_arenas=-1"}).find("service.heap_arenas: expected 0..64"),
            std::string::npos);
  EXPECT_NE(message({"--dds.take_coalesce_us=-1"}).find("dds.take_coalesce_us: expected 0..10000"),
            std::string::npos);
  // Deeper than a vehicle's history can align (service/session): refused.
  EXPECT_NE(message({"--dds.reader_depth=129"}).find("dds.reader_depth: expected 0..128"),
            std::string::npos);
  EXPECT_EQ(message({"--dds.reader_depth=128"}), "ok");
  EXPECT_NE(message({"--service.worker_cpus=1,x"})
                .find("service.worker_cpus: expected CPU positions such as 1, 1,0 or 0-3"),
            std::string::npos);
  EXPECT_NE(message({}, {"LANECAST_SERVICE_INGEST_CPUS=3-1"}).find("service.ingest_cpus"),
            std::string::npos);
  EXPECT_EQ(message({"--service.ingest_cpus=1", "--service.worker_cpus=1,0"}), "ok");
  EXPECT_NE(message({"--service.time_slice_ms=0.05"})
                .find("service.time_slice_ms: expected 0, or 0.1..100"),
            std::string::npos);
  EXPECT_NE(message({}, {"LANECAST_SERVICE_TIME_SLICE_MS=101"}).find("service.time_slice_ms"),
            std::string::npos);
  EXPECT_EQ(message({"--service.time_slice_ms=0.1"}), "ok");
  EXPECT_NE(message({"--config", "/nonexistent/lanecastd.json"}).find("cannot open"),
            std::string::npos);
  const TempFile bad_json("bad.json", "{\"service\": ");
  EXPECT_NE(message({"--config", bad_json.path()}).find("not valid JSON"), std::string::npos);
  const TempFile typo("typo.json", R"({"service": {"modle": "x"}})");
  EXPECT_NE(message({"--config", typo.path()}).find("unknown option 'service.modle'"),
            std::string::npos);
  const TempFile wrong_type("type.json", R"({"dds": {"partitions": "a"}})");
  EXPECT_NE(
      message({"--config", wrong_type.path()}).find("dds.partitions: expected an array of strings"),
      std::string::npos);
}

// Values that would start a service unable to serve are refused at start, naming the option:
// every sample rejected, every frame lost, a DDS duration Cyclone cannot hold; and a misspelt
// option in the environment is refused as an unknown flag is.
TEST(Config, SettingsThatCannotWorkAreRefusedAtStart) {
  const auto message = [](const std::vector<std::string>& args,
                          const std::vector<std::string>& env = {}) {
    const core::Result<ConfigRequest> r = load_config(args, env);
    return r.is_ok() ? std::string("ok") : r.status().message();
  };
  EXPECT_NE(
      message({"--validation.max_speed_mps=-1"}).find("validation.max_speed_mps: expected 10..200"),
      std::string::npos);
  EXPECT_NE(
      message({"--session.frame_period_ms=1e-9"}).find("session.frame_period_ms: expected 1..1000"),
      std::string::npos);
  EXPECT_NE(message({"--dds.intent_deadline_ms=1e300"}).find("dds.intent_deadline_ms"),
            std::string::npos);
  EXPECT_EQ(message({}, {"LANECAST_SERVICE_WORKRS=2"}),
            "environment variable LANECAST_SERVICE_WORKRS: no such option (the service "
            "section's are listed by --help)");
  EXPECT_EQ(message({}, {"LANECAST_DATA=data/sim", "LANECAST_SERVICE_WORKERS=2"}), "ok");
}

// A config file nested 300,000 deep (merging it recursed until the stack overflowed), a FIFO and
// /dev/zero are refused before anything is parsed.
TEST(Config, ADeepFileAFifoAndADeviceAreRefusedUnparsed) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("lanecast_config_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path deep = dir / "deep.json";
  std::ofstream(deep) << "{\"service\": " << std::string(300000, '[') << std::string(300000, ']')
                      << "}";
  EXPECT_EQ(load_config({"--config", deep.string()}, {}).status().message(),
            deep.string() + ": JSON nested deeper than 64 levels at byte 75");
  const fs::path fifo = dir / "fifo.json";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(load_config({"--config", fifo.string()}, {})
                .status()
                .message()
                .find("expected a regular file, got a FIFO"),
            std::string::npos);
  EXPECT_NE(load_config({"--config", "/dev/zero"}, {})
                .status()
                .message()
                .find("expected a regular file, got a character device"),
            std::string::npos);
  fs::remove_all(dir);
}

TEST(Config, TrustSettingsComeFromTheFileTheEnvironmentAndFlags) {
  const TempFile file("trust.json", R"({"trust": {"public_key": "/keys/model.pem"}})");
  const core::Result<ConfigRequest> r = load_config(
      {"--config", file.path()},
      {"LANECAST_TRUST_PINNED_SHA256=" + std::string(64, 'a') + "," + std::string(64, 'b')});
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r.value().config.trust.public_key, "/keys/model.pem");
  EXPECT_EQ(r.value().config.trust.pinned_sha256,
            (std::vector<std::string>{std::string(64, 'a'), std::string(64, 'b')}));
  const core::Result<ConfigRequest> bad = load_config({"--trust.public_key"}, {});
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("--trust.public_key: expected a value"), std::string::npos);
}

// A flag without its value does not swallow the next flag (a list would have taken it as an entry).
TEST(Config, AFlagIsNotTakenForTheValueOfTheOneBefore) {
  const core::Result<ConfigRequest> bad =
      load_config({"--sensor_view.sensing", "--print-config"}, {});
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find(
                "--sensor_view.sensing: expected a value, got the option '--print-config'"),
            std::string::npos);
  const core::Result<ConfigRequest> spelled = load_config({"--sensor_view.sensing=--x"}, {});
  ASSERT_TRUE(spelled.is_ok()) << spelled.status().message();
  EXPECT_EQ(spelled.value().config.sensor_view.sensing, (std::vector<std::string>{"--x"}));
  const core::Result<ConfigRequest> negative = load_config({"--domain", "-1"}, {});
  ASSERT_TRUE(negative.is_ok()) << negative.status().message();
}

TEST(Config, PrintConfigAndHelpAreRequests) {
  const core::Result<ConfigRequest> r = load_config({"--print-config", "--help"}, {});
  ASSERT_TRUE(r.is_ok());
  EXPECT_TRUE(r.value().print_config);
  EXPECT_TRUE(r.value().help);
  EXPECT_NE(config_help().find("LANECAST_SERVICE_MODEL"), std::string::npos);
}

}  // namespace
}  // namespace lanecast::service
