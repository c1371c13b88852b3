# lps::rt: real-time set-up shared by the daemons (mlockall, SCHED_FIFO).
add_library(lps_rt STATIC realtime.cpp)
target_include_directories(lps_rt PUBLIC ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(lps_rt PRIVATE lps_warnings)
