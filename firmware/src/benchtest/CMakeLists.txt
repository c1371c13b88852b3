# lps::benchtest: the beacon bench test (lps-beacon-bench): IDs, chip periods, brightness.
add_library(lps_benchtest STATIC beacon_bench.cpp)
target_include_directories(lps_benchtest PUBLIC ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(lps_benchtest PUBLIC lps_decode lps_detect lps_source nlohmann_json::nlohmann_json
                                    PRIVATE Eigen3::Eigen lps_warnings)
