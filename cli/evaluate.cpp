// lanecast evaluate --model M --data DIR...: a model's figures on held-out recordings, on the
// paper's balanced windows and at the natural class ratio, per recording and overall.
#include <cstdio>
#include <map>
#include <set>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/dataset.hpp"
#include "core/data/number_text.hpp"
#include "core/model/model.hpp"

namespace lanecast::cli {

std::vector<float> score_samples(const core::Model& model, const core::SampleSet& samples);

namespace {

const std::vector<OptionSpec> kEvaluateOptions = {
    {"model", true, "model file (required)"},
    {"data", true, "folder of highD-format recordings (repeatable; required)"},
    {"split", true,
     "test (default: the recordings the model's training held out), validation, train, or all"},
    {"recording", true, "only this recording id (repeatable; overrides --split)"},
    {"natural-stride", true,
     "lane-keeping windows every this many frames for the natural-ratio set (default 25)"},
    {"csv", true, "write every window's score to this CSV file"},
    {"json", true, "write the figures to this JSON file"},
    {"help", false, "show this help"},
};

std::vector<int> provenance_recordings(const nlohmann::json& provenance, const std::string& part) {
  std::vector<int> ids;
  const auto split = provenance.find("split");
  if (split == provenance.end() || !split->is_object()) return ids;
  const auto list = split->find(part + "_recordings");
  if (list == split->end() || !list->is_array()) return ids;
  for (const auto& v : *list) {
    if (v.is_number_integer()) ids.push_back(v.get<int>());
  }
  return ids;
}

}  // namespace

int run_evaluate(const std::vector<std::string>& argv) {
  const std::string usage =
      "lanecast evaluate --model M --data DIR... [--split test|validation|train|all]";
  core::Result<Args> args = Args::parse(argv, kEvaluateOptions);
  if (!args) return fail("evaluate", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s",
                format_help(usage,
                            "Evaluates a model: accuracy, precision, recall, F1, balanced "
                            "accuracy, ROC-AUC, confusion matrix, per recording and overall, on "
                            "balanced windows and at the natural class ratio, and false alarms "
                            "per hour of lane keeping.",
                            kEvaluateOptions)
                    .c_str());
    return kExitOk;
  }
  const std::string model_path = *args->string("model", "");
  core::Result<std::vector<std::filesystem::path>> dirs = data_dirs(*args);
  core::Result<std::vector<int>> only = recording_ids(*args);
  core::Result<int> stride = args->integer("natural-stride", 25, 1, 100000);
  for (const core::Status& s : {dirs.status(), only.status(), stride.status()}) {
    if (!s.is_ok()) return fail("evaluate", s, kExitUsage);
  }
  if (model_path.empty())
    return fail("evaluate", core::Status::invalid_argument("--model FILE is required"), kExitUsage);
  core::Result<std::shared_ptr<const core::Model>> model = core::load_model(model_path);
  if (!model) return fail("evaluate", model.status());
  const core::ModelDefinition& def = (*model)->definition();

  // Which recordings: the ones given, or a part of the model's own split.
  std::vector<int> ids = *only;
  const std::string part = *args->string("split", "test");
  if (ids.empty() && part != "all") {
    if (part != "test" && part != "validation" && part != "train") {
      return fail("evaluate",
                  core::Status::invalid_argument(
                      "--split: expected test, validation, train or all, got '" + part + "'"),
                  kExitUsage);
    }
    ids = provenance_recordings(def.provenance, part);
    if (ids.empty()) {
      return fail("evaluate", core::Status::failed_precondition(
                                  "the model names no " + part +
                                  " recordings (it was not trained with a split by "
                                  "recording): give --recording N or --split all"));
    }
  }
  core::Result<std::vector<core::Recording>> recordings = core::read_recordings(*dirs, ids);
  if (!recordings) return fail("evaluate", recordings.status());
  std::vector<const core::Recording*> ptrs;
  for (const core::Recording& r : *recordings) ptrs.push_back(&r);

  const std::uint64_t seed = def.provenance.value("seed", std::uint64_t{1});
  core::SampleOptions balanced;
  balanced.spec = def.spec;
  balanced.seed = seed;
  core::SampleOptions natural = balanced;
  natural.keep_stride_frames = *stride;
  core::Result<core::SampleSet> b = core::extract_samples(ptrs, balanced);
  if (!b) return fail("evaluate", b.status().with_context("the model's features on this data"));
  core::Result<core::SampleSet> n = core::extract_samples(ptrs, natural);
  if (!n) return fail("evaluate", n.status());

  nlohmann::json report = {{"model", def.name}, {"version", def.version}, {"recordings", ids}};
  std::string csv = "set,recording,vehicle,end_frame,label,score\n";
  for (const auto& [set_name, set] :
       {std::pair<const char*, const core::SampleSet*>{"balanced", &*b}, {"natural", &*n}}) {
    const std::vector<float> scores = score_samples(**model, *set);
    std::vector<int> labels;
    for (const core::SampleInfo& info : set->info) labels.push_back(info.label);
    const core::BinaryMetrics m = core::binary_metrics(labels, scores, def.decision.on_threshold);
    nlohmann::json j = metrics_json(m);
    std::printf("%-8s %6zu windows (%zu lane changes): %s\n", set_name, set->size(),
                set->count_label(1), format_metrics(m).c_str());
    if (std::string(set_name) == "natural") {
      const double keep_hours = static_cast<double>(set->count_label(0)) * *stride /
                                static_cast<double>(recordings->front().meta.frame_rate) / 3600.0;
      const double per_hour =
          keep_hours > 0 ? static_cast<double>(m.confusion.fp) / keep_hours : 0.0;
      j["false_alarms_per_hour_of_lane_keeping"] = per_hour;
      std::printf(
          "         false alarms: %.1f per hour of lane keeping (one window per %d frames)\n",
          per_hour, *stride);
    }
    // Per recording.
    std::map<int, std::pair<std::vector<int>, std::vector<float>>> per;
    for (std::size_t i = 0; i < set->size(); ++i) {
      per[set->info[i].recording_id].first.push_back(labels[i]);
      per[set->info[i].recording_id].second.push_back(scores[i]);
      csv += std::string(set_name) + "," + std::to_string(set->info[i].recording_id) + "," +
             std::to_string(set->info[i].vehicle_id) + "," +
             std::to_string(set->info[i].end_frame) + "," + std::to_string(labels[i]) + ",";
      core::append_fixed(csv, static_cast<double>(scores[i]), 6);
      csv += "\n";
    }
    if (std::string(set_name) == "balanced") {
      for (const auto& [rec, ls] : per) {
        const core::BinaryMetrics pm = core::binary_metrics(ls.first, ls.second, def.decision.on_threshold);
        j["per_recording"][std::to_string(rec)] = metrics_json(pm);
        std::printf("  recording %02d: %s\n", rec, format_metrics(pm).c_str());
      }
    }
    report[set_name] = j;
  }
  if (args->has("csv")) {
    if (const core::Status s = core::write_file(*args->string("csv", ""), csv); !s.is_ok())
      return fail("evaluate", s);
  }
  if (args->has("json")) {
    if (const core::Status s = core::write_file(*args->string("json", ""), report.dump(1) + "\n");
        !s.is_ok())
      return fail("evaluate", s);
  }
  return kExitOk;
}

}  // namespace lanecast::cli
