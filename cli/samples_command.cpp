// lanecast samples DIR... --out FILE: the labelled windows a model would be trained on, as CSV for
// other tools.
#include <cstdio>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/dataset.hpp"
#include "cli/spec_options.hpp"
#include "core/features/samples.hpp"

namespace lanecast::cli {

int run_samples(const std::vector<std::string>& argv) {
  std::vector<OptionSpec> options = {
      {"out", true, "CSV file to write (required)"},
      {"recording", true, "only this recording id (repeatable; default: all)"},
      {"keep-per-change", true, "lane-keeping windows per lane change (default 1: balanced)"},
      {"natural-stride", true, "instead: every lane-keeping window on this stride of frames"},
      {"warning-horizon", true,
       "instead: every window on the stride, labelled 'change' when the vehicle crosses within "
       "this many seconds (the early-warning labels; docs/early-warning.md)"},
      {"seed", true, "seed for drawing lane-keeping windows (default 1)"},
      {"help", false, "show this help"},
  };
  append_spec_options(options);
  append_sensing_options(options);
  const std::string usage = "lanecast samples DIR... --out FILE [--features cacc] [options]";
  core::Result<Args> args = Args::parse(argv, options);
  if (!args) return fail("samples", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s", format_help(usage,
                                  "Writes the labelled windows (label, recording, vehicle, end "
                                  "frame, features) of highD-format recordings as CSV.",
                                  options)
                          .c_str());
    return kExitOk;
  }
  core::Result<std::string> out = args->string("out", "");
  if (args->positional().empty() || out->empty()) {
    return fail(
        "samples",
        core::Status::invalid_argument("expected data folders and --out (usage: " + usage + ")"),
        kExitUsage);
  }
  if (const core::Status s = check_output_file(*args, "out"); !s.is_ok()) return fail("samples", s);
  core::SampleOptions so;
  core::Result<core::FeatureSpec> spec = spec_from_args(*args);
  if (!spec) return fail("samples", spec.status(), kExitUsage);
  so.spec = *spec;
  core::Result<core::RoleSource> roles = role_source_from_args(*args);
  if (!roles) return fail("samples", roles.status(), kExitUsage);
  so.roles = *roles;
  core::Result<double> kpc = args->number("keep-per-change", 1.0, 0.0, 100.0);
  core::Result<int> stride = args->integer("natural-stride", 0, 0, 100000);
  core::Result<std::uint64_t> seed = args->seed("seed", 1);
  core::Result<double> horizon = args->number("warning-horizon", 0.0, 0.0, 30.0);
  core::Result<Sensing> sensing = sensing_from_args(*args);
  for (const core::Status& s :
       {kpc.status(), stride.status(), seed.status(), horizon.status(), sensing.status()}) {
    if (!s.is_ok()) return fail("samples", s, kExitUsage);
  }
  so.keep_per_change = *kpc;
  so.keep_stride_frames = *stride;
  so.seed = *seed;
  so.warning_horizon_s = *horizon;
  core::Result<std::vector<int>> only = recording_ids(*args);
  if (!only) return fail("samples", only.status(), kExitUsage);

  std::vector<std::filesystem::path> dirs(args->positional().begin(), args->positional().end());
  core::Result<std::vector<core::Recording>> recordings = core::read_recordings(dirs, *only);
  if (!recordings) return fail("samples", recordings.status());
  apply_sensing(*sensing, *recordings, &so);
  std::vector<const core::Recording*> ptrs;
  for (const core::Recording& r : *recordings) ptrs.push_back(&r);
  core::Result<core::SampleSet> samples = core::extract_samples(ptrs, so);
  if (!samples) return fail("samples", samples.status());
  const core::Status written = core::write_file(*out, core::format_samples_csv(*samples));
  if (!written.is_ok()) return fail("samples", written);
  std::printf("wrote %s: %zu windows (%zu lane changes, %zu lane keeping), %td features each\n",
              out->c_str(), samples->size(), samples->count_label(1), samples->count_label(0),
              samples->spec.features_per_window());
  return kExitOk;
}

}  // namespace lanecast::cli
