// lanecast: the offline tool (data, simulation, training, evaluation) and, with the service, its
// clients. One subcommand per job.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "cli/common.hpp"

namespace {

struct Command {
  const char* name;
  int (*run)(const std::vector<std::string>&);
  const char* summary;
};

constexpr Command kCommands[] = {
    {"simulate", lanecast::cli::run_simulate,
     "simulate highway traffic into highD-format recordings"},
    {"inspect", lanecast::cli::run_inspect,
     "summarise highD-format recordings and their statistics"},
    {"train", lanecast::cli::run_train, "train the paper's LSTM into a self-verifying model file"},
    {"evaluate", lanecast::cli::run_evaluate, "a model's figures on held-out recordings"},
    {"calibrate", lanecast::cli::run_calibrate,
     "choose a model's decision rule again for a false-alarm budget on a site's recordings"},
    {"experiment", lanecast::cli::run_experiment,
     "reproduce the paper's experiments (experiment paper)"},
    {"plot", lanecast::cli::run_plot, "draw a frame of a recording, or a vehicle's track, as SVG"},
    {"samples", lanecast::cli::run_samples,
     "write the labelled feature windows of recordings as CSV"},
    {"replay", lanecast::cli::run_replay, "publish a recording to lanecastd over DDS"},
    {"monitor", lanecast::cli::run_monitor,
     "watch lanecastd's intents live, scored against a recording"},
    {"loadgen", lanecast::cli::run_loadgen, "load-test lanecastd with a live simulated fleet"},
};

void print_usage(std::FILE* out) {
  std::fprintf(
      out,
      "usage: lanecast COMMAND [ARGS] (lanecast COMMAND --help for its options)\n\ncommands:\n");
  for (const Command& c : kCommands) std::fprintf(out, "  %-10s %s\n", c.name, c.summary);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "help") == 0) {
    print_usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? lanecast::cli::kExitUsage : lanecast::cli::kExitOk;
  }
  const std::vector<std::string> args(argv + 2, argv + argc);
  for (const Command& c : kCommands) {
    if (std::strcmp(argv[1], c.name) == 0) return c.run(args);
  }
  std::fprintf(stderr, "lanecast: unknown command '%s'\n", argv[1]);
  print_usage(stderr);
  return lanecast::cli::kExitUsage;
}
