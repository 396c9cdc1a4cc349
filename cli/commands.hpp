// The subcommands of `lanecast`. Each takes its arguments (after the command name) and returns the
// process exit code: 0 done, 1 failed, 2 bad usage.
#pragma once

#include <string>
#include <vector>

namespace lanecast::cli {

int run_inspect(const std::vector<std::string>& args);
int run_samples(const std::vector<std::string>& args);
int run_simulate(const std::vector<std::string>& args);
int run_plot(const std::vector<std::string>& args);
int run_train(const std::vector<std::string>& args);
int run_evaluate(const std::vector<std::string>& args);
int run_calibrate(const std::vector<std::string>& args);
int run_experiment(const std::vector<std::string>& args);
int run_replay(const std::vector<std::string>& args);
int run_loadgen(const std::vector<std::string>& args);
int run_monitor(const std::vector<std::string>& args);

}  // namespace lanecast::cli
