// The observation-log reader (strict) and the rig writer (round trip through the rig loader).
#include "calib/observation_log.hpp"

#include <sstream>

#include <gtest/gtest.h>

#include "calib/rig_writer.hpp"

namespace lps::calib {
namespace {

const char* kHeader =
    R"({"type":"header","format":"lps-observations","version":1,"config":"/x.yaml","cameras":["front"],"sensor":"1456x1088"})";

std::string expect_error(const std::string& text) {
  std::istringstream in(text);
  try {
    read_observation_log(in, "log.jsonl");
  } catch (const CalibError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error for " << text;
  return "";
}

TEST(ObservationLog, ReadsHeaderObservationsAndEpochs) {
  std::istringstream in(
      std::string(kHeader) + "\n" +
      R"({"type":"observation","t_ns":100,"camera":"front","id":5,"x":812.3,"y":540.2,"sigma_px":0.05})"
      "\n"
      R"({"type":"epoch","t_ns":120,"utc_ns":1,"integrity":"validated","beacons":5,"position_m":[1,2,3],"rpy_deg":[0,0,90]})"
      "\n");
  const auto log = read_observation_log(in, "log.jsonl");
  EXPECT_EQ(log.config, "/x.yaml");
  ASSERT_EQ(log.observations.size(), 1u);
  EXPECT_EQ(log.observations[0].id, 5u);
  EXPECT_DOUBLE_EQ(log.observations[0].x, 812.3);
  ASSERT_EQ(log.epochs.size(), 1u);
  EXPECT_DOUBLE_EQ(log.epochs[0].rpy_deg.z(), 90);
}

TEST(ObservationLog, RejectsBadInputNamingTheLine) {
  EXPECT_NE(expect_error("").find("no lps-observations header"), std::string::npos);
  EXPECT_NE(expect_error(R"({"type":"observation"})").find("log.jsonl:1"), std::string::npos);
  EXPECT_NE(expect_error(std::string(kHeader) + "\nnot json\n").find("log.jsonl:2"),
            std::string::npos);
  EXPECT_NE(expect_error(std::string(kHeader) + "\n" + R"({"type":"observation","t_ns":1})")
                .find("camera"),
            std::string::npos);
  EXPECT_NE(expect_error(std::string(kHeader) + "\n" + R"({"type":"frobnicate"})").find("unknown"),
            std::string::npos);
}

camera::RigConfig one_camera_rig() {
  camera::RigConfig rig;
  camera::CameraConfig c;
  c.name = "front";
  camera::PinholeParams p;
  p.width = 1456;
  p.height = 1088;
  p.fx = 811.6000000000001;
  p.fy = 811.6;
  p.cx = 727.5;
  p.cy = 543.5;
  p.distortion[0] = -0.0123456789;
  c.params = p;
  c.R_body_camera << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  c.t_body_camera_m = camera::Vec3(1.0, 0, 2.5);
  c.pixel_sigma_px = 0.07;
  rig.cameras.push_back(c);
  return rig;
}

TEST(ObservationLog, UnknownBeaconOrCameraIsAnErrorWithAHint) {
  const map::BeaconMap m({52, 5, 0}, {{1, "B1", geo::Vec3(10, 0, 2), geo::Vec3::Zero()}});
  auto resolve = [&](const std::string& line) -> std::string {
    std::istringstream in(std::string(kHeader) + "\n" + line + "\n");
    const auto log = read_observation_log(in, "log.jsonl");
    std::vector<FieldObservation> obs;
    std::vector<FieldEpoch> epochs;
    try {
      resolve_log(log, one_camera_rig(), m, &obs, &epochs);
    } catch (const CalibError& e) {
      return e.what();
    }
    return "";
  };
  const std::string unknown_id = resolve(
      R"({"type":"observation","t_ns":1,"camera":"front","id":7,"x":1,"y":1,"sigma_px":0.05})");
  EXPECT_NE(unknown_id.find("beacon IDs 7"), std::string::npos) << unknown_id;
  EXPECT_NE(unknown_id.find("hint"), std::string::npos);
  const std::string unknown_cam = resolve(
      R"({"type":"observation","t_ns":1,"camera":"left","id":1,"x":1,"y":1,"sigma_px":0.05})");
  EXPECT_NE(unknown_cam.find("camera 'left'"), std::string::npos) << unknown_cam;
  EXPECT_EQ(
      resolve(
          R"({"type":"observation","t_ns":1,"camera":"front","id":1,"x":1,"y":1,"sigma_px":0.05})"),
      "");
}

TEST(RigWriter, RoundTripsThroughTheRigLoader) {
  const auto rig = one_camera_rig();
  const std::string text = format_rig_yaml(rig, "a comment\nand another");
  const auto back = camera::parse_rig_config_text(text, "refined.yaml", ".");
  ASSERT_EQ(back.cameras.size(), 1u);
  const auto& a = std::get<camera::PinholeParams>(rig.cameras[0].params);
  const auto& b = std::get<camera::PinholeParams>(back.cameras[0].params);
  EXPECT_EQ(a.fx, b.fx);
  EXPECT_EQ(a.distortion, b.distortion);
  EXPECT_EQ(rig.cameras[0].R_body_camera, back.cameras[0].R_body_camera);
  EXPECT_EQ(rig.cameras[0].t_body_camera_m, back.cameras[0].t_body_camera_m);
  EXPECT_EQ(rig.cameras[0].pixel_sigma_px, back.cameras[0].pixel_sigma_px);
}

}  // namespace
}  // namespace lps::calib
