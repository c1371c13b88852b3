# Tests of lps::decode: IDs from every start phase, clutter rejection, ID changes, window control.
lps_add_test(test_decode
  SOURCES beacon_tracker_test.cpp spot_motion_test.cpp window_controller_test.cpp
  LIBS lps_decode lps_detect lps_codebook lps_test_alloc_counter)
target_include_directories(test_decode PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../detect)
