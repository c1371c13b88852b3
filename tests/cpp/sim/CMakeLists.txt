# Tests of lps::sim: photometry against the link budget, sensor noise, LED timing, rolling shutter,
# truth pixels, determinism, scenario errors, the named scenario set.
lps_add_test(test_sim
  SOURCES photometry_test.cpp sensor_test.cpp timing_test.cpp truth_test.cpp scenario_test.cpp
          source_test.cpp tilted_mirror_camera_test.cpp trajectory_test.cpp
  LIBS lps_sim lps_source lps_camera lps_codebook nlohmann_json::nlohmann_json)

# lps-sim end to end: a short render writes a replay and truth; bad input exits non-zero.
add_test(NAME lps_sim.renders_default
         COMMAND lps-sim --scenario ${PROJECT_SOURCE_DIR}/tests/scenarios/default.yaml
                 --out ${CMAKE_BINARY_DIR}/lps_sim_default.lpsr --frames 10
                 --truth ${CMAKE_BINARY_DIR}/lps_sim_default.jsonl)
add_test(NAME lps_sim.missing_scenario
         COMMAND lps-sim --scenario ${PROJECT_SOURCE_DIR}/tests/scenarios/nonexistent.yaml
                 --out ${CMAKE_BINARY_DIR}/lps_sim_none.lpsr)
set_tests_properties(lps_sim.missing_scenario PROPERTIES WILL_FAIL TRUE)
add_test(NAME lps_sim.bad_option COMMAND lps-sim --frames zero)
set_tests_properties(lps_sim.bad_option PROPERTIES WILL_FAIL TRUE)
