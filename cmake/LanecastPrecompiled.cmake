# Precompiled headers for lanecast's multi-file targets: every unit of these includes the standard
# library, Eigen and nlohmann-json through the core's headers, and parsing them again per unit was
# a large share of each build's time. LANECAST_PCH=OFF builds without them (to check that every file
# includes what it uses).
option(LANECAST_PCH "Precompile the common headers of lanecast's larger targets" ON)

function(lanecast_precompile target)
  if(NOT LANECAST_PCH)
    return()
  endif()
  target_precompile_headers(${target} PRIVATE
    <algorithm> <chrono> <cstdint> <filesystem> <functional> <map> <memory> <optional> <span>
    <string> <string_view> <unordered_map> <utility> <vector>
    <Eigen/Dense> <nlohmann/json.hpp> ${ARGN})
endfunction()
