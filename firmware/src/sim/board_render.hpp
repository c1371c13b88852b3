// Checkerboard calibration images through any camera model: board poses, rendering, truth.
//
// Method: every pixel corner (u - 0.5, v - 0.5) is unprojected through the camera model and
// intersected with the board plane, giving board coordinates on a (W+1) x (H+1) grid. A pixel
// whose four corners fall in the same square (and all on the board or all off it) is that
// square's colour; any other pixel is supersampled at the n points of a Fibonacci lattice
// (n the largest Fibonacci number <= s^2: low discrepancy in every edge direction, so an
// axis-aligned edge is not quantised to 1/s) whose board coordinates are interpolated
// bilinearly between the pixel's corners (the pixel-to-plane map is a homography plus
// smooth distortion: the interpolation error is ~1e-4 px at 1 px scale). The radiance image is
// blurred by a Gaussian PSF, turned into electrons, and photon (Poisson) and read (Gaussian)
// noise are drawn before quantising to 8 bits.
// Board frame (OpenCV's object points): origin at the first inner corner, x along a row of
// `cols` inner corners, y along the `rows` rows, z completing a right-handed frame (into the
// board, away from a camera that sees its printed face). Inner corner (i, j) is at
// (i s, j s, 0) and is index j * cols + i, the order of cv::findChessboardCorners.
// ChArUco (pattern charuco): the same chessboard of (cols + 1) x (rows + 1) squares with an ArUco
// marker centred in every white square, OpenCV's layout (CharucoBoard, OpenCV >= 4.7, not the
// legacy pattern): square (x, y) counted from the top-left one (our cell (x - 1, y - 1)) is black
// when x and y have the same parity, the white squares carry markers 0, 1, 2, ... in row-major
// order, each marker_ratio x square_m wide with a one-cell black border around its bits (bit 1
// white), bit row r along board y, column c along board x. ChArUco corner id = inner-corner index.
// The marker bits are given by the caller (the app takes them from cv::aruco), so this library
// needs no OpenCV. A pixel is uniform when its four corners lie in one convex region (a square,
// a marker cell, or one of the eight rectangles of the white ring around a marker).
// Outputs: 8-bit images (row-major, width x height) and the true corner pixels from project().
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "camera/camera_model.hpp"

namespace lps::sim {

struct BoardSpec {
  int cols = 9;            // inner corners along a row (OpenCV patternSize.width)
  int rows = 6;            // inner corners along a column (patternSize.height)
  double square_m = 0.04;  // side of one square
  int margin_squares = 1;  // white border around the squares, whole squares
  // ChArUco when marker_bits > 0: markers[id] holds marker_bits^2 bits row-major (1 = white).
  int marker_bits = 0;
  double marker_ratio = 0.7;  // marker side / square side
  std::vector<std::vector<std::uint8_t>> markers;
};

// Number of markers a ChArUco board of this size carries (its white squares).
int charuco_marker_count(const BoardSpec& board);

struct BoardPose {
  camera::Mat3 R_camera_board = camera::Mat3::Identity();
  camera::Vec3 t_camera_board_m = camera::Vec3::Zero();
};

struct BoardRenderConfig {
  int supersample = 16;       // s: ~s^2 samples in a pixel straddling an edge
  double psf_sigma_px = 0.7;  // Gaussian blur; 0 = none
  double white_e = 12000;     // electrons of a white square (reflectance 1)
  double black_reflectance = 0.06;
  double background_reflectance = 0.35;  // what lies behind / around the board
  double read_noise_e = 6;               // Gaussian read noise, electrons rms
  bool photon_noise = true;              // Poisson noise of the signal
  double white_dn = 220;                 // 8-bit value of white_e (headroom below 255)
};

struct BoardPoseConfig {
  double min_fill = 0.25, max_fill = 0.6;  // board width / image width, ideal pinhole scale
  double max_tilt_deg = 40;                // tilt of the board plane away from the image plane
  double max_roll_deg = 20;                // rotation about the optical axis
  int max_tries = 2000;                    // per pose, before giving up
  // The last partial_views poses put the board partly out of the frame: between
  // min_visible and max_visible of the inner corners inside the image (2 px clear).
  int partial_views = 0;
  double min_visible = 0.35, max_visible = 0.85;
};

// Fraction of the inner corners that project inside the image, `clear_px` from its edges.
double visible_corner_fraction(const camera::CameraModel& model, const BoardSpec& board,
                               const BoardPose& pose, double clear_px = 2);

// True when the whole sheet (squares and margin) projects inside the image, `clear_px` clear,
// with its printed face towards the camera. board_outside: no point of the sheet's outline and
// no inner corner projects inside the image (a view this camera does not see).
bool board_inside(const camera::CameraModel& model, const BoardSpec& board, const BoardPose& pose,
                  double clear_px = 2);
bool board_outside(const camera::CameraModel& model, const BoardSpec& board, const BoardPose& pose);

// The board's inner corners in the board frame, index j * cols + i.
std::vector<camera::Vec3> board_corners(const BoardSpec& board);

// Pixels of the inner corners through the model; nullopt if any does not project.
std::optional<std::vector<camera::Vec2>> project_corners(const camera::CameraModel& model,
                                                         const BoardSpec& board,
                                                         const BoardPose& pose);

// `count` seeded random poses whose whole board (margin included) is inside the image,
// spread over the image (the target pixel of each is drawn uniformly). Throws
// std::runtime_error when no pose fits (board too big for the field of view).
std::vector<BoardPose> random_board_poses(const camera::CameraModel& model, const BoardSpec& board,
                                          int count, std::uint64_t seed,
                                          const BoardPoseConfig& config = {});

// The noise-free radiance image, reflectance in [0, 1] per pixel (row-major, blurred).
std::vector<float> render_board_radiance(const camera::CameraModel& model, const BoardSpec& board,
                                         const BoardPose& pose, const BoardRenderConfig& config);

// Electrons, noise (seeded; noise off when `noise` is false) and 8-bit quantisation.
std::vector<std::uint8_t> expose_board_image(const std::vector<float>& radiance,
                                             const BoardRenderConfig& config, bool noise,
                                             std::uint64_t seed);

}  // namespace lps::sim
