# Tests of lps::drift::DriftMonitor on a synthetic residual stream: a true mount rotation is
# flagged and estimated, noise is not flagged, the flag clears, one camera is not observable.
lps_add_test(test_drift SOURCES drift_monitor_test.cpp LIBS lps_drift lps_test_alloc_counter)
