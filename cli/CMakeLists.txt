# The `lanecast` command: one subcommand per offline job (and, later, the DDS clients).
add_library(lanecast_cli_lib STATIC args.cpp common.cpp spec_options.cpp inspect.cpp samples_command.cpp simulate.cpp plot.cpp svg.cpp dataset.cpp alarm_scoring.cpp logistic.cpp train.cpp evaluate.cpp calibrate.cpp experiment.cpp experiment_horizon.cpp experiment_early_warning.cpp experiment_abort_sweep.cpp experiment_signal_sweep.cpp simulation_sweep.cpp early_warning.cpp early_warning_report.cpp replay_command.cpp loadgen_command.cpp monitor_command.cpp)
target_link_libraries(lanecast_cli_lib PUBLIC Threads::Threads)
target_link_libraries(lanecast_cli_lib PUBLIC lanecast_core lanecast_train lanecast_clients)
lanecast_warnings(lanecast_cli_lib)
lanecast_precompile(lanecast_cli_lib)

add_executable(lanecast main.cpp)
target_link_libraries(lanecast PRIVATE lanecast_cli_lib)
lanecast_warnings(lanecast)
