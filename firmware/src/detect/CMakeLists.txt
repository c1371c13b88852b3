# lps::detect: modulation detector (frame differencing, noise threshold, regions) and spot fit.
add_library(lps_detect STATIC block_history.cpp frame_differencer.cpp global_motion.cpp spot_centroid.cpp)
target_include_directories(lps_detect PUBLIC ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(lps_detect PUBLIC Eigen3::Eigen PRIVATE lps_warnings)
