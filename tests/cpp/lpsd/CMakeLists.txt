# Tests of lpsd's parts: the beacon map loader, the configuration loader, the serial link (a real
# pty), and the pipeline on the default scenario (accuracy against the simulator's truth, integrity
# states, no allocation per frame).
lps_add_test(test_lpsd SOURCES map_test.cpp config_test.cpp serial_link_test.cpp pipeline_test.cpp
             LIBS lps_lpsd lps_map lps_serial lps_sim lps_test_alloc_counter)
