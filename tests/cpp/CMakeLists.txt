# GoogleTest suites, one executable per module, registered with ctest.
find_package(GTest REQUIRED)
include(GoogleTest)

function(lps_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main lps_warnings)
  target_compile_definitions(${name} PRIVATE LPS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             LPS_BINARY_DIR="${CMAKE_BINARY_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} TEST_PREFIX "${name}." DISCOVERY_TIMEOUT 60)
endfunction()

# Allocation counting for no-allocation tests (a replaced global operator new).
add_library(lps_test_alloc_counter OBJECT support/alloc_counter.cpp)
target_include_directories(lps_test_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lps_test_alloc_counter PRIVATE lps_warnings)

add_subdirectory(resect)
add_subdirectory(filter)
add_subdirectory(eval)
add_subdirectory(codebook)
add_subdirectory(beacond)
add_subdirectory(camera)
add_subdirectory(source)
add_subdirectory(detect)
add_subdirectory(decode)
add_subdirectory(sim)
add_subdirectory(geo)
add_subdirectory(nmea)
add_subdirectory(protocol)
add_subdirectory(lpsd)
add_subdirectory(calib)
