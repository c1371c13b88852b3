// lps-sim-board: renders checkerboard calibration images through an lps camera model, with truth.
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
  std::string model = "pinhole", out, calibration, camera, poses;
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

}  // namespace

int main(int argc, char** argv) {
  const Args args = parse(argc, argv);
  try {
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
    fs::create_directories(args.out);
    json truth = params_json(params);
    if (!tilt_json.is_null()) truth["mirror_tilt"] = tilt_json;
    truth["board"] = {{"cols", args.board.cols},
                      {"rows", args.board.rows},
                      {"square_m", args.board.square_m},
                      {"margin_squares", args.board.margin_squares}};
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
      json view;
      if (args.images) view["image"] = image_name(v);
      json R = json::array();
      for (int r = 0; r < 3; ++r)
        R.push_back(
            {pose.R_camera_board(r, 0), pose.R_camera_board(r, 1), pose.R_camera_board(r, 2)});
      view["R_camera_board"] = R;
      const Eigen::AngleAxisd aa(pose.R_camera_board);
      const Eigen::Vector3d rvec = aa.angle() * aa.axis();
      view["rvec"] = {rvec.x(), rvec.y(), rvec.z()};
      view["t_camera_board_m"] = {pose.t_camera_board_m.x(), pose.t_camera_board_m.y(),
                                  pose.t_camera_board_m.z()};
      const auto corners = lps::sim::project_corners(*model, args.board, pose);
      if (corners) {
        json c = json::array();
        for (const auto& p : *corners) c.push_back({p.x(), p.y()});
        view["corners_px"] = c;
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
                lps::sim::render_board_radiance(*model, args.board, poses[v], args.render);
            auto pixels = lps::sim::expose_board_image(radiance, args.render, args.noise,
                                                       args.seed * 1000003ull + v + 1);
            const cv::Mat image(model->height(), model->width(), CV_8UC1, pixels.data());
            const fs::path path = fs::path(args.out) / image_name(v);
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
    const fs::path truth_path = fs::path(args.out) / "truth.json";
    std::ofstream out(truth_path, std::ios::binary | std::ios::trunc);
    out << truth.dump(1) << '\n';
    out.close();
    if (!out) throw std::runtime_error(truth_path.string() + ": write failed");
    std::fprintf(stderr, "lps-sim-board: %zu views of a %dx%d board written to %s\n", poses.size(),
                 args.board.cols, args.board.rows, args.out.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lps-sim-board: %s\n", e.what());
    return 1;
  }
}
