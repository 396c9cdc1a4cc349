# lanecast_service: everything of the daemon but main(); lanecastd: the daemon.
# session/ and inference/ hold the pipeline's logic with no DDS in it (unit-tested and fuzzed
# without a network); dds/ is the thin C-API layer; ops/ the operator's side (config, metrics,
# HTTP, logs).
add_library(lanecast_service STATIC
  session/validation.cpp
  session/session_manager.cpp
  inference/batcher.cpp
  inference/model_store.cpp
  inference/sensor_view.cpp
  inference/worker_pool.cpp
)
target_link_libraries(lanecast_service PUBLIC lanecast_core Threads::Threads)
lanecast_warnings(lanecast_service)
