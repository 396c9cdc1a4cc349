#include "cli/early_warning.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "cli/dataset.hpp"
#include "cli/logistic.hpp"
#include "cli/spec_options.hpp"
#include "core/data/lateral_statistics.hpp"
#include "core/data/number_text.hpp"
#include "core/features/samples.hpp"
#include "core/train/trainer.hpp"

namespace lanecast::cli {

namespace {

core::SampleOptions warning_samples(const core::FeatureSpec& spec,
                                    const core::SensingProfile& sensing,
                                    const EarlyWarningRecipe& recipe) {
  core::SampleOptions so;
  so.spec = spec;
  so.warning_horizon_s = recipe.horizon_s;
  so.keep_stride_frames = recipe.stride;
  so.view_range_m = sensing.range_m;
  so.view_field_of_view_deg = sensing.field_of_view_deg;
  return so;
}

}  // namespace

std::string EarlyWarningRecipe::train_options() const {
  char b[512];
  std::snprintf(b, sizeof b,
                "--warning-horizon %g --stride %d --epochs %d --patience %d --batch %d --lr %g "
                "--clip-norm %g --activation %s --classes %d --decision-k %d --decision-n %d "
                "--decision-off %g --select-epoch %s",
                horizon_s, stride, epochs, patience, batch, learning_rate, clip_norm,
                activation == core::Activation::kRelu ? "relu" : "tanh", classes, shape.k, shape.n,
                shape.off_threshold / shape.on_threshold, select_by_lead ? "lead" : "loss");
  std::string options = b;
  if (shape.release != 1) options += core::format_text(" --decision-release %d", shape.release);
  return options;
}

// The recipe's features as `lanecast train` options: the one statement of them, which
// early_warning_spec() parses. 1.6 s of history (5 frames 10 apart) at the cost of 5 frames: long
// enough to see an indicator that has been on for a while (models/README.md compares it with
// 0.2 s); padded, so a vehicle is warned from the first frame it is seen.
std::string early_warning_spec_options(std::string_view features) {
  return std::string("--features ") + std::string(features) +
         " --quantities dx,dy,dvx,dvy --mask --ego "
         "lane_offset,vy,ay,vx,ax,lanes_left,lanes_right,indicator,indicator_known --frames 5 "
         "--frame-stride 10 --pad-history";
}

core::Result<core::FeatureSpec> early_warning_spec(std::string_view features) {
  if (features != "cacc" && features != "acc") {
    return core::Status::invalid_argument("early warning: expected cacc or acc features, got '" +
                                          std::string(features) + "'");
  }
  std::vector<std::string> argv;
  std::istringstream words(early_warning_spec_options(features));
  for (std::string word; words >> word;) argv.push_back(word);
  std::vector<OptionSpec> options;
  append_spec_options(options);
  core::Result<Args> args = Args::parse(argv, options);
  if (!args) return args.status();
  return spec_from_args(*args);
}

core::Result<TrainedWarning> train_early_warning(
    const std::vector<const core::Recording*>& train,
    const std::vector<const core::Recording*>& validation, const core::FeatureSpec& spec,
    const core::SensingProfile& sensing, const EarlyWarningRecipe& recipe, int epochs,
    double budget) {
  const core::SampleOptions so = warning_samples(spec, sensing, recipe);
  core::Result<core::SampleSet> train_set = core::extract_samples(train, so);
  if (!train_set) return train_set.status();
  core::Result<core::SampleSet> val_set = core::extract_samples(validation, so);
  if (!val_set) return val_set.status();
  core::TrainOptions to;
  to.epochs = epochs;
  to.patience = recipe.patience;
  to.batch = recipe.batch;
  to.learning_rate = recipe.learning_rate;
  to.clip_norm = recipe.clip_norm;
  to.activation = recipe.activation;
  to.output = recipe.classes == 3 ? core::OutputKind::kThreeClass : core::OutputKind::kBinary;
  core::Result<core::EpochScore> score = core::EpochScore{};
  if (recipe.select_by_lead) {
    score = warning_epoch_score(*val_set, validation, sensing, recipe.shape, budget);
  }
  if (!score) return score.status();
  core::Result<core::TrainResult> trained =
      core::train_network(*train_set, &*val_set, to, {}, *score);
  if (!trained) return trained.status();
  core::Result<std::shared_ptr<const core::Model>> model =
      model_from_training(*trained, spec, val_set->row(0));
  if (!model) return model.status();
  core::ModelDefinition def = (*model)->definition();
  def.decision = rule_for_budget(scores_of(**model, validation, sensing), recipe.shape, budget);
  model = core::Model::create(std::move(def));
  if (!model) return model.status();
  return TrainedWarning{*model, trained->best_epoch};
}

core::Result<Calibration> calibration_of(const core::Model& model,
                                         const std::vector<const core::Recording*>& recordings,
                                         const core::SensingProfile& sensing,
                                         const EarlyWarningRecipe& recipe) {
  core::Result<core::SampleSet> set =
      core::extract_samples(recordings, warning_samples(model.spec(), sensing, recipe));
  if (!set) return set.status();
  const std::vector<float> p = score_samples(model, *set);
  constexpr int kBins = 10;
  Calibration c;
  c.bins.resize(kBins);
  c.windows = p.size();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const int b = std::min(kBins - 1, static_cast<int>(p[i] * kBins));
    ReliabilityBin& bin = c.bins[static_cast<std::size_t>(b)];
    bin.predicted += static_cast<double>(p[i]);
    bin.observed += set->info[i].label;
    ++bin.windows;
  }
  for (ReliabilityBin& bin : c.bins) {
    if (bin.windows == 0) continue;
    bin.predicted /= static_cast<double>(bin.windows);
    bin.observed /= static_cast<double>(bin.windows);
    c.expected_calibration_error += static_cast<double>(bin.windows) /
                                    static_cast<double>(c.windows) *
                                    std::abs(bin.observed - bin.predicted);
  }
  return c;
}

namespace {

// The recording of `truth` with that id; nullptr when there is none.
const core::Recording* recording_with_id(const std::vector<core::Recording>& truth, int id) {
  const auto r = std::find_if(truth.begin(), truth.end(),
                              [id](const core::Recording& t) { return t.meta.id == id; });
  return r == truth.end() ? nullptr : &*r;
}

}  // namespace

int false_alarms_at_aborts(const core::AlarmReport& report,
                           const std::vector<core::Recording>& truth, double margin_s) {
  int n = 0;
  for (const core::FalseAlarm& fa : report.false_alarm_episodes) {
    const core::Recording* r = recording_with_id(truth, fa.recording_id);
    if (r == nullptr) continue;
    const int margin = static_cast<int>(std::lround(margin_s * r->meta.frame_rate));
    for (const core::FrameSpan& m : core::aborted_like_motions(*r, fa.vehicle_id)) {
      if (fa.frames.first <= m.last + margin && fa.frames.last >= m.first - margin) {
        ++n;
        break;
      }
    }
  }
  return n;
}

double aborted_like_per_hour(const core::AlarmReport& report,
                             const std::vector<core::Recording>& truth,
                             const core::AlarmOptions& options) {
  int motions = 0;
  for (const core::VehicleExposure& v : report.vehicles) {
    const core::Recording* r = recording_with_id(truth, v.recording_id);
    if (r == nullptr) continue;
    const int judged_until =
        r->track(v.vehicle_id).final_frame -
        static_cast<int>(std::lround(options.unjudged_tail_s * r->meta.frame_rate));
    for (const core::FrameSpan& m : core::aborted_like_motions(*r, v.vehicle_id)) {
      if (m.first <= judged_until) ++motions;
    }
  }
  return report.exposure_hours > 0.0 ? motions / report.exposure_hours : 0.0;
}

core::Result<std::vector<RecordingScores>> logistic_scores(
    const std::vector<const core::Recording*>& train,
    const std::vector<const core::Recording*>& test, const core::FeatureSpec& spec,
    const core::SensingProfile& sensing, const EarlyWarningRecipe& recipe) {
  core::Result<core::SampleSet> set =
      core::extract_samples(train, warning_samples(spec, sensing, recipe));
  if (!set) return set.status();
  const Logistic lr = fit_logistic(*set);
  const auto per_frame = static_cast<std::size_t>(spec.features_per_frame());
  const auto per_window = static_cast<std::size_t>(spec.features_per_window());
  const std::size_t last = per_window - per_frame;
  std::vector<RecordingScores> out;
  for (const core::Recording* r : test) {
    out.push_back(frame_scores(
        *r, spec, core::RoleSource::kRecorded, sensing.range_m, sensing.field_of_view_deg,
        [&](const float* windows, std::size_t n, const WindowOutputs& scored) {
          for (std::size_t i = 0; i < n; ++i) {
            scored.scores[i] = static_cast<float>(lr.probability(windows + i * per_window + last));
          }
        }));
  }
  return out;
}

}  // namespace lanecast::cli
