# Tests of lps::filter::PoseFilter: simulated trajectories with fixes drawn from their covariance
# (error below the raw fixes, NEES/NIS consistency), dropouts, gating, re-initialisation, invalid
# input, yaw wrap-around, no allocation.
lps_add_test(test_filter SOURCES pose_filter_test.cpp LIBS lps_filter lps_test_alloc_counter)
