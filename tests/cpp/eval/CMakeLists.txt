lps_add_test(test_eval
  SOURCES error_stats_test.cpp thesis_grid_test.cpp fisher_bound_test.cpp resection_eval_test.cpp
  LIBS lps_eval)

# The detection pipeline on the daylight clutter scenarios against the simulator's truth.
lps_add_test(test_detect_eval SOURCES detect_eval_test.cpp LIBS lps_detect_eval)

# lps-eval end to end: the exact-grid targets of issue 2, and errors exit non-zero.
add_test(NAME lps_eval_exact_grid_4_beacons COMMAND lps-eval resection --beacons 4)
set_tests_properties(lps_eval_exact_grid_4_beacons PROPERTIES
  PASS_REGULAR_EXPRESSION "\"correct_1mm\":196020,.*\"rejected\":0,.*\"wrong_accepted\":0}")
add_test(NAME lps_eval_exact_grid_3_beacons COMMAND lps-eval resection --beacons 3)
set_tests_properties(lps_eval_exact_grid_3_beacons PROPERTIES
  PASS_REGULAR_EXPRESSION "\"wrong_accepted\":0}")
foreach(bad "--beacons;5" "--noise-deg;abc" "--method;foo" "--frob")
  string(REPLACE ";" "_" name "${bad}")
  add_test(NAME lps_eval_rejects${name} COMMAND lps-eval resection ${bad})
  set_tests_properties(lps_eval_rejects${name} PROPERTIES WILL_FAIL TRUE)
endforeach()
