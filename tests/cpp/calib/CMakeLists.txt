# In-field refinement: generated problems with ground truth, the observability test, the
# intrinsic Jacobians, the log reader and the rig writer.
lps_add_test(test_calib
  SOURCES field_refinement_test.cpp observation_log_test.cpp
  LIBS lps_calib)
