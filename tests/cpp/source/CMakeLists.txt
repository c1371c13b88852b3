# Tests of lps::source: replay format/reader/writer, pixel formats, sensor modes, subdev crop, and
# the libcamera backend's "no camera" behaviour when it is built.
set(_source_tests replay_test.cpp replay_seed_test.cpp pixel_formats_test.cpp sensor_modes_test.cpp
                  subdev_crop_test.cpp)
if(LPS_WITH_HARDWARE)
  list(APPEND _source_tests libcamera_source_test.cpp)
endif()
lps_add_test(test_source SOURCES ${_source_tests} LIBS lps_source)
# The producer-thread source over the real synthetic camera.
lps_add_test(test_threaded_source SOURCES threaded_source_test.cpp LIBS lps_source lps_sim)

if(LPS_WITH_HARDWARE)
  # lps-camera-info: a clear answer with or without a camera, and bad options named.
  add_test(NAME lps_camera_info.list COMMAND lps-camera-info)
  set_tests_properties(lps_camera_info.list PROPERTIES
                       PASS_REGULAR_EXPRESSION "no cameras found \\(libcamera enumerated none|modes: ")
  add_test(NAME lps_camera_info.capture_without_camera
           COMMAND lps-camera-info --capture 3 --camera "platform/vimc.0 Sensor B"
                   --mode 1920x1080:8)
  set_tests_properties(lps_camera_info.capture_without_camera PROPERTIES
                       PASS_REGULAR_EXPRESSION "no cameras found \\(looked for camera 'platform/vimc.0 Sensor B'|\"frames\": 3,")
  add_test(NAME lps_camera_info.bad_option COMMAND lps-camera-info --bogus 1)
  set_tests_properties(lps_camera_info.bad_option PROPERTIES
                       PASS_REGULAR_EXPRESSION "unknown option --bogus")
endif()
