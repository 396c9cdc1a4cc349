# libFuzzer targets (LANECAST_FUZZ=ON, clang only). Each runs as a bounded CTest regression
# (label "fuzz") over its seed corpus in corpus/<target>/; tests/fuzz/README.md has longer runs.
# A target runs LANECAST_FUZZ_RUNS executions, or `percent` of them when given (for the targets
# whose inputs cost the most: under ASan a model file takes ~2.7 ms, a config ~1.1 ms).
function(lanecast_fuzzer name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "PERCENT_OF_RUNS" "")
  add_executable(${name} ${arg_UNPARSED_ARGUMENTS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  lanecast_warnings(${name})
  set(runs ${LANECAST_FUZZ_RUNS})
  if(arg_PERCENT_OF_RUNS)
    math(EXPR runs "${LANECAST_FUZZ_RUNS} * ${arg_PERCENT_OF_RUNS} / 100")
  endif()
  add_test(NAME ${name}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer $<TARGET_FILE:${name}>
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${runs})
  set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 300 COST 20)
endfunction()

set(LANECAST_FUZZ_RUNS 20000 CACHE STRING "Fuzzer executions per target in the CTest regression")

lanecast_fuzzer(fuzz_model_file fuzz_model_file.cpp PERCENT_OF_RUNS 30)
target_link_libraries(fuzz_model_file PRIVATE lanecast_core)

lanecast_fuzzer(fuzz_highd_recording_meta fuzz_highd_csv.cpp)
target_compile_definitions(fuzz_highd_recording_meta PRIVATE LANECAST_FUZZ_READER=1)
lanecast_fuzzer(fuzz_highd_tracks_meta fuzz_highd_csv.cpp)
target_compile_definitions(fuzz_highd_tracks_meta PRIVATE LANECAST_FUZZ_READER=2)
lanecast_fuzzer(fuzz_highd_tracks fuzz_highd_csv.cpp)
target_compile_definitions(fuzz_highd_tracks PRIVATE LANECAST_FUZZ_READER=3)
foreach(t IN ITEMS fuzz_highd_recording_meta fuzz_highd_tracks_meta fuzz_highd_tracks)
  target_link_libraries(${t} PRIVATE lanecast_core)
endforeach()

lanecast_fuzzer(fuzz_service_config fuzz_service_config.cpp PERCENT_OF_RUNS 40)
target_link_libraries(fuzz_service_config PRIVATE lanecast_service)

lanecast_fuzzer(fuzz_vehicle_samples fuzz_vehicle_samples.cpp)
target_link_libraries(fuzz_vehicle_samples PRIVATE lanecast_wire lanecast_service_logic)
target_compile_definitions(fuzz_vehicle_samples PRIVATE
  LANECAST_FUZZ_MODEL="${PROJECT_SOURCE_DIR}/tests/data/pytorch_lstm.json")
