# lps::map: the beacon map file (docs/beacon_map.md), read strictly, as the Python side reads it.
add_library(lps_map STATIC beacon_map.cpp)
target_include_directories(lps_map PUBLIC ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(lps_map PUBLIC lps_geo PRIVATE lps_config lps_warnings)
