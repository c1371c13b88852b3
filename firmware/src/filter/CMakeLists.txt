# lps::filter: the pose filter of lpsd (constant-velocity error-state EKF over resection fixes).
add_library(lps_filter STATIC pose_filter.cpp)
target_include_directories(lps_filter PUBLIC ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(lps_filter PUBLIC Eigen3::Eigen lps_resect PRIVATE lps_warnings)
