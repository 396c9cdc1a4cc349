// lanecast calibrate --model M --data DIR... --false-alarm-budget B --out FILE: a model's decision
// rule chosen again for a false-alarm budget on recordings of the site it is to serve. The rate of
// false alarms per vehicle-hour at a threshold depends on the traffic (how often drivers start a
// lane change, or something like one), so a threshold chosen on the training's validation
// recordings need not hold the budget elsewhere; the network is unchanged.
#include <cstdio>

#include "cli/alarm_scoring.hpp"
#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/dataset.hpp"
#include "core/data/highd_io.hpp"
#include "core/model/model.hpp"

namespace lanecast::cli {

namespace {

std::vector<OptionSpec> calibrate_options() {
  std::vector<OptionSpec> o = {
      {"model", true, "model file to calibrate (required)"},
      {"data", true, "folder of highD-format recordings of the site (repeatable; required)"},
      {"recording", true, "only this recording id (repeatable; default: every recording)"},
      {"false-alarm-budget", true,
       "false alarms per vehicle-hour the rule may raise on these recordings (required)"},
      {"decision-release", true,
       "the rule's alarm ends after this many frames in a row below its off threshold, up to "
       "1000 (default: the model's)"},
      {"version", true, "version of the calibrated model (default: the model's, '-calibrated')"},
      {"out", true, "model file to write (required; may be the input)"},
      {"help", false, "show this help"},
  };
  append_sensing_options(o, "the profile and seed the model was trained under");
  return o;
}

void print_rule(const char* name, const core::DecisionRule& rule, const core::AlarmReport& report,
                std::uint64_t seed) {
  std::printf("%-6s rule: %s: %s\n", name, rule_text(rule).c_str(),
              core::format_alarm_report(report, seed).c_str());
}

// The model with `rule`: the figures measured under the old rule no longer hold, so they move
// into the provenance with what the calibration saw.
core::ModelDefinition with_rule(core::ModelDefinition def, const core::DecisionRule& rule,
                                nlohmann::json calibration, const std::string& version) {
  calibration["rule_before"] = rule_json(def.decision);
  calibration["rule"] = rule_json(rule);
  calibration["version_before"] = def.version;
  calibration["metrics_before"] = def.metrics;
  def.provenance["calibration"] = std::move(calibration);
  def.metrics = nlohmann::json::object();
  def.decision = rule;
  def.version = version.empty() ? def.version + "-calibrated" : version;
  return def;
}

struct CalibrateInputs {
  std::shared_ptr<const core::Model> model;
  std::vector<std::filesystem::path> dirs;
  std::vector<int> only;
  Sensing sensing;
  std::uint64_t seed = 1;  // the model's, for the bootstrap intervals
  double budget = 0.0;
  core::DecisionRule shape;  // the model's rule, its release as asked
  std::string out;
};

core::Result<CalibrateInputs> calibrate_inputs(const Args& args) {
  CalibrateInputs in;
  core::Result<std::vector<std::filesystem::path>> dirs = data_dirs(args);
  core::Result<std::vector<int>> only = recording_ids(args);
  core::Result<double> budget = args.number("false-alarm-budget", -1.0, 0.01, 1000.0);
  core::Result<int> release =
      args.integer("decision-release", 0, 1, core::DecisionRule::kMaxReleaseFrames);
  for (const core::Status& s : {dirs.status(), only.status(), budget.status(), release.status()}) {
    if (!s.is_ok()) return s;
  }
  in.out = *args.string("out", "");
  const std::string model_path = *args.string("model", "");
  if (model_path.empty() || in.out.empty() || *budget < 0.0) {
    return core::Status::invalid_argument(
        "--model FILE, --false-alarm-budget B and --out FILE are required");
  }
  LANECAST_RETURN_IF_ERROR(check_output_file(args, "out"));
  core::Result<std::shared_ptr<const core::Model>> model = core::load_model(model_path);
  if (!model) return model.status();
  core::Result<Sensing> trained_under = sensing_of_model((*model)->definition());
  if (!trained_under) return trained_under.status().with_context(model_path);
  core::Result<std::uint64_t> seed =
      provenance_seed((*model)->definition().provenance, "provenance");
  if (!seed) return seed.status().with_context(model_path);
  in.seed = *seed;
  core::Result<Sensing> sensing = sensing_from_args(args, *trained_under);
  if (!sensing) return sensing.status();
  in.model = *model;
  in.dirs = *dirs;
  in.only = *only;
  in.sensing = *sensing;
  in.budget = *budget;
  in.shape = (*model)->decision();
  if (args.has("decision-release")) in.shape.release = *release;
  return in;
}

}  // namespace

int run_calibrate(const std::vector<std::string>& argv) {
  const std::string usage =
      "lanecast calibrate --model M --data DIR... --false-alarm-budget B --out FILE";
  const std::vector<OptionSpec> options = calibrate_options();
  core::Result<Args> args = Args::parse(argv, options);
  if (!args) return fail("calibrate", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s", format_help(usage,
                                  "Chooses a model's decision rule again (its shape kept, the "
                                  "network unchanged) for a false-alarm budget on recordings of "
                                  "the site it is to serve, and writes the calibrated model.",
                                  options)
                          .c_str());
    return kExitOk;
  }
  core::Result<CalibrateInputs> in = calibrate_inputs(*args);
  if (!in) return fail("calibrate", in.status(), kExitUsage);
  const core::ModelDefinition& def = in->model->definition();
  core::Result<std::vector<core::Recording>> recordings = core::read_recordings(in->dirs, in->only);
  if (!recordings) return fail("calibrate", recordings.status());
  apply_sensing(in->sensing, *recordings);
  const std::vector<const core::Recording*> ptrs = pointers_to(*recordings);
  std::printf("%zu recordings, sensing %s (seed %llu)\n", ptrs.size(),
              in->sensing.profile.name.c_str(), static_cast<unsigned long long>(in->sensing.seed));

  const std::vector<RecordingScores> scores = scores_of(*in->model, ptrs, in->sensing.profile);
  core::Result<RuleCalibration> c = calibrate_rule(scores, def.decision, in->shape, in->budget);
  if (!c) return fail("calibrate", c.status());
  const std::uint64_t seed = in->seed;
  print_rule("before", def.decision, c->before, seed);
  print_rule("after", c->rule, c->after, seed);

  std::vector<int> ids;
  for (const core::Recording& r : *recordings) ids.push_back(r.meta.id);
  nlohmann::json calibration = {{"false_alarm_budget", in->budget},
                                {"recordings", ids},
                                {"sensing", in->sensing.to_json()},
                                {"alarms_before", core::alarm_report_json(c->before, seed)},
                                {"alarms", core::alarm_report_json(c->after, seed)}};
  calibration["alarms_before"].erase("leads_s");
  calibration["alarms"].erase("leads_s");
  core::Result<std::shared_ptr<const core::Model>> calibrated = core::Model::create(
      with_rule(def, c->rule, std::move(calibration), *args->string("version", "")));
  if (!calibrated) return fail("calibrate", calibrated.status());
  if (const core::Status s = core::save_model((*calibrated)->definition(), in->out); !s.is_ok()) {
    return fail("calibrate", s);
  }
  std::printf("wrote %s\n", in->out.c_str());
  return kExitOk;
}

}  // namespace lanecast::cli
