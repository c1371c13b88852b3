# Tests of lps::detect: modulation regions, window changes, allocation, spot fit against the CRLB.
lps_add_test(test_detect
  SOURCES block_history_test.cpp frame_differencer_test.cpp global_motion_test.cpp
    spot_centroid_test.cpp
  LIBS lps_detect lps_codebook lps_test_alloc_counter)
