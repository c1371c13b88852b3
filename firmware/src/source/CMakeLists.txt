# lps::source: frame sources (replay reader/writer, the libcamera backend) and their pure helpers.
add_library(lps_source STATIC
  replay_format.cpp replay_writer.cpp replay_source.cpp
  pixel_formats.cpp sensor_modes.cpp subdev_crop.cpp threaded_source.cpp)
target_include_directories(lps_source PUBLIC ${PROJECT_SOURCE_DIR}/firmware/src)
find_package(Threads REQUIRED)
target_link_libraries(lps_source PUBLIC Threads::Threads PRIVATE lps_warnings)

# The libcamera backend: libcamera_source.cpp is the one file that includes libcamera headers.
if(LPS_WITH_HARDWARE)
  pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
  target_sources(lps_source PRIVATE libcamera_source.cpp)
  target_include_directories(lps_source SYSTEM PRIVATE ${LIBCAMERA_INCLUDE_DIRS})
  target_link_libraries(lps_source PRIVATE PkgConfig::LIBCAMERA)
  target_compile_definitions(lps_source PUBLIC LPS_HAVE_LIBCAMERA=1)
endif()
