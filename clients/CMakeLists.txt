# lanecast_clients: the DDS clients behind `lanecast replay`, `monitor` and `loadgen`.
add_library(lanecast_clients STATIC replay.cpp loadgen.cpp loadgen_fleet.cpp loadgen_receiver.cpp id_flood.cpp latency_histogram.cpp
            live_score.cpp monitor.cpp)
target_link_libraries(lanecast_clients PUBLIC lanecast_wire lanecast_core)
lanecast_warnings(lanecast_clients)
lanecast_precompile(lanecast_clients)
add_subdirectory(examples)
