# libFuzzer targets (clang only): every target is named fuzz_<corpus> and seeds from corpus/<corpus>/.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "LPS_FUZZ needs clang (CXX=clang++)")
endif()

function(lps_add_fuzzer name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endfunction()

lps_add_fuzzer(fuzz_resect_json fuzz_resect_json.cpp)
target_link_libraries(fuzz_resect_json PRIVATE lps_tools)

lps_add_fuzzer(fuzz_beacond_config fuzz_beacond_config.cpp)
target_link_libraries(fuzz_beacond_config PRIVATE lps_beacond)

# The reader's sources are compiled into the target (not taken from lps_source) so that libFuzzer
# instruments them for coverage.
set(_replay_src ${PROJECT_SOURCE_DIR}/firmware/src/source)
lps_add_fuzzer(fuzz_replay_reader fuzz_replay_reader.cpp ${_replay_src}/replay_format.cpp
               ${_replay_src}/replay_source.cpp)
target_include_directories(fuzz_replay_reader PRIVATE ${PROJECT_SOURCE_DIR}/firmware/src)
target_compile_definitions(fuzz_replay_reader PRIVATE FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION)
target_link_libraries(fuzz_replay_reader PRIVATE lps_warnings)

# Camera calibration readers, compiled in for coverage (OpenCV files are not part of the fuzzed
# surface: opencv_calibration.cpp is built without OpenCV and rejects them).
set(_camera_src ${PROJECT_SOURCE_DIR}/firmware/src/camera)
pkg_check_modules(LPS_FUZZ_YAMLCPP REQUIRED IMPORTED_TARGET yaml-cpp)
lps_add_fuzzer(fuzz_ocam_calib fuzz_ocam_calib.cpp ${_camera_src}/ocam_calib_file.cpp
               ${_camera_src}/ocam.cpp)
target_include_directories(fuzz_ocam_calib PRIVATE ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(fuzz_ocam_calib PRIVATE Eigen3::Eigen lps_warnings)
lps_add_fuzzer(fuzz_rig_config fuzz_rig_config.cpp ${_camera_src}/rig_config.cpp
               ${_camera_src}/rig.cpp ${_camera_src}/pinhole.cpp ${_camera_src}/fisheye.cpp
               ${_camera_src}/ocam.cpp ${_camera_src}/ocam_calib_file.cpp
               ${_camera_src}/opencv_calibration.cpp)
target_include_directories(fuzz_rig_config PRIVATE ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(fuzz_rig_config PRIVATE lps_resect PkgConfig::LPS_FUZZ_YAMLCPP lps_warnings)

# The simulator's scenario loader (tests/scenarios/ seed it), compiled in for coverage.
set(_sim_src ${PROJECT_SOURCE_DIR}/firmware/src/sim)
lps_add_fuzzer(fuzz_scenario fuzz_scenario.cpp ${_sim_src}/scenario.cpp
               ${_sim_src}/camera_factory.cpp)
target_include_directories(fuzz_scenario PRIVATE ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(fuzz_scenario PRIVATE lps_camera lps_codebook lps_resect
                                            PkgConfig::LPS_FUZZ_YAMLCPP lps_warnings)

# lpsd's sentence parser and maintenance protocol, compiled in for coverage.
set(_protocol_src ${PROJECT_SOURCE_DIR}/firmware/src/protocol)
lps_add_fuzzer(fuzz_sentence_parser fuzz_sentence_parser.cpp ${_protocol_src}/sentence_parser.cpp
               ${_protocol_src}/sha256.cpp ${_protocol_src}/file_store.cpp
               ${_protocol_src}/maintenance.cpp ${_protocol_src}/binary_frame.cpp
               ${PROJECT_SOURCE_DIR}/firmware/src/nmea/sentence_writer.cpp)
target_include_directories(fuzz_sentence_parser PRIVATE ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(fuzz_sentence_parser PRIVATE lps_warnings)

# lpsd's configuration loader (firmware/config/default.yaml seeds it), compiled in for coverage;
# the rig section goes through the camera sources as in fuzz_rig_config.
lps_add_fuzzer(fuzz_lpsd_config fuzz_lpsd_config.cpp
               ${PROJECT_SOURCE_DIR}/firmware/src/lpsd/config.cpp ${_camera_src}/rig_config.cpp
               ${_camera_src}/rig.cpp ${_camera_src}/pinhole.cpp ${_camera_src}/fisheye.cpp
               ${_camera_src}/ocam.cpp ${_camera_src}/ocam_calib_file.cpp
               ${_camera_src}/opencv_calibration.cpp)
target_include_directories(fuzz_lpsd_config PRIVATE ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(fuzz_lpsd_config PRIVATE lps_nmea lps_filter lps_resect lps_serial lps_drift
                                               lps_config PkgConfig::LPS_FUZZ_YAMLCPP lps_warnings)
