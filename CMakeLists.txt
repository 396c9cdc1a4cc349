cmake_minimum_required(VERSION 3.25)
project(lanecast VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(LANECAST_WERROR "Treat warnings on lanecast's own targets as errors" OFF)
set(LANECAST_SANITIZE "" CACHE STRING "Sanitizers: '', 'address;undefined' or 'thread'")
# The ISA baseline of the binaries. x86-64-v3 (AVX2 + FMA) runs on every x86 server of the last
# decade; 'native' is for local benchmarks only and must never be used for images.
set(LANECAST_ARCH "x86-64-v3" CACHE STRING "Value of -march (x86-64-v2, x86-64-v3, x86-64-v4, native)")
# Who multiplies the matrices: Eigen's own kernels (compiled for LANECAST_ARCH) or OpenBLAS's SGEMM
# through EIGEN_USE_BLAS (OpenBLAS picks its kernels for the CPU at run time). See bench/README.md.
set(LANECAST_GEMM "openblas" CACHE STRING "GEMM backend: openblas or eigen")
option(LANECAST_BUILD_TESTS "Build the tests" ON)
option(LANECAST_BUILD_BENCH "Build the benchmarks (needs Google Benchmark)" ON)
# libFuzzer targets in tests/fuzz (clang only): every target of the build gets coverage
# instrumentation; combine with LANECAST_SANITIZE=address;undefined.
option(LANECAST_FUZZ "Build the libFuzzer targets (clang)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(LanecastWarnings)
include(LanecastSanitizers)
include(LanecastPrecompiled)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)
find_package(CycloneDDS 0.10 REQUIRED)
find_package(spdlog 1.10 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

add_subdirectory(core)
add_subdirectory(idl)
add_subdirectory(wire)
add_subdirectory(service)
add_subdirectory(clients)
add_subdirectory(cli)

if(LANECAST_BUILD_TESTS OR LANECAST_FUZZ)
  enable_testing()
endif()
if(LANECAST_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(LANECAST_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(LANECAST_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "Google Benchmark not found: benchmarks are not built")
  endif()
endif()

# core must stay free of DDS, logging and clocks: fail the configure step if it ever links them.
include(LanecastCheckCoreDeps)
lanecast_check_core_deps(lanecast_core)
lanecast_check_core_deps(lanecast_train)
lanecast_check_beside_service(lanecast_wire_types ${PROJECT_SOURCE_DIR}/wire)
lanecast_check_beside_service(lanecast_wire ${PROJECT_SOURCE_DIR}/wire)
lanecast_check_beside_service(lanecast_clients ${PROJECT_SOURCE_DIR}/clients)
