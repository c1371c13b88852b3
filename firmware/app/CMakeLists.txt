# Thin executables: load input, wire stages, run, catch once.
add_executable(lps-resect lps_resect_main.cpp)
target_link_libraries(lps-resect PRIVATE lps_tools lps_warnings)

add_executable(lps-eval lps_eval_main.cpp)
target_link_libraries(lps-eval PRIVATE lps_eval lps_detect_eval lps_tools lps_warnings)

if(LPS_WITH_HARDWARE)
  add_executable(lps-camera-info lps_camera_info_main.cpp)
  target_link_libraries(lps-camera-info PRIVATE lps_source lps_warnings)
endif()

add_executable(lps-sim lps_sim_main.cpp)
target_link_libraries(lps-sim PRIVATE lps_sim lps_source lps_warnings)

# Checkerboard and ChArUco calibration images (docs/calibration.md); PNG output through OpenCV's
# imgcodecs, ChArUco marker bits from its aruco dictionaries.
find_package(OpenCV QUIET COMPONENTS core imgcodecs aruco)
if(OpenCV_FOUND)
  add_executable(lps-sim-board lps_sim_board_main.cpp)
  target_include_directories(lps-sim-board SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(lps-sim-board PRIVATE lps_sim lps_camera opencv_core opencv_imgcodecs
                                              opencv_aruco nlohmann_json::nlohmann_json
                                              lps_warnings)
endif()

add_executable(lps-nmea-sample lps_nmea_sample_main.cpp)
target_link_libraries(lps-nmea-sample PRIVATE lps_nmea lps_warnings)

add_executable(lpsd lpsd_main.cpp)
target_link_libraries(lpsd PRIVATE lps_lpsd lps_warnings)

add_executable(lps-beacon-bench lps_beacon_bench_main.cpp)
target_link_libraries(lps-beacon-bench PRIVATE lps_benchtest lps_sim lps_source lps_warnings)

add_executable(lps-field-calibrate lps_field_calibrate_main.cpp)
target_link_libraries(lps-field-calibrate PRIVATE lps_calib lps_lpsd nlohmann_json::nlohmann_json
                                                  lps_warnings)
