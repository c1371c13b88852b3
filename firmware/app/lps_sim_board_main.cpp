// lps-sim-board: renders checkerboard and ChArUco calibration images through an lps camera model
// (or every camera of a rig, seeing the same board poses), with truth.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/aruco.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "camera/rig_config.hpp"
#include "sim/board_render.hpp"
#include "sim/tilted_mirror_camera.hpp"

namespace {

namespace fs = std::filesystem;
using lps::camera::CameraParams;
using nlohmann::json;

void usage(FILE* to) {
  std::fputs(
      "usage: lps-sim-board --out DIR [--model pinhole|fisheye] [--intrinsics W,H,FX,FY,CX,CY]\n"
      "                     [--distortion K1,K2,...] | [--calibration RIG.yaml [--camera NAME]]\n"
      "                     [--board 9x6] [--square-m 0.04] [--views 15] [--seed 1]\n"
      "                     [--noise-e 6] [--white-e 12000] [--no-noise] [--psf-sigma-px 0.7]\n"
      "                     [--supersample 16] [--max-tilt-deg 40] [--fill 0.25,0.6]\n"
      "                     [--poses TRUTH.json] [--no-images]\n"
      "                     [--board-type chessboard|charuco] [--dictionary DICT_4X4_50]\n"
      "                     [--marker-ratio 0.7] [--partial-views 0]\n"
      "                     [--rig RIG.yaml [--single-views 0]]\n"
      "                     [--mirror-tilt-deg TX,TY [--mirror-camera-focal-px F]]\n"
      "Writes DIR/view_NNN.png (8-bit) and DIR/truth.json: the model parameters, each view's\n"
      "board pose (R_camera_board, rvec, t_camera_board_m) and true inner-corner pixels from the\n"
      "model's project() (docs/calibration.md). --distortion: pinhole k1 k2 p1 p2 [k3 [k4 k5 "
      "k6]],\nfisheye k1..k4. --poses reuses the poses of an earlier truth file (a written "
      "calibration\nchecked against another projector); --no-images writes the truth only. "
      "--no-noise renders\nthe same poses noise-free.\n"
      "--mirror-tilt-deg (ocam only): the camera is tilted by the rotation vector (TX, TY, 0)\n"
      "degrees against the mirror axis (sim/tilted_mirror_camera.hpp), its focal length F pixels\n"
      "(default 0.8 x width: the thesis' 0.056 deg/px at 1280 px).\n",
      to);
}

[[noreturn]] void bad(const std::string& what) {
  std::fprintf(stderr, "lps-sim-board: %s\n", what.c_str());
  usage(stderr);
  std::exit(2);
}

std::vector<double> numbers(const std::string& opt, const std::string& v) {
  std::vector<double> out;
  std::stringstream ss(v);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || *end || !std::isfinite(x))
      bad(opt + " '" + v + "': expected comma-separated numbers");
    out.push_back(x);
  }
  return out;
}

double positive(const std::string& opt, const std::string& v, bool allow_zero = false) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (*end || v.empty() || !(allow_zero ? x >= 0 : x > 0) || !std::isfinite(x))
    bad(opt + " '" + v + "': expected a " + (allow_zero ? "non-negative" : "positive") + " number");
  return x;
}

struct Args {
  std::string model = "pinhole", out, calibration, camera, poses, rig;
  std::string board_type = "chessboard", dictionary = "DICT_4X4_50";
  int single_views = 0;
  std::optional<std::vector<double>> intrinsics, distortion, mirror_tilt_deg;
  double mirror_camera_focal_px = 0;  // 0: 0.8 x width
  lps::sim::BoardSpec board;
  lps::sim::BoardRenderConfig render;
  lps::sim::BoardPoseConfig pose;
  int views = 15;
  std::uint64_t seed = 1;
  bool noise = true, images = true;
};

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "-h" || k == "--help") {
      usage(stdout);
      std::exit(0);
    }
    if (k == "--no-noise") {
      a.noise = false;
      continue;
    }
    if (k == "--no-images") {
      a.images = false;
      continue;
    }
    if (i + 1 >= argc) bad("option " + k + " needs a value");
    const std::string v = argv[++i];
    if (k == "--out") {
      a.out = v;
    } else if (k == "--model") {
      if (v != "pinhole" && v != "fisheye") bad("--model '" + v + "': pinhole or fisheye");
      a.model = v;
    } else if (k == "--intrinsics") {
      a.intrinsics = numbers(k, v);
      if (a.intrinsics->size() != 6) bad("--intrinsics wants W,H,FX,FY,CX,CY");
    } else if (k == "--distortion") {
      a.distortion = numbers(k, v);
    } else if (k == "--calibration") {
      a.calibration = v;
    } else if (k == "--camera") {
      a.camera = v;
    } else if (k == "--board-type") {
      if (v != "chessboard" && v != "charuco")
        bad("--board-type '" + v + "': chessboard or charuco");
      a.board_type = v;
    } else if (k == "--dictionary") {
      a.dictionary = v;
    } else if (k == "--marker-ratio") {
      a.board.marker_ratio = positive(k, v);
      if (a.board.marker_ratio >= 1) bad("--marker-ratio '" + v + "': between 0 and 1");
    } else if (k == "--partial-views") {
      a.pose.partial_views = static_cast<int>(positive(k, v, true));
    } else if (k == "--rig") {
      a.rig = v;
    } else if (k == "--single-views") {
      a.single_views = static_cast<int>(positive(k, v, true));
    } else if (k == "--poses") {
      a.poses = v;
    } else if (k == "--mirror-tilt-deg") {
      a.mirror_tilt_deg = numbers(k, v);
      if (a.mirror_tilt_deg->size() != 2) bad("--mirror-tilt-deg wants TX,TY (degrees)");
    } else if (k == "--mirror-camera-focal-px") {
      a.mirror_camera_focal_px = positive(k, v);
    } else if (k == "--board") {
      const auto x = v.find('x');
      const int c = x == std::string::npos ? 0 : std::atoi(v.substr(0, x).c_str());
      const int r = x == std::string::npos ? 0 : std::atoi(v.substr(x + 1).c_str());
      if (c < 2 || r < 2) bad("--board '" + v + "': expected COLSxROWS inner corners, e.g. 9x6");
      a.board.cols = c;
      a.board.rows = r;
    } else if (k == "--square-m") {
      a.board.square_m = positive(k, v);
    } else if (k == "--views") {
      a.views = static_cast<int>(positive(k, v));
    } else if (k == "--seed") {
      a.seed = std::strtoull(v.c_str(), nullptr, 10);
    } else if (k == "--noise-e") {
      a.render.read_noise_e = positive(k, v, true);
    } else if (k == "--white-e") {
      a.render.white_e = positive(k, v);
    } else if (k == "--psf-sigma-px") {
      a.render.psf_sigma_px = positive(k, v, true);
    } else if (k == "--supersample") {
      a.render.supersample = static_cast<int>(positive(k, v));
    } else if (k == "--max-tilt-deg") {
      a.pose.max_tilt_deg = positive(k, v, true);
    } else if (k == "--fill") {
      const auto f = numbers(k, v);
      if (f.size() != 2 || !(f[0] > 0 && f[0] <= f[1])) bad("--fill wants MIN,MAX, 0 < MIN <= MAX");
      a.pose.min_fill = f[0];
      a.pose.max_fill = f[1];
    } else {
      bad("unknown option '" + k + "'");
    }
  }
  if (a.out.empty()) bad("--out is required");
  if (!a.rig.empty() && a.mirror_tilt_deg) bad("--mirror-tilt-deg is for one camera, not --rig");
  if (!a.rig.empty() && a.pose.partial_views > 0)
    bad("--partial-views is for one camera; --rig renders whole boards (and --single-views)");
  if (a.rig.empty() && a.single_views > 0) bad("--single-views needs --rig");
  if (!a.rig.empty() &&
      (!a.calibration.empty() || a.intrinsics || a.distortion || !a.poses.empty()))
    bad("--rig takes the cameras from the rig file: no --calibration/--intrinsics/--poses");
  if (a.board_type == "charuco") {
    // --board counts squares for ChArUco; the renderer's spec counts inner corners.
    a.board.cols -= 1;
    a.board.rows -= 1;
    if (a.board.cols < 2 || a.board.rows < 2) bad("--board: a ChArUco board needs 3x3 squares");
  }
  if (!a.calibration.empty() && (a.intrinsics || a.distortion))
    bad("give --calibration or --intrinsics/--distortion, not both");
  return a;
}

CameraParams params_from_args(const Args& a) {
  if (!a.calibration.empty()) {
    const auto rig = lps::camera::load_rig_config(a.calibration);
    for (const auto& cam : rig.cameras)
      if (a.camera.empty() || cam.name == a.camera) return cam.params;
    throw std::runtime_error(a.calibration + ": no camera named '" + a.camera + "'");
  }
  // Defaults: a 1456 x 1088 global-shutter sensor behind a 6 mm (pinhole) or 2.7 mm (fisheye)
  // lens, 3.45 um pixels.
  const std::vector<double> in = a.intrinsics.value_or(
      a.model == "pinhole" ? std::vector<double>{1456, 1088, 1740, 1740, 731.3, 540.8}
                           : std::vector<double>{1456, 1088, 560, 560, 729.6, 545.2});
  const auto set = [&](auto& p) {
    p.width = static_cast<int>(in[0]);
    p.height = static_cast<int>(in[1]);
    p.fx = in[2];
    p.fy = in[3];
    p.cx = in[4];
    p.cy = in[5];
  };
  if (a.model == "pinhole") {
    lps::camera::PinholeParams p;
    set(p);
    const std::vector<double> d =
        a.distortion.value_or(std::vector<double>{-0.21, 0.12, 4e-4, -3e-4, -0.03});
    if (d.size() > 8) bad("--distortion: pinhole takes at most 8 terms (k1 k2 p1 p2 k3 k4 k5 k6)");
    for (std::size_t i = 0; i < d.size(); ++i) p.distortion[i] = d[i];
    return p;
  }
  lps::camera::FisheyeParams p;
  set(p);
  const std::vector<double> d =
      a.distortion.value_or(std::vector<double>{0.03, -0.012, 0.004, -6e-4});
  if (d.size() > 4) bad("--distortion: fisheye takes at most 4 terms (k1 k2 k3 k4)");
  for (std::size_t i = 0; i < d.size(); ++i) p.k[i] = d[i];
  return p;
}

json params_json(const CameraParams& params) {
  json j;
  if (const auto* p = std::get_if<lps::camera::PinholeParams>(&params)) {
    j = {{"model", "pinhole"},
         {"intrinsics",
          {{"width", p->width},
           {"height", p->height},
           {"fx", p->fx},
           {"fy", p->fy},
           {"cx", p->cx},
           {"cy", p->cy},
           {"distortion", p->distortion}}}};
  } else if (const auto* f = std::get_if<lps::camera::FisheyeParams>(&params)) {
    j = {{"model", "fisheye"},
         {"intrinsics",
          {{"width", f->width},
           {"height", f->height},
           {"fx", f->fx},
           {"fy", f->fy},
           {"cx", f->cx},
           {"cy", f->cy},
           {"alpha", f->alpha},
           {"k", f->k}}}};
  } else {
    const auto& o = std::get<lps::camera::OcamParams>(params);
    j = {{"model", "ocam"},
         {"intrinsics",
          {{"width", o.width},
           {"height", o.height},
           {"centre_px", {o.centre_px.x(), o.centre_px.y()}},
           {"affine", {o.c, o.d, o.e}},
           {"pol", o.pol},
           {"invpol", o.invpol}}}};
  }
  return j;
}

// cv::aruco's predefined dictionaries by OpenCV's name.
cv::aruco::PREDEFINED_DICTIONARY_NAME dictionary_id(const std::string& name) {
  using D = cv::aruco::PREDEFINED_DICTIONARY_NAME;
  static const std::pair<const char*, D> table[] = {
      {"DICT_4X4_50", D::DICT_4X4_50},
      {"DICT_4X4_100", D::DICT_4X4_100},
      {"DICT_4X4_250", D::DICT_4X4_250},
      {"DICT_4X4_1000", D::DICT_4X4_1000},
      {"DICT_5X5_50", D::DICT_5X5_50},
      {"DICT_5X5_100", D::DICT_5X5_100},
      {"DICT_5X5_250", D::DICT_5X5_250},
      {"DICT_5X5_1000", D::DICT_5X5_1000},
      {"DICT_6X6_50", D::DICT_6X6_50},
      {"DICT_6X6_100", D::DICT_6X6_100},
      {"DICT_6X6_250", D::DICT_6X6_250},
      {"DICT_6X6_1000", D::DICT_6X6_1000},
      {"DICT_7X7_50", D::DICT_7X7_50},
      {"DICT_7X7_100", D::DICT_7X7_100},
      {"DICT_7X7_250", D::DICT_7X7_250},
      {"DICT_7X7_1000", D::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", D::DICT_ARUCO_ORIGINAL}};
  std::string names;
  for (const auto& [n, id] : table) {
    if (name == n) return id;
    names += std::string(names.empty() ? "" : ", ") + n;
  }
  throw std::runtime_error("--dictionary '" + name + "': not one of " + names);
}

// The ChArUco markers of the board from cv::aruco (rotation 0 of each codeword, 1 = white).
void load_markers(const std::string& name, lps::sim::BoardSpec* board) {
  const auto dict = cv::aruco::getPredefinedDictionary(dictionary_id(name));
  const int need = lps::sim::charuco_marker_count(*board);
  if (dict->bytesList.rows < need)
    throw std::runtime_error(
        "--dictionary " + name + " has " + std::to_string(dict->bytesList.rows) + " markers; a " +
        std::to_string(board->cols + 1) + "x" + std::to_string(board->rows + 1) +
        " ChArUco board needs " + std::to_string(need));
  board->marker_bits = dict->markerSize;
  board->markers.clear();
  for (int id = 0; id < need; ++id) {
    const cv::Mat bits =
        cv::aruco::Dictionary::getBitsFromByteList(dict->bytesList.row(id), dict->markerSize);
    std::vector<std::uint8_t> m;
    for (int r = 0; r < bits.rows; ++r)
      for (int c = 0; c < bits.cols; ++c) m.push_back(bits.at<std::uint8_t>(r, c) ? 1 : 0);
    board->markers.push_back(std::move(m));
  }
}

std::string image_name(std::size_t v) {
  char name[32];
  std::snprintf(name, sizeof name, "view_%03zu.png", v);
  return name;
}

std::vector<lps::sim::BoardPose> poses_from_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the poses file");
  const json j = json::parse(in);
  std::vector<lps::sim::BoardPose> poses;
  for (const auto& v : j.at("views")) {
    lps::sim::BoardPose p;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) p.R_camera_board(r, c) = v.at("R_camera_board").at(r).at(c);
      p.t_camera_board_m(r) = v.at("t_camera_board_m").at(r);
    }
    poses.push_back(p);
  }
  return poses;
}

json pose_json(const lps::sim::BoardPose& pose) {
  json view;
  json R = json::array();
  for (int r = 0; r < 3; ++r)
    R.push_back({pose.R_camera_board(r, 0), pose.R_camera_board(r, 1), pose.R_camera_board(r, 2)});
  view["R_camera_board"] = R;
  const Eigen::AngleAxisd aa(pose.R_camera_board);
  const Eigen::Vector3d rvec = aa.angle() * aa.axis();
  view["rvec"] = {rvec.x(), rvec.y(), rvec.z()};
  view["t_camera_board_m"] = {pose.t_camera_board_m.x(), pose.t_camera_board_m.y(),
                              pose.t_camera_board_m.z()};
  return view;
}

// Images DIR/view_NNN.png and DIR/truth.json of one camera.
void write_views(const Args& args, const CameraParams& params,
                 const lps::camera::CameraModel& model,
                 const std::vector<lps::sim::BoardPose>& poses, const fs::path& dir,
                 std::uint64_t noise_seed, const json& extra = json::object()) {
  fs::create_directories(dir);
  json truth = params_json(params);
  truth.update(extra);
  truth["board"] = {{"type", args.board_type},
                    {"cols", args.board.cols},
                    {"rows", args.board.rows},
                    {"square_m", args.board.square_m},
                    {"margin_squares", args.board.margin_squares}};
  if (args.board_type == "charuco") {
    truth["board"]["squares"] = {args.board.cols + 1, args.board.rows + 1};
    truth["board"]["marker_ratio"] = args.board.marker_ratio;
    truth["board"]["marker_m"] = args.board.marker_ratio * args.board.square_m;
    truth["board"]["dictionary"] = args.dictionary;
  }
  truth["render"] = {{"supersample", args.render.supersample},
                     {"psf_sigma_px", args.render.psf_sigma_px},
                     {"white_e", args.render.white_e},
                     {"white_dn", args.render.white_dn},
                     {"black_reflectance", args.render.black_reflectance},
                     {"background_reflectance", args.render.background_reflectance},
                     {"read_noise_e", args.render.read_noise_e},
                     {"photon_noise", args.render.photon_noise},
                     {"noise", args.noise}};
  truth["seed"] = args.seed;
  truth["views"] = json::array();
  for (std::size_t v = 0; v < poses.size(); ++v) {
    const auto& pose = poses[v];
    json view = pose_json(pose);
    if (args.images) view["image"] = image_name(v);
    const auto corners = lps::sim::project_corners(model, args.board, pose);
    if (corners) {
      json c = json::array();
      for (const auto& p : *corners) c.push_back({p.x(), p.y()});
      view["corners_px"] = c;
    }
    if (args.board_type == "charuco") {
      // The ChArUco corners inside the image (a partial view has fewer), with their ids.
      json ids = json::array(), px = json::array();
      const auto pts = lps::sim::board_corners(args.board);
      for (std::size_t k = 0; k < pts.size(); ++k) {
        lps::camera::Vec2 uv;
        const lps::camera::Vec3 pc = pose.R_camera_board * pts[k] + pose.t_camera_board_m;
        if (model.project(pc, &uv) && uv.x() >= -0.5 && uv.y() >= -0.5 &&
            uv.x() <= model.width() - 0.5 && uv.y() <= model.height() - 0.5) {
          ids.push_back(k);
          px.push_back({uv.x(), uv.y()});
        }
      }
      view["charuco_ids"] = ids;
      view["charuco_px"] = px;
    }
    truth["views"].push_back(view);
  }
  if (args.images) {
    // Views are independent (each draws its own noise stream), so they render in parallel.
    std::atomic<std::size_t> next{0};
    std::vector<std::string> errors(poses.size());
    const auto worker = [&] {
      for (std::size_t v; (v = next++) < poses.size();) {
        try {
          const auto radiance =
              lps::sim::render_board_radiance(model, args.board, poses[v], args.render);
          auto pixels =
              lps::sim::expose_board_image(radiance, args.render, args.noise, noise_seed + v + 1);
          const cv::Mat image(model.height(), model.width(), CV_8UC1, pixels.data());
          const fs::path path = dir / image_name(v);
          if (!cv::imwrite(path.string(), image)) errors[v] = path.string() + ": cannot write";
        } catch (const std::exception& e) {
          errors[v] = e.what();
        }
      }
    };
    std::vector<std::thread> threads;
    const unsigned n = std::max(1u, std::min(std::thread::hardware_concurrency(), 8u));
    for (unsigned t = 0; t < n; ++t) threads.emplace_back(worker);
    for (auto& t : threads) t.join();
    for (const auto& e : errors)
      if (!e.empty()) throw std::runtime_error(e);
  }
  const fs::path truth_path = dir / "truth.json";
  std::ofstream out(truth_path, std::ios::binary | std::ios::trunc);
  out << truth.dump(1) << '\n';
  out.close();
  if (!out) throw std::runtime_error(truth_path.string() + ": write failed");
}

json transform_json(const lps::camera::Mat3& R, const lps::camera::Vec3& t, const std::string& to,
                    const std::string& from) {
  json Rj = json::array();
  for (int r = 0; r < 3; ++r) Rj.push_back({R(r, 0), R(r, 1), R(r, 2)});
  const Eigen::AngleAxisd aa(R);
  const Eigen::Vector3d rvec = aa.angle() * aa.axis();
  return {{"R_" + to + "_" + from, Rj},
          {"rvec", {rvec.x(), rvec.y(), rvec.z()}},
          {"t_" + to + "_" + from + "_m", {t.x(), t.y(), t.z()}}};
}

// --rig: the same board poses through every camera of the rig. Shared views are seen whole by
// every camera; single views of camera c are seen whole by c and not at all by the others.
int run_rig(const Args& args) {
  using lps::camera::Mat3;
  using lps::camera::Vec3;
  const auto rig = lps::camera::load_rig_config(args.rig);
  const std::size_t nc = rig.cameras.size();
  if (nc < 2) throw std::runtime_error(args.rig + ": a rig needs at least two cameras");
  std::vector<std::unique_ptr<lps::camera::CameraModel>> models;
  for (const auto& c : rig.cameras) models.push_back(lps::camera::make_camera(c.params));
  // T_c_body for every camera; a pose of the board in camera 0 maps to camera c through it.
  const auto to_camera = [&](std::size_t c, const lps::sim::BoardPose& in0) {
    const auto& c0 = rig.cameras[0];
    const auto& cc = rig.cameras[c];
    const Mat3 R_body_board = c0.R_body_camera * in0.R_camera_board;
    const Vec3 t_body_board = c0.R_body_camera * in0.t_camera_board_m + c0.t_body_camera_m;
    lps::sim::BoardPose p;
    p.R_camera_board = cc.R_body_camera.transpose() * R_body_board;
    p.t_camera_board_m = cc.R_body_camera.transpose() * (t_body_board - cc.t_body_camera_m);
    return p;
  };
  const auto to_zero = [&](std::size_t c, const lps::sim::BoardPose& inc) {
    const auto& c0 = rig.cameras[0];
    const auto& cc = rig.cameras[c];
    const Mat3 R_body_board = cc.R_body_camera * inc.R_camera_board;
    const Vec3 t_body_board = cc.R_body_camera * inc.t_camera_board_m + cc.t_body_camera_m;
    lps::sim::BoardPose p;
    p.R_camera_board = c0.R_body_camera.transpose() * R_body_board;
    p.t_camera_board_m = c0.R_body_camera.transpose() * (t_body_board - c0.t_body_camera_m);
    return p;
  };
  std::vector<lps::sim::BoardPose> poses0;  // in camera 0
  std::vector<std::vector<std::string>> seen_by;
  std::uint64_t seed = args.seed * 7919;
  constexpr int kTries = 20000;
  const auto draw = [&](std::size_t from, bool shared) {
    for (int t = 0; t < kTries; ++t) {
      lps::sim::BoardPoseConfig pc = args.pose;
      pc.partial_views = 0;
      pc.max_tries = 50;
      std::vector<lps::sim::BoardPose> one;
      try {
        one = lps::sim::random_board_poses(*models[from], args.board, 1, ++seed, pc);
      } catch (const std::runtime_error&) {
        continue;
      }
      const auto p0 = to_zero(from, one[0]);
      bool ok = true;
      for (std::size_t c = 0; c < nc && ok; ++c) {
        if (c == from) continue;
        const auto pc_pose = to_camera(c, p0);
        ok = shared ? lps::sim::board_inside(*models[c], args.board, pc_pose)
                    : lps::sim::board_outside(*models[c], args.board, pc_pose);
      }
      if (!ok) continue;
      poses0.push_back(p0);
      std::vector<std::string> names;
      for (std::size_t c = 0; c < nc; ++c)
        if (shared || c == from) names.push_back(rig.cameras[c].name);
      seen_by.push_back(names);
      return;
    }
    throw std::runtime_error(
        "--rig: no board pose " +
        std::string(shared ? "seen whole by every camera"
                           : "seen by camera " + rig.cameras[from].name + " only") +
        " in " + std::to_string(kTries) + " tries; check the extrinsics, or a smaller --fill");
  };
  for (int v = 0; v < args.views; ++v) draw(0, true);
  for (std::size_t c = 0; c < nc; ++c)
    for (int v = 0; v < args.single_views; ++v) draw(c, false);

  json rt;
  rt["rig"] = args.rig;
  rt["reference"] = rig.cameras[0].name;
  rt["cameras"] = json::array();
  for (std::size_t c = 0; c < nc; ++c) {
    const auto& cc = rig.cameras[c];
    const auto& c0 = rig.cameras[0];
    json cj = {{"name", cc.name}};
    cj["body"] = transform_json(cc.R_body_camera, cc.t_body_camera_m, "body", "camera");
    // T_c_0: camera 0's points in camera c.
    const Mat3 R_c_0 = cc.R_body_camera.transpose() * c0.R_body_camera;
    const Vec3 t_c_0 = cc.R_body_camera.transpose() * (c0.t_body_camera_m - cc.t_body_camera_m);
    cj["from_reference"] = transform_json(R_c_0, t_c_0, "camera", "reference");
    rt["cameras"].push_back(cj);
  }
  rt["views"] = json::array();
  for (std::size_t v = 0; v < poses0.size(); ++v)
    rt["views"].push_back({{"image", image_name(v)}, {"seen_by", seen_by[v]}});
  for (std::size_t c = 0; c < nc; ++c) {
    std::vector<lps::sim::BoardPose> poses;
    for (const auto& p0 : poses0) poses.push_back(to_camera(c, p0));
    write_views(args, rig.cameras[c].params, *models[c], poses,
                fs::path(args.out) / rig.cameras[c].name,
                (args.seed * 1000003ull + 7777 * (c + 1)) * 131ull);
  }
  const fs::path path = fs::path(args.out) / "rig_truth.json";
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << rt.dump(1) << '\n';
  out.close();
  if (!out) throw std::runtime_error(path.string() + ": write failed");
  std::fprintf(stderr, "lps-sim-board: %zu cameras, %d shared + %zu single views written to %s\n",
               nc, args.views, nc * static_cast<std::size_t>(args.single_views), args.out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args = parse(argc, argv);
  try {
    if (args.board_type == "charuco") load_markers(args.dictionary, &args.board);
    if (!args.rig.empty()) return run_rig(args);
    const CameraParams params = params_from_args(args);
    std::unique_ptr<lps::camera::CameraModel> model;
    json tilt_json;
    if (args.mirror_tilt_deg) {
      const auto* o = std::get_if<lps::camera::OcamParams>(&params);
      if (o == nullptr) bad("--mirror-tilt-deg needs an ocam camera (--calibration RIG.yaml)");
      const double deg = 3.14159265358979323846 / 180;
      const lps::camera::Vec3 tilt((*args.mirror_tilt_deg)[0] * deg,
                                   (*args.mirror_tilt_deg)[1] * deg, 0);
      const double f =
          args.mirror_camera_focal_px > 0 ? args.mirror_camera_focal_px : 0.8 * o->width;
      model = std::make_unique<lps::sim::TiltedMirrorCamera>(*o, tilt, f);
      tilt_json = {{"tilt_deg", *args.mirror_tilt_deg}, {"camera_focal_px", f}};
    } else {
      model = lps::camera::make_camera(params);
    }
    const auto poses =
        args.poses.empty()
            ? lps::sim::random_board_poses(*model, args.board, args.views, args.seed, args.pose)
            : poses_from_file(args.poses);
    json extra = json::object();
    if (!tilt_json.is_null()) extra["mirror_tilt"] = tilt_json;
    write_views(args, params, *model, poses, args.out, args.seed * 1000003ull, extra);
    std::fprintf(stderr, "lps-sim-board: %zu views of a %dx%d %s written to %s\n", poses.size(),
                 args.board.cols, args.board.rows,
                 args.board_type == "charuco" ? "ChArUco board (inner corners)" : "board",
                 args.out.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lps-sim-board: %s\n", e.what());
    return 1;
  }
}
