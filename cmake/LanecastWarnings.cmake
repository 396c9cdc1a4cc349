# Warnings for lanecast's own targets only (never for generated or third-party code).
function(lanecast_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion -Wnon-virtual-dtor
    -Wold-style-cast -Wcast-align -Woverloaded-virtual -Wdouble-promotion
    -Wformat=2 -Wimplicit-fallthrough)
  if(LANECAST_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(LANECAST_ARCH)
    target_compile_options(${target} PRIVATE -march=${LANECAST_ARCH})
  endif()
endfunction()
