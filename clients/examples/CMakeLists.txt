# Minimal subscribers for integrators, in C and in C++, built in CI so they keep compiling.
add_executable(intent_subscriber intent_subscriber.c)
target_link_libraries(intent_subscriber PRIVATE lanecast_idl)
add_executable(intent_subscriber_cpp intent_subscriber.cpp)
target_link_libraries(intent_subscriber_cpp PRIVATE lanecast_idl)
lanecast_warnings(intent_subscriber_cpp)
