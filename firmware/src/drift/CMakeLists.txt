# lps::drift: the drift monitor (per-camera mount rotation from beacon residuals -> a flag).
add_library(lps_drift STATIC drift_monitor.cpp)
target_include_directories(lps_drift PUBLIC ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(lps_drift PUBLIC Eigen3::Eigen PRIVATE lps_warnings)
