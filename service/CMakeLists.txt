# lanecast_service: everything of the daemon but main(); lanecastd: the daemon.
#  session/    the live world and its windows (no DDS: unit-tested and fuzzed without a network)
#  inference/  batcher, worker pool, model store, loader and watcher
#  ingestion/  the ingestion thread: takes, instance lifecycle, windows to the workers
#  dds/        the service's own DDS parts (the layer it shares with the clients is wire/)
#  config/ ops/ configuration, metrics, HTTP endpoints, logging, CPU placement
add_library(lanecast_service_logic STATIC
  session/reject_reason.cpp
  session/validation.cpp
  session/session_manager.cpp
  inference/batcher.cpp
  inference/model_store.cpp
  inference/sensor_view.cpp
  inference/worker_pool.cpp
  inference/ego_decisions.cpp
  ops/cpus.cpp
)
target_link_libraries(lanecast_service_logic PUBLIC lanecast_wire_types lanecast_core Threads::Threads)
lanecast_warnings(lanecast_service_logic)
lanecast_precompile(lanecast_service_logic)

find_package(OpenSSL REQUIRED)

add_library(lanecast_service STATIC
  config/config.cpp
  inference/model_loader.cpp
  inference/model_trust.cpp
  inference/model_watcher.cpp
  ops/memory.cpp
  ops/metrics.cpp
  ops/service_metrics.cpp
  ops/logging.cpp
  ops/http_server.cpp
  dds/instance_peers.cpp
  dds/keyless_readers.cpp
  ingestion/instance_lifecycle.cpp
  ingestion/ingestion.cpp
  intent_writer.cpp
  service.cpp
)
target_link_libraries(lanecast_service PUBLIC lanecast_wire lanecast_service_logic spdlog::spdlog
                      OpenSSL::Crypto)
lanecast_warnings(lanecast_service)
lanecast_precompile(lanecast_service <spdlog/spdlog.h>)
# In a unity build (the sanitizer stages of scripts/test), service.cpp's Impl, whose members have
# types from its anonymous namespace, would look to GCC as if it were in a header: it compiles on
# its own.
set_source_files_properties(service.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)

add_executable(lanecastd main.cpp)
target_link_libraries(lanecastd PRIVATE lanecast_service)
lanecast_warnings(lanecastd)
