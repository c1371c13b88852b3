// Checkerboard calibration images: pose generator, supersampled renderer, sensor
// (board_render.hpp).
#include "sim/board_render.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Geometry>

#include "sim/noise.hpp"

namespace lps::sim {

namespace {

using camera::Mat3;
using camera::Vec2;
using camera::Vec3;

constexpr double kPi = 3.14159265358979323846;

// Board-plane coordinates (x, y) of a camera ray; false when the ray misses the plane.
bool ray_to_board(const BoardPose& pose, const Vec3& ray, Vec2* xy) {
  const Vec3 n = pose.R_camera_board.col(2);
  const double den = n.dot(ray);
  if (std::abs(den) < 1e-12) return false;
  const double lambda = n.dot(pose.t_camera_board_m) / den;
  if (!(lambda > 0)) return false;
  const Vec3 b = pose.R_camera_board.transpose() * (lambda * ray - pose.t_camera_board_m);
  *xy = b.head<2>();
  return true;
}

struct Cell {
  long a = 0, b = 0;  // the square; first inner corner at the origin, so square (0, 0) is [0, s)
  int sub = 0;        // ChArUco: the region inside a white square (0 for a plain square)
  bool operator==(const Cell&) const = default;
};

bool on_board(const BoardSpec& board, long a, long b) {
  return a >= -1 && a <= board.cols - 1 && b >= -1 && b <= board.rows - 1;
}

bool black_square(long a, long b) { return (a + b) % 2 == 0; }  // square (-1, -1) is black

// ChArUco marker id of white square (a, b): row-major order over the white squares. Square
// (x, y) = (a + 1, b + 1) is white when x + y is odd: an even row has sx / 2 of them, an odd
// row (sx + 1) / 2.
int marker_id(const BoardSpec& board, long a, long b) {
  const long sx = board.cols + 1, x = a + 1, y = b + 1;
  const long even_rows = (y + 1) / 2, odd_rows = y / 2;
  const long in_row = y % 2 == 0 ? x / 2 : (x + 1) / 2;
  return static_cast<int>(even_rows * (sx / 2) + odd_rows * ((sx + 1) / 2) + in_row);
}

Cell cell_of(const BoardSpec& board, const Vec2& xy) {
  const double s = board.square_m;
  Cell c{static_cast<long>(std::floor(xy.x() / s)), static_cast<long>(std::floor(xy.y() / s)), 0};
  if (board.marker_bits <= 0 || !on_board(board, c.a, c.b) || black_square(c.a, c.b)) return c;
  // Marker cells 0 .. n-1 (border included, n = bits + 2); -1 and n: the white ring around it.
  const int n = board.marker_bits + 2;
  const double side = board.marker_ratio * s, d = 0.5 * (s - side);
  const auto index = [&](double local) {
    const double f = (local - d) / side;
    if (f < 0) return -1;
    if (f >= 1) return n;
    return std::min(n - 1, static_cast<int>(f * n));
  };
  const int cx = index(xy.x() - static_cast<double>(c.a) * s);
  const int cy = index(xy.y() - static_cast<double>(c.b) * s);
  c.sub = 1 + (cy + 1) * (n + 2) + (cx + 1);
  return c;
}

float reflectance(const BoardSpec& board, const BoardRenderConfig& cfg, const Cell& c) {
  const long m = board.margin_squares;
  if (c.a < -1 - m || c.a > board.cols - 1 + m || c.b < -1 - m || c.b > board.rows - 1 + m)
    return static_cast<float>(cfg.background_reflectance);
  if (!on_board(board, c.a, c.b)) return 1.0f;
  if (black_square(c.a, c.b)) return static_cast<float>(cfg.black_reflectance);
  if (c.sub == 0) return 1.0f;
  const int n = board.marker_bits + 2;
  const int cx = (c.sub - 1) % (n + 2) - 1, cy = (c.sub - 1) / (n + 2) - 1;
  if (cx < 0 || cy < 0 || cx >= n || cy >= n) return 1.0f;  // the white ring
  if (cx == 0 || cy == 0 || cx == n - 1 || cy == n - 1)
    return static_cast<float>(cfg.black_reflectance);  // the marker's black border
  const auto& bits = board.markers[static_cast<std::size_t>(marker_id(board, c.a, c.b))];
  const int bit = bits[static_cast<std::size_t>((cy - 1) * board.marker_bits + (cx - 1))];
  return bit ? 1.0f : static_cast<float>(cfg.black_reflectance);
}

int fibonacci_at_most(int n) {
  int a = 1, b = 2;
  while (b <= n) {
    const int c = a + b;
    a = b;
    b = c;
  }
  return a;
}

int fibonacci_before(int f) {
  int a = 1, b = 2;
  while (b < f) {
    const int c = a + b;
    a = b;
    b = c;
  }
  return b == f ? a : 1;
}

Mat3 rot(const Vec3& axis_angle) {
  const double a = axis_angle.norm();
  if (a == 0) return Mat3::Identity();
  return Eigen::AngleAxisd(a, axis_angle / a).toRotationMatrix();
}

// The paper's outline, densely enough that distortion cannot bend an edge out of view unseen.
std::vector<Vec3> sheet_outline(const BoardSpec& board) {
  const double s = board.square_m, m = board.margin_squares;
  const double x0 = -(1 + m) * s, x1 = (board.cols + m) * s;
  const double y0 = -(1 + m) * s, y1 = (board.rows + m) * s;
  std::vector<Vec3> outline;
  constexpr int kPerSide = 24;
  for (int k = 0; k <= kPerSide; ++k) {
    const double f = static_cast<double>(k) / kPerSide;
    outline.emplace_back(x0 + f * (x1 - x0), y0, 0);
    outline.emplace_back(x0 + f * (x1 - x0), y1, 0);
    outline.emplace_back(x0, y0 + f * (y1 - y0), 0);
    outline.emplace_back(x1, y0 + f * (y1 - y0), 0);
  }
  return outline;
}

bool inside_image(const camera::CameraModel& model, const BoardPose& pose, const Vec3& p,
                  double clear_px) {
  Vec2 uv;
  const Vec3 pc = pose.R_camera_board * p + pose.t_camera_board_m;
  return model.project(pc, &uv) && uv.x() >= clear_px && uv.y() >= clear_px &&
         uv.x() <= model.width() - 1 - clear_px && uv.y() <= model.height() - 1 - clear_px;
}

}  // namespace

int charuco_marker_count(const BoardSpec& board) {
  return ((board.cols + 1) * (board.rows + 1)) / 2;
}

double visible_corner_fraction(const camera::CameraModel& model, const BoardSpec& board,
                               const BoardPose& pose, double clear_px) {
  const auto corners = board_corners(board);
  int in = 0;
  for (const Vec3& p : corners) in += inside_image(model, pose, p, clear_px);
  return static_cast<double>(in) / static_cast<double>(corners.size());
}

bool board_inside(const camera::CameraModel& model, const BoardSpec& board, const BoardPose& pose,
                  double clear_px) {
  // The printed face must be towards the camera: the board's z axis points away from it.
  if (pose.R_camera_board.col(2).dot(pose.t_camera_board_m) <= 0) return false;
  for (const Vec3& p : sheet_outline(board))
    if (!inside_image(model, pose, p, clear_px)) return false;
  return true;
}

bool board_outside(const camera::CameraModel& model, const BoardSpec& board,
                   const BoardPose& pose) {
  for (const Vec3& p : sheet_outline(board))
    if (inside_image(model, pose, p, 0)) return false;
  return visible_corner_fraction(model, board, pose, 0) == 0;
}

std::vector<Vec3> board_corners(const BoardSpec& board) {
  std::vector<Vec3> pts;
  pts.reserve(static_cast<std::size_t>(board.cols * board.rows));
  for (int j = 0; j < board.rows; ++j)
    for (int i = 0; i < board.cols; ++i)
      pts.emplace_back(i * board.square_m, j * board.square_m, 0);
  return pts;
}

std::optional<std::vector<Vec2>> project_corners(const camera::CameraModel& model,
                                                 const BoardSpec& board, const BoardPose& pose) {
  std::vector<Vec2> px;
  for (const Vec3& p : board_corners(board)) {
    Vec2 uv;
    if (!model.project(pose.R_camera_board * p + pose.t_camera_board_m, &uv)) return std::nullopt;
    px.push_back(uv);
  }
  return px;
}

std::vector<BoardPose> random_board_poses(const camera::CameraModel& model, const BoardSpec& board,
                                          int count, std::uint64_t seed,
                                          const BoardPoseConfig& config) {
  const int w = model.width(), h = model.height();
  // Focal length near the centre, pixels per radian, from the unprojection Jacobian.
  Vec3 ray;
  camera::Mat32 J;
  if (!model.unproject(Vec2(0.5 * (w - 1), 0.5 * (h - 1)), &ray, &J))
    throw std::runtime_error("board poses: the image centre does not unproject");
  const double f_px = 1.0 / J.col(0).norm();
  const double s = board.square_m, m = board.margin_squares;
  const double x0 = -(1 + m) * s, x1 = (board.cols + m) * s;
  const double y0 = -(1 + m) * s, y1 = (board.rows + m) * s;
  const Vec3 centre_b(0.5 * (x0 + x1), 0.5 * (y0 + y1), 0);
  Rng rng(seed);
  const double deg = kPi / 180;
  std::vector<BoardPose> poses;
  for (int v = 0; v < count; ++v) {
    const bool partial = v >= count - config.partial_views;
    bool ok = false;
    for (int attempt = 0; attempt < config.max_tries && !ok; ++attempt) {
      const double fill = config.min_fill + (config.max_fill - config.min_fill) * rng.uniform();
      const double dist = f_px * (x1 - x0) / (fill * w);
      // A partial view aims anywhere within half a board of the image's edges.
      const double ex = partial ? 0.5 * fill * w : 0, ey = partial ? 0.5 * fill * w : 0;
      const Vec2 target(-0.5 - ex + (w + 2 * ex) * rng.uniform(),
                        -0.5 - ey + (h + 2 * ey) * rng.uniform());
      Vec3 dir;
      if (!model.unproject(target, &dir)) continue;
      // Face the camera along the target's ray, then roll about it and tilt the plane.
      const Mat3 R0 = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), dir).toRotationMatrix();
      const double roll = (2 * rng.uniform() - 1) * config.max_roll_deg * deg;
      const double tx = (2 * rng.uniform() - 1) * config.max_tilt_deg * deg;
      const double ty = (2 * rng.uniform() - 1) * config.max_tilt_deg * deg;
      BoardPose pose;
      pose.R_camera_board = R0 * rot(Vec3(0, 0, roll)) * rot(Vec3(tx, 0, 0)) * rot(Vec3(0, ty, 0));
      pose.t_camera_board_m = dist * dir - pose.R_camera_board * centre_b;
      if (partial) {
        const double f = visible_corner_fraction(model, board, pose);
        ok = pose.R_camera_board.col(2).dot(pose.t_camera_board_m) > 0 && f >= config.min_visible &&
             f <= config.max_visible;
      } else {
        ok = board_inside(model, board, pose);
      }
      if (ok) poses.push_back(pose);
    }
    if (!ok)
      throw std::runtime_error("board poses: no pose of view " + std::to_string(v) +
                               (partial ? " puts the board partly in the image"
                                        : " keeps the whole board in the image; use a smaller "
                                          "board or --square-m"));
  }
  return poses;
}

std::vector<float> render_board_radiance(const camera::CameraModel& model, const BoardSpec& board,
                                         const BoardPose& pose, const BoardRenderConfig& cfg) {
  if (board.cols < 2 || board.rows < 2 || !(board.square_m > 0) || board.margin_squares < 0)
    throw std::invalid_argument("board: need at least 2 x 2 inner corners and square_m > 0");
  if (board.marker_bits > 0) {
    if (!(board.marker_ratio > 0 && board.marker_ratio < 1))
      throw std::invalid_argument("board: the ChArUco marker ratio must be in (0, 1)");
    if (static_cast<int>(board.markers.size()) < charuco_marker_count(board))
      throw std::invalid_argument(
          "board: the dictionary has " + std::to_string(board.markers.size()) +
          " markers, the board needs " + std::to_string(charuco_marker_count(board)));
    for (const auto& m : board.markers)
      if (static_cast<int>(m.size()) != board.marker_bits * board.marker_bits)
        throw std::invalid_argument("board: a marker's bits are not marker_bits^2");
  }
  const int w = model.width(), h = model.height();
  const int gw = w + 1;
  // Board coordinates of every pixel corner; NaN where the ray misses the board's plane.
  std::vector<Vec2> grid(static_cast<std::size_t>(gw) * (h + 1));
  std::vector<std::uint8_t> valid(grid.size(), 0);
  for (int j = 0; j <= h; ++j) {
    for (int i = 0; i <= w; ++i) {
      Vec3 ray;
      Vec2 xy;
      const std::size_t k = static_cast<std::size_t>(j) * gw + i;
      if (model.unproject(Vec2(i - 0.5, j - 0.5), &ray) && ray_to_board(pose, ray, &xy)) {
        grid[k] = xy;
        valid[k] = 1;
      }
    }
  }
  const int n = fibonacci_at_most(std::max(1, cfg.supersample * cfg.supersample));
  const int g = fibonacci_before(n);
  std::vector<Vec2> samples;  // offsets in [0, 1)^2 of the pixel from its top-left corner
  for (int k = 0; k < n; ++k)
    samples.emplace_back((k + 0.5) / n, std::fmod((k * static_cast<double>(g) + 0.5) / n, 1.0));
  const float bg = static_cast<float>(cfg.background_reflectance);

  std::vector<float> img(static_cast<std::size_t>(w) * h);
  for (int j = 0; j < h; ++j) {
    for (int i = 0; i < w; ++i) {
      const std::size_t k00 = static_cast<std::size_t>(j) * gw + i, k10 = k00 + 1, k01 = k00 + gw,
                        k11 = k01 + 1;
      const bool all_valid = valid[k00] && valid[k10] && valid[k01] && valid[k11];
      float value = bg;
      if (all_valid) {
        const Cell c = cell_of(board, grid[k00]);
        if (c == cell_of(board, grid[k10]) && c == cell_of(board, grid[k01]) &&
            c == cell_of(board, grid[k11])) {
          value = reflectance(board, cfg, c);
        } else {
          double sum = 0;
          for (const Vec2& o : samples) {
            const Vec2 top = grid[k00] + o.x() * (grid[k10] - grid[k00]);
            const Vec2 bottom = grid[k01] + o.x() * (grid[k11] - grid[k01]);
            sum += reflectance(board, cfg, cell_of(board, top + o.y() * (bottom - top)));
          }
          value = static_cast<float>(sum / n);
        }
      } else if (valid[k00] || valid[k10] || valid[k01] || valid[k11]) {
        // At the edge of the model's domain or the plane's horizon: unproject every sample.
        double sum = 0;
        for (const Vec2& o : samples) {
          Vec3 ray;
          Vec2 xy;
          const bool hit = model.unproject(Vec2(i - 0.5 + o.x(), j - 0.5 + o.y()), &ray) &&
                           ray_to_board(pose, ray, &xy);
          sum += hit ? reflectance(board, cfg, cell_of(board, xy)) : bg;
        }
        value = static_cast<float>(sum / n);
      }
      img[static_cast<std::size_t>(j) * w + i] = value;
    }
  }

  if (cfg.psf_sigma_px > 0) {
    const int r = static_cast<int>(std::ceil(4 * cfg.psf_sigma_px));
    std::vector<double> kernel(2 * r + 1);
    double total = 0;
    for (int d = -r; d <= r; ++d)
      total += kernel[d + r] = std::exp(-0.5 * d * d / (cfg.psf_sigma_px * cfg.psf_sigma_px));
    for (double& v : kernel) v /= total;
    std::vector<float> tmp(img.size());
    for (int j = 0; j < h; ++j)
      for (int i = 0; i < w; ++i) {
        double acc = 0;
        for (int d = -r; d <= r; ++d)
          acc += kernel[d + r] * img[static_cast<std::size_t>(j) * w + std::clamp(i + d, 0, w - 1)];
        tmp[static_cast<std::size_t>(j) * w + i] = static_cast<float>(acc);
      }
    for (int j = 0; j < h; ++j)
      for (int i = 0; i < w; ++i) {
        double acc = 0;
        for (int d = -r; d <= r; ++d)
          acc += kernel[d + r] * tmp[static_cast<std::size_t>(std::clamp(j + d, 0, h - 1)) * w + i];
        img[static_cast<std::size_t>(j) * w + i] = static_cast<float>(acc);
      }
  }
  return img;
}

std::vector<std::uint8_t> expose_board_image(const std::vector<float>& radiance,
                                             const BoardRenderConfig& cfg, bool noise,
                                             std::uint64_t seed) {
  static const GaussianTable table;
  NoiseStream stream(table, seed);
  const double dn_per_e = cfg.white_dn / cfg.white_e;
  std::vector<std::uint8_t> out(radiance.size());
  for (std::size_t k = 0; k < radiance.size(); ++k) {
    double e = cfg.white_e * radiance[k];
    if (noise) {
      if (cfg.photon_noise) e = stream.poisson(e);
      e += cfg.read_noise_e * stream.gaussian();
    }
    out[k] = static_cast<std::uint8_t>(std::clamp(std::lround(e * dn_per_e), 0L, 255L));
  }
  return out;
}

}  // namespace lps::sim
