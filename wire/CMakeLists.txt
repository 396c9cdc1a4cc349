# What every DDS process of lanecast shares, the service and its clients alike. It depends on
# core's plain types only (checked at configure time: no include of service/, no link to the
# service's libraries).
#  lanecast_wire_types  the plain structs of what goes on the wire (no DDS: the service's session
#                       logic uses them and is tested and fuzzed without a network)
#  lanecast_wire        the wire types (idl/), the thin RAII layer over Cyclone's C API, the
#                       topics and their QoS, the conversions between wire types and the structs
add_library(lanecast_wire_types STATIC vehicle_sample.cpp)
target_link_libraries(lanecast_wire_types PUBLIC lanecast_core)
target_include_directories(lanecast_wire_types PUBLIC ${PROJECT_SOURCE_DIR})
lanecast_warnings(lanecast_wire_types)

add_library(lanecast_wire STATIC dds.cpp topics.cpp conversions.cpp)
target_link_libraries(lanecast_wire PUBLIC lanecast_wire_types lanecast_idl CycloneDDS::ddsc)
lanecast_warnings(lanecast_wire)
