# lps::lpsd: the vehicle daemon's configuration, pipeline and loop (the app is firmware/app/lpsd).
add_library(lps_lpsd STATIC config.cpp pipeline.cpp daemon.cpp)
target_include_directories(lps_lpsd PUBLIC ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(lps_lpsd
  PUBLIC lps_camera lps_codebook lps_detect lps_decode lps_drift lps_filter lps_map lps_nmea lps_protocol
         lps_resect lps_rt lps_serial lps_source lps_sim lps_geo
  PRIVATE lps_config lps_warnings nlohmann_json::nlohmann_json)
