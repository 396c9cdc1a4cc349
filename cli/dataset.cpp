#include "cli/dataset.hpp"

#include <cmath>
#include <cstdio>

#include "cli/common.hpp"
#include "core/data/highd_io.hpp"
#include "core/data/number_text.hpp"

namespace lanecast::cli {

void append_data_options(std::vector<OptionSpec>& options) {
  options.push_back({"data", true, "folder of highD-format recordings (repeatable; required)"});
  options.push_back({"recording", true, "only this recording id (repeatable; default: all)"});
  options.push_back(
      {"split", true, "recording (default: whole recordings to train/validation/test) or random"});
  options.push_back({"split-seed", true, "seed of the split (default 1)"});
  options.push_back({"test-fraction", true, "fraction held out for testing (default 0.15)"});
  options.push_back({"validation-fraction", true, "fraction for validation (default 0.15)"});
  options.push_back({"validation-recordings", true,
                     "comma list: these recordings for validation (with --test-recordings: the "
                     "rest train), instead of drawing them by the fractions"});
  options.push_back({"test-recordings", true, "comma list: these recordings for testing"});
}

core::Result<std::vector<std::filesystem::path>> data_dirs(const Args& args) {
  std::vector<std::filesystem::path> dirs;
  for (const std::string& d : args.all("data")) dirs.emplace_back(d);
  for (const std::string& d : args.positional()) dirs.emplace_back(d);
  if (dirs.empty()) return core::Status::invalid_argument("expected --data DIR");
  return dirs;
}

namespace {
// A comma list of recording ids (none when the option is absent).
core::Result<std::vector<int>> id_list(const Args& args, const char* name) {
  std::vector<int> ids;
  const std::string text = *args.string(name, "");
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, comma - start);
    int id = 0;
    if (!core::parse_int(item, id) || id < 1 || id > 9999) {
      return core::Status::invalid_argument(std::string("--") + name +
                                            ": expected recording ids 1..9999, got '" + item + "'");
    }
    ids.push_back(id);
    start = comma + 1;
  }
  return ids;
}
}  // namespace

core::Result<core::SplitOptions> split_options(const Args& args) {
  core::SplitOptions o;
  const std::string kind = *args.string("split", "recording");
  if (!core::parse_split_kind(kind, o.kind)) {
    return core::Status::invalid_argument("--split: expected recording or random, got '" + kind +
                                          "'");
  }
  core::Result<std::uint64_t> seed = args.seed("split-seed", 1);
  core::Result<double> test = args.number("test-fraction", 0.15, 0.0, 0.9);
  core::Result<double> val = args.number("validation-fraction", 0.15, 0.0, 0.9);
  for (const core::Status& s : {seed.status(), test.status(), val.status()}) {
    if (!s.is_ok()) return s;
  }
  o.seed = *seed;
  o.test = *test;
  o.validation = *val;
  for (const auto& [name, list] : {std::pair{"validation-recordings", &o.validation_recordings},
                                   {"test-recordings", &o.test_recordings}}) {
    core::Result<std::vector<int>> ids = id_list(args, name);
    if (!ids) return ids.status();
    *list = *ids;
  }
  if ((!o.test_recordings.empty() || !o.validation_recordings.empty()) &&
      o.kind != core::SplitKind::kRecording) {
    return core::Status::invalid_argument(
        "--validation-recordings and --test-recordings split by recording");
  }
  o.train = 1.0 - o.test - o.validation;
  if (o.train <= 0.0)
    return core::Status::invalid_argument(
        "--test-fraction + --validation-fraction must leave data to train on");
  return o;
}

void append_sensing_options(std::vector<OptionSpec>& options, const std::string& defaults) {
  options.push_back({"sensing", true,
                     "what is sensed of the traffic: ideal, radar (ACC's) or v2v (CACC's "
                     "messages); docs/sensing.md (default: " +
                         defaults + ")"});
  options.push_back({"sensing-seed", true, "seed of the sensing noise and losses"});
  options.push_back({"indicator-share", true,
                     "share of vehicles whose source reports the turn indicator, 0..1; the "
                     "others report none, as highD (default 1; radar 0)"});
}

core::Result<Sensing> sensing_from_args(const Args& args, const Sensing& fallback) {
  Sensing s = fallback;
  if (args.has("sensing")) {
    core::Result<core::SensingProfile> p = core::sensing_profile(*args.string("sensing", ""));
    if (!p) return core::Status::invalid_argument("--" + p.status().message());
    s.profile = *p;
  }
  core::Result<std::uint64_t> seed = args.seed("sensing-seed", fallback.seed);
  if (!seed) return seed.status();
  s.seed = *seed;
  core::Result<double> share = args.number("indicator-share", s.profile.indicator_share, 0.0, 1.0);
  if (!share) return share.status();
  s.profile.indicator_share = *share;
  return s;
}

core::Result<std::uint64_t> provenance_seed(const nlohmann::json& object,
                                            const std::string& where) {
  const auto it = object.find("seed");
  if (it == object.end()) return std::uint64_t{1};
  const bool negative = it->is_number_integer() && !it->is_number_unsigned() && *it < 0;
  if (!it->is_number_integer() || negative) {
    return core::Status::invalid_argument(where + ".seed: expected a non-negative integer, got " +
                                          it->dump());
  }
  return it->get<std::uint64_t>();
}

core::Result<Sensing> sensing_of_model(const core::ModelDefinition& model) {
  Sensing s;
  const auto it = model.provenance.find("sensing");
  if (it == model.provenance.end() || !it->is_object()) return s;
  const auto name = it->find("profile");
  if (name != it->end() && !name->is_string()) {
    return core::Status::invalid_argument(
        "provenance.sensing.profile: expected ideal, radar or v2v, got " + name->dump());
  }
  core::Result<core::SensingProfile> p =
      core::sensing_profile(name == it->end() ? "ideal" : name->get<std::string>());
  if (!p) return p.status().with_context("provenance.sensing.profile");
  s.profile = *p;
  core::Result<std::uint64_t> seed = provenance_seed(*it, "provenance.sensing");
  if (!seed) return seed.status();
  s.seed = *seed;
  const auto share = it->find("indicator_share");
  if (share != it->end()) {
    if (!share->is_number()) {
      return core::Status::invalid_argument(
          "provenance.sensing.indicator_share: expected a number in [0, 1]");
    }
    s.profile.indicator_share = share->get<double>();
  }
  if (const core::Status v = s.profile.validate(); !v.is_ok()) {
    return v.with_context("provenance.sensing.indicator_share");
  }
  return s;
}

void apply_sensing(const Sensing& sensing, std::vector<core::Recording>& recordings,
                   core::SampleOptions* options) {
  if (options != nullptr) {
    options->view_range_m = sensing.profile.range_m;
    options->view_field_of_view_deg = sensing.profile.field_of_view_deg;
  }
  if (!sensing.profile.changes_recording()) return;
  for (core::Recording& r : recordings) r = core::sense_recording(r, sensing.profile, sensing.seed);
}

core::Result<Dataset> load_dataset(const std::vector<std::filesystem::path>& dirs,
                                   const std::vector<int>& only, const Sensing& sensing,
                                   core::SampleOptions sample_options,
                                   const core::SplitOptions& split) {
  Dataset d;
  core::Result<std::vector<core::Recording>> recordings = core::read_recordings(dirs, only);
  if (!recordings) return recordings.status();
  d.recordings = std::move(*recordings);
  apply_sensing(sensing, d.recordings, &sample_options);
  std::vector<const core::Recording*> ptrs;
  for (const core::Recording& r : d.recordings) ptrs.push_back(&r);
  core::Result<core::SampleSet> samples = core::extract_samples(ptrs, sample_options);
  if (!samples) return samples.status();
  d.samples = std::move(*samples);
  core::Result<core::Split> s = core::split_samples(d.samples, split);
  if (!s) return s.status();
  d.split = std::move(*s);
  return d;
}

std::vector<const core::Recording*> pointers_to(const std::vector<core::Recording>& recordings) {
  std::vector<const core::Recording*> ptrs;
  for (const core::Recording& r : recordings) ptrs.push_back(&r);
  return ptrs;
}

std::vector<const core::Recording*> ExperimentInputs::pointers() const {
  return pointers_to(recordings);
}

core::Result<ExperimentInputs> experiment_inputs(const Args& args, int default_epochs,
                                                 int quick_epochs) {
  ExperimentInputs in;
  in.quick = args.has("quick");
  in.out = *args.string("out", "");
  core::Result<std::vector<std::filesystem::path>> dirs = data_dirs(args);
  core::Result<core::SplitOptions> split = split_options(args);
  core::Result<std::vector<int>> only = recording_ids(args);
  core::Result<int> epochs =
      args.integer("epochs", in.quick ? quick_epochs : default_epochs, 1, 100000);
  core::Result<std::uint64_t> seed = args.seed("seed", 1);
  for (const core::Status& s :
       {dirs.status(), split.status(), only.status(), epochs.status(), seed.status()}) {
    if (!s.is_ok()) return s;
  }
  if (in.out.empty()) return core::Status::invalid_argument("--out DIR is required");
  in.dirs = *dirs;
  in.split = *split;
  in.epochs = *epochs;
  in.seed = *seed;
  core::Result<std::vector<core::Recording>> recordings = core::read_recordings(in.dirs, *only);
  if (!recordings) return recordings.status();
  in.recordings = std::move(*recordings);
  return in;
}

core::Result<std::shared_ptr<const core::Model>> model_from_training(
    const core::TrainResult& trained, const core::FeatureSpec& spec, const float* test_window) {
  core::ModelDefinition def;
  def.name = spec.preset;
  def.version = std::string(1, '1');  // (not = "1": GCC 12's false -Wrestrict, PR 105329)
  def.spec = spec;
  def.normalisation = trained.normalisation;
  def.network = trained.network;
  const auto n = static_cast<std::size_t>(spec.features_per_window());
  LANECAST_RETURN_IF_ERROR(
      core::attach_test_vectors(def, {std::vector<float>(test_window, test_window + n)}));
  return core::Model::create(std::move(def));
}

nlohmann::json metrics_json(const core::BinaryMetrics& m) {
  auto num = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  };
  return {{"windows", m.confusion.total()},
          {"accuracy", num(m.accuracy)},
          {"precision", num(m.precision)},
          {"recall", num(m.recall)},
          {"f1", num(m.f1)},
          {"balanced_accuracy", num(m.balanced_accuracy)},
          {"roc_auc", num(m.roc_auc)},
          {"confusion",
           {{"tp", m.confusion.tp},
            {"fp", m.confusion.fp},
            {"tn", m.confusion.tn},
            {"fn", m.confusion.fn}}}};
}

std::string format_metrics(const core::BinaryMetrics& m) {
  char b[256];
  std::snprintf(
      b, sizeof b,
      "accuracy %.2f%%  precision %.2f%%  recall %.2f%%  F1 %.3f  balanced accuracy %.2f%%  "
      "ROC-AUC %.3f  (TP %lld FP %lld TN %lld FN %lld)",
      100 * m.accuracy, 100 * m.precision, 100 * m.recall, m.f1, 100 * m.balanced_accuracy,
      m.roc_auc, static_cast<long long>(m.confusion.tp), static_cast<long long>(m.confusion.fp),
      static_cast<long long>(m.confusion.tn), static_cast<long long>(m.confusion.fn));
  return b;
}

}  // namespace lanecast::cli
