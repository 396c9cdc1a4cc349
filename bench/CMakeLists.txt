# Benchmarks (Google Benchmark). Figures and the commands that made them: bench/README.md.
function(lanecast_bench name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE lanecast_core benchmark::benchmark)
  lanecast_warnings(${name})
endfunction()

lanecast_bench(lstm_bench lstm_bench.cpp)
target_compile_definitions(lstm_bench PRIVATE LANECAST_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
lanecast_bench(highd_io_bench highd_io_bench.cpp)
lanecast_bench(simulator_bench simulator_bench.cpp)
lanecast_bench(train_bench train_bench.cpp)
target_link_libraries(train_bench PRIVATE lanecast_train)
lanecast_bench(session_bench session_bench.cpp)
target_link_libraries(session_bench PRIVATE lanecast_service_logic)

