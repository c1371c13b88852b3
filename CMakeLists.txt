# lps: optical resection local positioning system (firmware, beacon controller, tools, tests, benchmarks).
cmake_minimum_required(VERSION 3.22)
project(lps VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LPS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LPS_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(LPS_WITH_HARDWARE "Build the libcamera and libgpiod backends" ON)
option(LPS_BUILD_BENCH "Build the benchmarks (Google Benchmark, OpenGV, OpenCV peers)" ON)
option(LPS_BUILD_TESTS "Build the GoogleTest suites" ON)

# x86-64 builds target x86-64-v2 (SSE4.2: every x86-64 processor since 2009): the detector's
# per-pixel 16-bit min/max and 32-bit max are then single instructions, where the x86-64 baseline
# (SSE2) emulates them (a shaking 1456x96 band: 212 -> 183 us). ARM64 (the Raspberry Pi) has them
# in its baseline. Empty: the compiler's default.
set(LPS_X86_64_LEVEL "x86-64-v2" CACHE STRING "-march= for x86-64 builds (empty: the default)")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$" AND LPS_X86_64_LEVEL)
  add_compile_options(-march=${LPS_X86_64_LEVEL})
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# Warnings are errors for our code; third-party headers come in as SYSTEM includes.
add_library(lps_warnings INTERFACE)
target_compile_options(lps_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                              -Wno-sign-conversion -Werror)
# GCC 12 at -O3 reports false -Wrestrict errors inside std::string concatenation (GCC PR105329).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(lps_warnings INTERFACE -Wno-restrict)
endif()

if(LPS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  add_compile_definitions(LPS_SANITIZED=1)  # tests shrink their largest sweeps under sanitizers
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(PkgConfig REQUIRED)

# With LPS_FUZZ every library is instrumented for coverage, so libFuzzer sees inside the code it
# fuzzes (the fuzz targets add -fsanitize=fuzzer to link the driver).
if(LPS_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

enable_testing()

add_subdirectory(firmware)
add_subdirectory(beacon_controller)
if(LPS_BUILD_TESTS)
  add_subdirectory(tests/cpp)
endif()
if(LPS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(LPS_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
