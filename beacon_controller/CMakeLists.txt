# beacond, the beacon controller daemon (issue: blink ID codes and beacond), and the lps-codebook tool.
find_package(PkgConfig REQUIRED)
pkg_check_modules(YAMLCPP REQUIRED IMPORTED_TARGET yaml-cpp)

# lps::beacond: config, timeline, scheduler, backends and control, everything but main().
add_library(lps_beacond STATIC
  src/beacond/config.cpp
  src/beacond/timeline.cpp
  src/beacond/clock.cpp
  src/beacond/lateness_stats.cpp
  src/beacond/sim_lines.cpp
  src/beacond/lines_factory.cpp
  src/beacond/scheduler.cpp
  src/beacond/control.cpp
  src/beacond/serial_port.cpp
  src/beacond/daemon.cpp)
target_include_directories(lps_beacond PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(lps_beacond PUBLIC lps_codebook lps_rt PRIVATE lps_config PkgConfig::YAMLCPP lps_warnings)
find_package(Threads REQUIRED)
target_link_libraries(lps_beacond PUBLIC Threads::Threads)
if(LPS_FUZZ)
  # Coverage for tests/fuzz/fuzz_beacond_config, which links this library.
  # Coverage for tests/fuzz/fuzz_beacond_config, which links this library; the programs that
  # link it too (beacond, the bench) then need the sanitizer runtimes.
  target_compile_options(lps_beacond PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
  target_link_options(lps_beacond PUBLIC -fsanitize=address,undefined)
endif()

# The libgpiod backend, only with LPS_WITH_HARDWARE; its API generation comes from pkg-config.
if(LPS_WITH_HARDWARE)
  pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod)
  string(REGEX MATCH "^[0-9]+" LPS_GPIOD_MAJOR "${GPIOD_VERSION}")
  if(LPS_GPIOD_MAJOR GREATER_EQUAL 2)
    set(LPS_GPIOD_API 2)
  else()
    set(LPS_GPIOD_API 1)
  endif()
  message(STATUS "beacond: libgpiod ${GPIOD_VERSION}, API v${LPS_GPIOD_API}")
  target_sources(lps_beacond PRIVATE src/beacond/gpiod_lines.cpp)
  set_source_files_properties(src/beacond/gpiod_lines.cpp PROPERTIES
                              COMPILE_DEFINITIONS LPS_GPIOD_API=${LPS_GPIOD_API})
  target_compile_definitions(lps_beacond PRIVATE LPS_HAVE_GPIOD=1)
  target_link_libraries(lps_beacond PRIVATE PkgConfig::GPIOD)
else()
  target_compile_definitions(lps_beacond PRIVATE LPS_HAVE_GPIOD=0)
endif()

add_executable(beacond app/beacond_main.cpp)
target_link_libraries(beacond PRIVATE lps_beacond lps_warnings)

add_executable(lps-codebook app/lps_codebook_main.cpp)
target_link_libraries(lps-codebook PRIVATE lps_codebook nlohmann_json::nlohmann_json lps_warnings)

# Real-clock lateness of the edge loop against a relative-sleep peer (bench/beacond_lateness.sh).
add_executable(beacond_lateness_bench app/beacond_lateness_bench.cpp)
target_link_libraries(beacond_lateness_bench PRIVATE lps_beacond lps_warnings)
