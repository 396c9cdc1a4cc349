find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per source folder; CTest labels: unit, service (the service over DDS),
# integration (processes, end to end), fuzz (tests/fuzz), perf (never in the default run).
# The long script tests carry a COST (about their seconds under ASan), so that a fresh build's
# first run, which has no timings yet, starts them first instead of last.
# Every test binary reuses the test support library's precompiled header (GoogleTest besides the
# core's): parsing those again took about 4 s of each of some 30 compiler runs, per build.
function(lanecast_test_binary name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE lanecast_core lanecast_test_support GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  lanecast_warnings(${name})
  if(LANECAST_PCH)
    target_precompile_headers(${name} REUSE_FROM lanecast_test_support)
  endif()
endfunction()

# Each test case a CTest test (run in parallel).
function(lanecast_test name label)
  lanecast_test_binary(${name} ${ARGN})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${label})
endfunction()

# The whole binary one CTest test: for suites that share an expensive fixture.
function(lanecast_test_suite name label)
  lanecast_test_binary(${name} ${ARGN})
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS ${label})
endfunction()

add_library(lanecast_test_support STATIC support/recording_builder.cpp)
target_link_libraries(lanecast_test_support PUBLIC lanecast_core PRIVATE GTest::gtest)
lanecast_warnings(lanecast_test_support)
lanecast_precompile(lanecast_test_support <gtest/gtest.h>)

lanecast_test(core_data_test unit core/data/highd_io_test.cpp core/data/recording_test.cpp
              core/data/lateral_statistics_test.cpp core/data/file_read_test.cpp)
lanecast_test(core_roles_test unit core/roles/lanes_test.cpp core/roles/roles_test.cpp)
lanecast_test(core_features_test unit core/features/feature_spec_test.cpp
              core/features/features_test.cpp core/features/samples_test.cpp)
lanecast_test(core_model_test unit core/model/lstm_test.cpp core/model/model_test.cpp
              core/model/bf16_gemm_test.cpp core/model/int8_gemm_test.cpp
              core/model/small_gemm_test.cpp
              core/model/lstm_cell_test.cpp core/model/decision_test.cpp)
target_compile_definitions(core_model_test PRIVATE
  LANECAST_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  LANECAST_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
# Replaces the C allocator's entry points to count allocations: only in binaries of their own.
add_library(lanecast_counting_allocator OBJECT support/counting_allocator.cpp)
target_include_directories(lanecast_counting_allocator PRIVATE ${PROJECT_SOURCE_DIR})
lanecast_warnings(lanecast_counting_allocator)
lanecast_test(core_model_alloc_test unit core/model/allocation_test.cpp)
target_link_libraries(core_model_alloc_test PRIVATE lanecast_counting_allocator)
target_compile_definitions(core_model_alloc_test PRIVATE
  LANECAST_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
lanecast_test(core_metrics_test unit core/metrics/metrics_test.cpp core/metrics/alarms_test.cpp)
lanecast_test(core_sim_test unit core/sim/simulator_test.cpp core/sim/lateral_test.cpp
              core/sim/recorder_test.cpp core/sim/signalling_test.cpp)
lanecast_test(core_sensing_test unit core/sensing/sensing_test.cpp)
lanecast_test(core_train_test unit core/train/trainer_test.cpp)
target_link_libraries(core_train_test PRIVATE lanecast_train)
# Simulates the whole default dataset once (16 x 17 min, ~10 s on two cores).
lanecast_test_suite(core_sim_realism_test realism core/sim/realism_test.cpp)

# The core library stays free of clocks as well as of DDS and logging (CMake checks the links).
add_test(NAME core_has_no_clock
         COMMAND ${CMAKE_COMMAND} -DDIR=${PROJECT_SOURCE_DIR}/core -P
                 ${PROJECT_SOURCE_DIR}/cmake/CheckNoClock.cmake)
set_tests_properties(core_has_no_clock PROPERTIES LABELS unit)

# The lanecast command end to end on a small simulated dataset, and its answers to bad input.
add_test(NAME cli_end_to_end COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh $<TARGET_FILE:lanecast>)
set_tests_properties(cli_end_to_end PROPERTIES LABELS integration TIMEOUT 600 COST 100)
# The early-warning experiment end to end (label experiment): 16 s here, 110 s under ASan, where CI
# leaves it out; its parts (training, calibration, scoring, the report's tables) run there in the
# tests above.
add_test(NAME early_warning_experiment
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/early_warning_experiment_test.sh $<TARGET_FILE:lanecast>)
set_tests_properties(early_warning_experiment PROPERTIES LABELS experiment TIMEOUT 600 COST 20)

# The service's pipeline logic (no DDS).
add_library(lanecast_service_test_support STATIC service/replay_support.cpp)
target_link_libraries(lanecast_service_test_support PUBLIC lanecast_service_logic)
target_include_directories(lanecast_service_test_support PUBLIC ${PROJECT_SOURCE_DIR})
lanecast_warnings(lanecast_service_test_support)
lanecast_test(service_session_test unit service/session/ring_test.cpp
              service/session/session_manager_test.cpp
              service/session/validation_test.cpp)
target_link_libraries(service_session_test PRIVATE lanecast_service_test_support)
lanecast_test(service_inference_test unit service/inference/batcher_test.cpp
              service/inference/worker_pool_test.cpp service/inference/sensor_view_test.cpp
              service/inference/ego_decisions_test.cpp)
target_link_libraries(service_inference_test PRIVATE lanecast_service_test_support)
target_compile_definitions(service_inference_test PRIVATE LANECAST_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
lanecast_test(service_alloc_test unit service/inference/batcher_allocation_test.cpp)
target_link_libraries(service_alloc_test PRIVATE lanecast_service_test_support lanecast_counting_allocator)

# The daemon's configuration and its operations (metrics).
lanecast_test(service_config_test unit service/config/config_test.cpp service/ops/metrics_test.cpp
  service/ops/cpus_test.cpp service/ops/memory_test.cpp service/ops/scheduling_test.cpp
  service/ops/http_server_test.cpp)
target_link_libraries(service_config_test PRIVATE lanecast_service)

# The ingestion thread's instance bookkeeping (sample infos made by hand, no network) and its
# window shape.
lanecast_test(service_ingestion_test unit service/ingestion/instance_lifecycle_test.cpp
              service/ingestion/ingestion_test.cpp)
target_link_libraries(service_ingestion_test PRIVATE lanecast_service)

# The model loader: directories, cancelled loads, signed and pinned files (keys made with
# OpenSSL in the test).
lanecast_test(service_model_test unit service/inference/model_trust_test.cpp
              service/inference/model_loader_test.cpp service/inference/model_watcher_test.cpp)
target_link_libraries(service_model_test PRIVATE lanecast_service)
target_compile_definitions(service_model_test PRIVATE LANECAST_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")

# The service's DDS bookkeeping that needs no network: partition matching, instance names.
lanecast_test(service_dds_test unit service/dds/keyless_readers_test.cpp
              service/dds/instance_peers_test.cpp)
target_link_libraries(service_dds_test PRIVATE lanecast_service)

# The service over real DDS on loopback (a domain per process, a partition per test).
set(loopback_dds "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/deploy/cyclonedds/loopback.xml")
# A client's intent type without its key (what a plain ROS 2 message gives), from its own IDL.
idlc_generate(TARGET keyless_intent_idl_gen FILES service/keyless/keyless_intent.idl)
add_library(keyless_intent_idl STATIC)
target_link_libraries(keyless_intent_idl PRIVATE keyless_intent_idl_gen)
target_link_libraries(keyless_intent_idl PUBLIC CycloneDDS::ddsc)
target_include_directories(keyless_intent_idl PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
set_target_properties(keyless_intent_idl PROPERTIES LINKER_LANGUAGE C)
# In a process of its own, as a client is (Cyclone delivers to readers of its own process on a
# path of its own).
add_executable(keyless_intent_reader service/keyless/keyless_intent_reader_main.cpp
               service/keyless/keyless_intent_reader.cpp)
target_link_libraries(keyless_intent_reader PRIVATE lanecast_wire keyless_intent_idl)
target_include_directories(keyless_intent_reader PRIVATE ${PROJECT_SOURCE_DIR})
lanecast_warnings(keyless_intent_reader)
add_library(lanecast_dds_test_support STATIC service/intent_collector.cpp)
target_link_libraries(lanecast_dds_test_support PUBLIC lanecast_wire)
target_include_directories(lanecast_dds_test_support PUBLIC ${PROJECT_SOURCE_DIR})
lanecast_warnings(lanecast_dds_test_support)

# The wire conversions (no DDS entities).
lanecast_test(wire_conversions_test unit wire/conversions_test.cpp)
target_link_libraries(wire_conversions_test PRIVATE lanecast_wire)

# The shared DDS set-up across processes (a probe writer in a process of its own).
add_executable(write_batch_probe wire/write_batch_probe.cpp)
target_link_libraries(write_batch_probe PRIVATE lanecast_wire)
target_include_directories(write_batch_probe PRIVATE ${PROJECT_SOURCE_DIR})
lanecast_warnings(write_batch_probe)
lanecast_test_binary(wire_test wire/topics_test.cpp)
target_link_libraries(wire_test PRIVATE lanecast_wire)
target_compile_definitions(wire_test PRIVATE WRITE_BATCH_PROBE="$<TARGET_FILE:write_batch_probe>")
add_dependencies(wire_test write_batch_probe)
# Tests that hold the wall clock to a bound are labelled `timing`: the sanitizer runs skip them
# (an instrumented build is slower by a factor no bound can allow for).
gtest_discover_tests(wire_test DISCOVERY_TIMEOUT 60 TEST_FILTER "-*WriteBatching*"
  PROPERTIES LABELS service ENVIRONMENT "${loopback_dds}")
gtest_discover_tests(wire_test DISCOVERY_TIMEOUT 60 TEST_FILTER "*WriteBatching*"
  PROPERTIES LABELS timing ENVIRONMENT "${loopback_dds}")
lanecast_test_binary(service_test service/service_test.cpp)
# With the headers precompiled, gcc 12 warns of a false out-of-bounds copy in std::string's
# inlined code here (-Warray-bounds), which it does not when it parses them.
set_target_properties(service_test PROPERTIES DISABLE_PRECOMPILE_HEADERS ON)
# cpp-httplib's client queries the service's endpoints as a scraper would.
target_link_libraries(service_test PRIVATE lanecast_service lanecast_clients lanecast_dds_test_support
                      lanecast_service_test_support PkgConfig::HTTPLIB)
target_compile_definitions(service_test PRIVATE LANECAST_MODELS_DIR="${PROJECT_SOURCE_DIR}/models"
                           KEYLESS_INTENT_READER="$<TARGET_FILE:keyless_intent_reader>")
add_dependencies(service_test keyless_intent_reader)
# One label: gtest_discover_tests flattens a list value into separate properties. Its keywords
# (DISCOVERY_TIMEOUT) go before PROPERTIES: after it, they end the property list silently.
gtest_discover_tests(service_test DISCOVERY_TIMEOUT 60 TEST_FILTER "-*Overload*:*AFloodOfNewIds*"
  PROPERTIES LABELS service
  ENVIRONMENT "${loopback_dds}")
# The flood test's fleet must lose nothing, each intent within 1 s of its state: under TSan on a
# machine busy with other work, a few came later.
gtest_discover_tests(service_test DISCOVERY_TIMEOUT 60 TEST_FILTER "*AFloodOfNewIds*"
  PROPERTIES LABELS timing
  ENVIRONMENT "${loopback_dds}")
# The overload test measures the service's capacity in the run and offers three times it: it needs
# the machine to itself (with another test beside it, a tenth of the load still shed a little).
gtest_discover_tests(service_test DISCOVERY_TIMEOUT 60 TEST_FILTER "*Overload*"
  PROPERTIES LABELS timing RUN_SERIAL TRUE
  ENVIRONMENT "${loopback_dds}")

# The early-warning report's tables and goals (cli/early_warning_report.cpp).
lanecast_test(cli_report_test unit cli/early_warning_report_test.cpp)
target_link_libraries(cli_report_test PRIVATE lanecast_cli_lib)
# Choosing rules and reading the trade-off from alarm scores (cli/alarm_scoring.cpp).
lanecast_test(cli_alarm_scoring_test unit cli/alarm_scoring_test.cpp)
target_link_libraries(cli_alarm_scoring_test PRIVATE lanecast_cli_lib)

# The clients' logic (no DDS).
lanecast_test(clients_test unit clients/latency_histogram_test.cpp clients/live_score_test.cpp
              clients/loadgen_test.cpp)
target_link_libraries(clients_test PRIVATE lanecast_clients)

# The deployment files parse, reference what exists and match the README's commands.
add_test(NAME deploy_files COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/deploy/check_deploy.py
         ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy_files PROPERTIES LABELS unit)
# The Kubernetes manifests validate against the API's schemas (npm kubernetes-models, installed by
# scripts/setup into tools/validate-manifests).
add_test(NAME deploy_schema
         COMMAND node ${PROJECT_SOURCE_DIR}/tools/validate-manifests/validate.mjs
                 ${PROJECT_SOURCE_DIR}/deploy/kubernetes/lanecastd.yaml)
set_tests_properties(deploy_schema PROPERTIES LABELS unit)
# The Compose file passes Docker Compose's own parser (docker-compose config, from Debian).
add_test(NAME deploy_compose
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/compose_config_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy_compose PROPERTIES LABELS unit)

# The ROS 2 mirror (idl/lanecast_msgs.idl, ros2/lanecast_msgs/msg/) is what idl/lanecast.idl makes.
add_test(NAME ros2_messages COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/ros2_messages.py
         --check ${PROJECT_SOURCE_DIR})
set_tests_properties(ros2_messages PROPERTIES LABELS unit)

# Fast DDS clients read lanecastd's intents and feed it states (when the Fast DDS examples are built).
if(TARGET intent_subscriber_fastdds)
  add_test(NAME fastdds_interop
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/clients/fastdds_interop_test.sh
                   $<TARGET_FILE:lanecastd> $<TARGET_FILE:lanecast>
                   $<TARGET_FILE:intent_subscriber_fastdds> $<TARGET_FILE:state_publisher_fastdds>
                   ${PROJECT_SOURCE_DIR})
  set_tests_properties(fastdds_interop PROPERTIES LABELS integration TIMEOUT 180 COST 40)
endif()

# Two hosts on a real network: network namespaces joined by a veth pair (root only, else skipped).
# With the Fast DDS examples built, a Fast DDS subscriber reads across the link too.
set(two_hosts_fastdds "")
if(TARGET intent_subscriber_fastdds)
  set(two_hosts_fastdds $<TARGET_FILE:intent_subscriber_fastdds>)
endif()
add_test(NAME two_hosts
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/two_hosts_test.sh $<TARGET_FILE:lanecastd>
                 $<TARGET_FILE:lanecast> ${PROJECT_SOURCE_DIR} ${two_hosts_fastdds})
set_tests_properties(two_hosts PROPERTIES LABELS timing TIMEOUT 180 SKIP_RETURN_CODE 77 COST 60)

# Primary/standby failover with real processes (SIGKILL), over loopback DDS.
lanecast_test_binary(service_failover_test service/failover_test.cpp)
target_link_libraries(service_failover_test PRIVATE lanecast_clients lanecast_dds_test_support)
target_compile_definitions(service_failover_test PRIVATE
  LANECAST_MODELS_DIR="${PROJECT_SOURCE_DIR}/models" LANECAST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  LANECASTD_BINARY="$<TARGET_FILE:lanecastd>")
add_dependencies(service_failover_test lanecastd)
# RUN_SERIAL: it times real processes against a liveliness lease on 2 cores. It sets its own
# CYCLONEDDS_URI (the shipped loopback.xml).
gtest_discover_tests(service_failover_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS timing
  RUN_SERIAL TRUE)

# DDS Security with real processes: authenticated, unauthenticated and unauthorised participants.
add_test(NAME dds_security
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy/security_test.sh $<TARGET_FILE:lanecastd>
                 $<TARGET_FILE:lanecast> ${PROJECT_SOURCE_DIR})
set_tests_properties(dds_security PROPERTIES LABELS integration TIMEOUT 180 RUN_SERIAL TRUE)
