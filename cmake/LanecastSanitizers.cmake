# LANECAST_SANITIZE applies to every target of the build, so that libraries and tests agree.
if(LANECAST_SANITIZE)
  string(REPLACE ";" "," _lanecast_sanitizers "${LANECAST_SANITIZE}")
  message(STATUS "lanecast: building with -fsanitize=${_lanecast_sanitizers}")
  add_compile_options(-fsanitize=${_lanecast_sanitizers} -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${_lanecast_sanitizers})
endif()

if(LANECAST_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "LANECAST_FUZZ needs clang (CC=clang-14 CXX=clang++-14)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
