// What the sweeps of a simulation assumption share (`lanecast experiment abort-sweep`,
// `signal-sweep`): recordings of one location simulated at each point of the sweep (the same ids
// and seed, so only the swept assumption differs), a model served on every frame through its own
// rule, and the best lateral baseline set beside it at its recall.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/args.hpp"
#include "cli/dataset.hpp"
#include "core/data/recording.hpp"
#include "core/metrics/alarms.hpp"
#include "core/model/model.hpp"
#include "core/sim/recorder.hpp"
#include "core/status.hpp"

namespace lanecast::cli {

// Which recordings each point of a sweep simulates.
struct SweepRecordings {
  int location = 1;
  int first_id = 201;  // beyond the default dataset's ids
  int recordings = 8;
  double minutes = 17.0;
  std::uint64_t seed = 1;  // of the simulation and the bootstrap intervals
};
void append_sweep_recording_options(std::vector<OptionSpec>& options);
core::Result<SweepRecordings> sweep_recordings_from(const Args& args);
// The options that remake `r`, for a report's command line.
std::string sweep_recording_flags(const SweepRecordings& r);
// "8 recordings of simulated location 1 (ids 201-208, seed 1, 17 minutes each)".
std::string describe(const SweepRecordings& r);

// The recordings of `r`, each plan changed by `vary` before it is simulated.
core::Result<std::vector<core::Recording>> simulate_sweep(
    const SweepRecordings& r, const std::function<void(core::RecordingPlan&)>& vary);

struct BaselineAt {
  std::string name;
  core::AlarmReport report;
};
struct SweepScore {
  core::AlarmReport report;
  int false_alarms_at_aborts = 0;  // of report's, overlapping an aborted-like motion (+-1 s)
  // The lateral baseline with the fewest false alarms at the model's recall, and at its median
  // lead.
  BaselineAt at_recall;
  BaselineAt at_lead;
};
// The model on every frame of `truth` as received under `sensing`, and the baselines beside it.
SweepScore score_sweep_point(const core::Model& model, const Sensing& sensing,
                             const std::vector<core::Recording>& truth);
nlohmann::json sweep_score_json(const SweepScore& score, std::uint64_t seed);
// "median lead [low, high]" and "false alarms per vehicle-hour [low, high]" table cells.
std::string lead_cell(const core::AlarmReport& report, const core::AlarmIntervals& ci);
std::string false_alarm_cell(const core::AlarmReport& report, const core::AlarmIntervals& ci);
// "name: false alarms per vehicle-hour, median lead s"
std::string baseline_cell(const BaselineAt& baseline);

// What every sweep command starts with: its arguments parsed (its own options between --model,
// --out and the recordings'), the model, and the sensing the model was trained under.
struct SweepSetup {
  Args args;
  std::string model_path;
  std::string out;
  SweepRecordings recordings;
  std::shared_ptr<const core::Model> model;
  Sensing sensing;
};
struct SweepCommand {
  std::string usage;
  std::string summary;              // the help's one line
  std::vector<OptionSpec> options;  // the sweep's own
};
// Nothing when the command is done before it sweeps: `exit_code` then says how (0 after --help;
// a bad argument or model file is printed, with its code).
std::optional<SweepSetup> set_up_sweep(const std::vector<std::string>& argv,
                                       const SweepCommand& command, int& exit_code);

// The figures of a sweep as JSON: the model, the recordings, and each point's under `points_key`.
nlohmann::json sweep_results_json(const SweepSetup& setup, const std::string& points_key,
                                  nlohmann::json points);
// Writes README.md and results.json into the setup's folder (created when missing) and says so;
// the command's exit code.
int write_sweep_report(const SweepSetup& setup, const std::string& readme,
                       const nlohmann::json& results);

}  // namespace lanecast::cli
