# lps::sim: the synthetic camera (scenario loader, photometry, scene, sensor) behind FrameSource.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LPS_SIM_YAMLCPP REQUIRED IMPORTED_TARGET yaml-cpp)

add_library(lps_sim STATIC
  scenario.cpp
  camera_factory.cpp
  photometry.cpp
  noise.cpp
  trajectory.cpp
  synthetic_camera.cpp
  truth_json.cpp
  board_render.cpp
  tilted_mirror_camera.cpp)
target_include_directories(lps_sim PUBLIC ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(lps_sim PUBLIC lps_camera lps_codebook lps_resect Eigen3::Eigen
                              PRIVATE lps_config PkgConfig::LPS_SIM_YAMLCPP nlohmann_json::nlohmann_json
                                      lps_warnings)
