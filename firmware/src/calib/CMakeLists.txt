# lps::calib: in-field refinement of the rig calibration from beacon observations (issue 8).
add_library(lps_calib STATIC field_refinement.cpp observation_log.cpp rig_writer.cpp)
target_include_directories(lps_calib PUBLIC ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(lps_calib PUBLIC lps_camera lps_map lps_resect Eigen3::Eigen
                                PRIVATE nlohmann_json::nlohmann_json lps_warnings)
