// The synthetic camera: renders a scenario frame by frame into 16-bit raw pixels with truth.
//
// Method, per frame (photometry in photometry.hpp, randomness in noise.hpp):
// 1. Timing: frame k starts exposing at the nominal time plus Gaussian jitter; the nominal
//    period is max(1 / frame_rate, (window height + vblank) * line time). A rolling shutter's
//    row r starts r line times later; a global shutter exposes all rows together. A dropped
//    frame (Bernoulli) keeps its truth and sequence number but is never returned.
// 2. Background (mean electrons per pixel): each pixel's camera ray (unprojected once at
//    start, with its solid angle from the unprojection Jacobian) is rotated into the world by
//    the camera's rotation at mid-frame; a ray below the horizon sees the flat Lambertian ground
//    (darkened inside moving shadow bands, found by intersecting the ground plane), a ray above
//    sees the sky with an aureole around the sun and the sun's disk. Pixels an edge crosses (the
//    horizon, a shadow's border: a neighbour of another class) average 4 x 4 sub-pixel rays, so
//    an edge moves smoothly with the camera. The background is cached and only recomputed when
//    the rotation, window or exposure changes, or shadows move.
// 3. Point sources: each beacon's electrons (intensity towards the camera / R^2, attenuation,
//    a log-normal scintillation gain with AR(1) correlation in time) spread by the PSF,
//    integrated exactly over each pixel's area (erf differences of separable Gaussians), and
//    weighted per row by the LED's on-fraction over that row's exposure window. The spot's
//    position is the projection at its row's mid-exposure time (iterated: rolling shutter).
//    Mains-flicker lights add (1 + m cos 2 pi f t) integrated over the row's exposure; glints
//    are single-frame Gaussian spots on ground pixels at Poisson-random places and log-uniform
//    brightness.
// 4. Sensor: Poisson photo-electrons (noise.hpp), clipped at full well, plus Gaussian read
//    noise, times the conversion gain, plus the black level, rounded and clipped to bit_depth.
// The position of a spot is frozen over one exposure (motion blur within 0.2-5 ms is not drawn).
// All buffers are sized at start(); next() does not allocate. The full-sensor buffers (the ray
// table, background, sources, pixels) are reserved as untouched zero pages: only the rows a
// readout window uses become resident (a 1456x96 window: 3.5 of 41 MB), and a pixel outside
// the window (a beacon's background) is unprojected on the fly with the table's arithmetic.
#include "sim/synthetic_camera.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <new>
#include <string>

#include <sys/mman.h>

#include "sim/beacon_clock.hpp"
#include "sim/noise.hpp"
#include "sim/photometry.hpp"
#include "sim/scenario.hpp"
#include "sim/trajectory.hpp"

namespace lps::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr int kMaxSpotRadius = 24;
constexpr int kMaxGlints = 256;
constexpr int kAureoleBins = 1 << 16;
constexpr double kSunRadiusRad = 0.2666 * kDeg;

struct Box {
  int x0, y0, x1, y1;  // inclusive, window-relative
};

std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t seq, std::uint64_t stream) {
  std::uint64_t x = seed ^ (seq * 0xD1B54A32D192ED03ull) ^ (stream * 0xABC98388FB8FAC03ull);
  splitmix64(x);
  return splitmix64(x);
}

// A zero-filled array of n elements on private anonymous pages: a page is resident only once
// written, so a full-sensor buffer of which a window uses a band costs the band.
template <typename T>
class ZeroPages {
 public:
  ZeroPages() = default;
  ZeroPages(const ZeroPages&) = delete;
  ZeroPages& operator=(const ZeroPages&) = delete;
  ~ZeroPages() { release(); }
  void assign(std::size_t n) {
    release();
    if (n == 0) return;
    void* p =
        ::mmap(nullptr, n * sizeof(T), PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    data_ = static_cast<T*>(p);
    n_ = n;
  }
  T* data() { return data_; }
  const T* data() const { return data_; }
  T& operator[](std::size_t i) { return data_[i]; }
  const T& operator[](std::size_t i) const { return data_[i]; }

 private:
  void release() {
    if (data_) ::munmap(data_, n_ * sizeof(T));
    data_ = nullptr;
    n_ = 0;
  }
  T* data_ = nullptr;
  std::size_t n_ = 0;
};

// Pixel-area integral of a unit 1-D Gaussian centred at c: weight of pixel i (centre at i).
inline double pixel_weight(int i, double c, double inv_sqrt2_sigma) {
  return 0.5 *
         (std::erf((i + 0.5 - c) * inv_sqrt2_sigma) - std::erf((i - 0.5 - c) * inv_sqrt2_sigma));
}

}  // namespace

struct SyntheticCamera::Impl {
  explicit Impl(const Scenario& sc)
      : s(sc),
        book(s.beacons.code),
        photo(s),
        traj(s.vehicle, s.scene.vibration, s.seed),
        scene_rng(gauss, 1),
        noise_rng(gauss, 2) {}

  Scenario s;
  codebook::Codebook book;
  Photometry photo;
  TrajectoryModel traj;
  GaussianTable gauss;
  NoiseStream scene_rng, noise_rng;
  source::SensorInfo info;
  bool started = false, prepared = false;
  std::string error;

  // Static, full sensor: camera-frame unit rays and solid angles (0 where the model is invalid).
  // Filled row by row for the rows a window reads (ensure_rows).
  ZeroPages<float> rx, ry, rz, omega;
  std::vector<std::uint8_t> row_ready;
  // Per frame, window-sized use of full-sensor capacity.
  ZeroPages<float> bg, extra;
  ZeroPages<std::uint8_t> bg_class;  // render_background's per-pixel class (edges)
  ZeroPages<std::uint16_t> pixels;
  std::vector<Box> touched;
  bool touched_overflow = false;
  std::vector<float> aureole;  // sky electrons/s/sr by cos(angle to sun)
  std::vector<BeaconClock> clocks;
  std::vector<double> scint_z;
  double led_e_per_w_sr = 0;
  std::vector<double> flicker_e_per_w_sr;

  source::Window win, pending;
  bool pending_set = false;
  std::uint64_t sequence = 0;
  double t_nominal_s = 0, t_last_s = 0;
  std::int64_t frame_limit = 0;

  // Background cache key.
  Eigen::Matrix3d bg_R = Eigen::Matrix3d::Zero();
  source::Window bg_win;
  double bg_exposure_s = -1;
  bool bg_valid = false;
  Eigen::Matrix3d R_wc = Eigen::Matrix3d::Identity();  // this frame's, for background_at
  Eigen::Vector3d C_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d sun_w = Eigen::Vector3d::UnitZ();
  double frame_t_s = 0;

  FrameTruth truth;
  std::vector<FrameTruth> skipped;
  std::size_t n_skipped = 0;

  double exposure_s() const { return s.sensor.exposure_us * 1e-6; }
  double line_s() const { return s.sensor.line_time_us * 1e-6; }
  double row_offset_s() const { return s.sensor.rolling_shutter ? line_s() : 0.0; }

  double period_s(const source::Window& w) const {
    return std::max(1.0 / s.sensor.frame_rate_hz, (w.height + s.sensor.vblank_lines) * line_s());
  }

  void precompute() {
    const int W = s.sensor.width, H = s.sensor.height;
    const std::size_t n = static_cast<std::size_t>(W) * H;
    rx.assign(n);
    ry.assign(n);
    rz.assign(n);
    omega.assign(n);
    row_ready.assign(static_cast<std::size_t>(H), 0);
    bg.assign(n);
    bg_class.assign(n);
    extra.assign(n);
    pixels.assign(n);
    touched.reserve(s.beacons.beacons.size() + s.scene.flicker_lights.size() + kMaxGlints + 8);
    aureole.resize(kAureoleBins);
    const auto& sky = s.scene.sky;
    for (int i = 0; i < kAureoleBins; ++i) {
      const double c = -1.0 + 2.0 * (i + 0.5) / kAureoleBins;
      const double g = std::acos(std::clamp(c, -1.0, 1.0));
      aureole[i] = static_cast<float>(
          photo.sky_e_per_s_sr() *
          (1 + sky.aureole_gain * std::exp(-g / (sky.aureole_width_deg * kDeg))));
    }
    const double el = s.scene.sun.elevation_deg * kDeg, az = s.scene.sun.azimuth_deg * kDeg;
    sun_w = Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    const auto& bs = s.beacons;
    clocks.clear();
    for (const auto& b : bs.beacons)
      clocks.emplace_back(book.word(b.id), bs.code.length_chips, bs.chip_period_s(),
                          b.clock_offset_s, b.drift_ppm);
    led_e_per_w_sr = photo.emitter_e_per_s_per_w_sr(bs.led);
    flicker_e_per_w_sr.clear();
    for (const auto& f : s.scene.flicker_lights)
      flicker_e_per_w_sr.push_back(photo.emitter_e_per_s_per_w_sr(f.emitter));
    scint_z.assign(bs.beacons.size(), 0);
    Rng r(mix_seed(s.seed, 0, 7));
    NoiseStream z(gauss, r.next());
    for (auto& v : scint_z) v = z.gaussian();
    truth.beacons.assign(bs.beacons.size(), BeaconTruth{});
    skipped.assign(kMaxSkippedTruths, truth);
  }

  // The camera ray (unit, camera frame) and solid angle of pixel (u, v) as the ray table
  // stores them (floats); all zero where the model does not unproject.
  struct Ray {
    float x = 0, y = 0, z = 0, omega = 0;
  };
  Ray ray_of(int u, int v) const {
    camera::Vec3 r;
    camera::Mat32 J;
    if (!s.camera_model->unproject(camera::Vec2(u, v), &r, &J)) return {};
    return {static_cast<float>(r.x()), static_cast<float>(r.y()), static_cast<float>(r.z()),
            static_cast<float>(J.col(0).cross(J.col(1)).norm())};
  }

  // Unprojects the rows [y0, y1] of the ray table the first time a window needs them (the
  // table is reserved at start; only the rows filled become resident).
  void ensure_rows(int y0, int y1) {
    const int W = s.sensor.width;
    for (int v = y0; v <= y1; ++v) {
      if (row_ready[v]) continue;
      for (int u = 0; u < W; ++u) {
        const Ray r = ray_of(u, v);
        if (r.x == 0 && r.y == 0 && r.z == 0 && r.omega == 0) continue;
        const std::size_t i = static_cast<std::size_t>(v) * W + u;
        rx[i] = r.x;
        ry[i] = r.y;
        rz[i] = r.z;
        omega[i] = r.omega;
      }
      row_ready[v] = 1;
    }
  }

  // This frame's shadow bands on the ground: direction (cos, sin) and [start, end] along it.
  struct Band {
    float c, s, start, end;
  };
  std::array<Band, 16> bands{};
  int n_bands = 0;

  void update_shadows() {
    n_bands = 0;
    for (const auto& sh : s.scene.shadows) {
      if (n_bands >= static_cast<int>(bands.size())) break;
      const double a = sh.normal_deg * kDeg;
      const double start = sh.offset_m + sh.speed_mps * frame_t_s +
                           sh.sway_amplitude_m * std::sin(2 * M_PI * sh.sway_hz * frame_t_s);
      bands[n_bands++] = {static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a)),
                          static_cast<float>(start), static_cast<float>(start + sh.width_m)};
    }
  }

  // Ground radiance factor of a downward camera ray (dz its world z): the flat ground point
  // inside a shadow band is darkened.
  float shadow_at(float x, float y, float z, float dz) const {
    if (C_w.z() <= 0) return 1.f;
    const float dx = static_cast<float>(R_wc(0, 0)) * x + static_cast<float>(R_wc(0, 1)) * y +
                     static_cast<float>(R_wc(0, 2)) * z;
    const float dy = static_cast<float>(R_wc(1, 0)) * x + static_cast<float>(R_wc(1, 1)) * y +
                     static_cast<float>(R_wc(1, 2)) * z;
    const float t = -static_cast<float>(C_w.z()) / dz;
    const float gx = static_cast<float>(C_w.x()) + t * dx,
                gy = static_cast<float>(C_w.y()) + t * dy;
    for (int k = 0; k < n_bands; ++k) {
      const float along = bands[k].c * gx + bands[k].s * gy;
      if (along >= bands[k].start && along <= bands[k].end)
        return static_cast<float>(s.scene.shadow_factor);
    }
    return 1.f;
  }

  // Mean background electrons per second of a full-sensor pixel, for this frame's camera pose.
  // A row the window does not read is not tabulated: its ray is unprojected here (the same
  // floats), so a beacon anywhere on the sensor does not make its row resident.
  double background_rate(std::size_t i) {
    const int v = static_cast<int>(i / s.sensor.width);
    const Ray ray = row_ready[v] ? Ray{rx[i], ry[i], rz[i], omega[i]}
                                 : ray_of(static_cast<int>(i % s.sensor.width), v);
    const double om = ray.omega;
    if (om <= 0) return 0;
    const Eigen::Vector3d r(ray.x, ray.y, ray.z);
    const Eigen::Vector3d d = R_wc * r;
    if (d.z() < 0) {
      const float f =
          s.scene.shadows.empty() ? 1.f : shadow_at(ray.x, ray.y, ray.z, static_cast<float>(d.z()));
      return om * photo.ground_e_per_s_sr() * f;
    }
    const double c = d.dot(sun_w);
    int bin = static_cast<int>((c + 1.0) * 0.5 * kAureoleBins);
    bin = std::clamp(bin, 0, kAureoleBins - 1);
    double rate = aureole[bin];
    if (s.scene.sun.disk && c > std::cos(kSunRadiusRad)) rate += photo.sun_disk_e_per_s_sr();
    return om * rate;
  }

  void render_background() {
    const int W = s.sensor.width;
    const double ex = exposure_s();
    const bool dynamic = !s.scene.shadows.empty();
    // The rows above and below the window too: the edge pass differentiates the rays.
    ensure_rows(std::max(0, win.y - 1), std::min(s.sensor.height - 1, win.y + win.height));
    if (bg_valid && !dynamic && bg_win == win && bg_exposure_s == ex &&
        (bg_R - R_wc).cwiseAbs().maxCoeff() < 1e-12)
      return;
    // Fast path for the common case: a rotated dot product per pixel, no shadows.
    const float r20 = static_cast<float>(R_wc(2, 0)), r21 = static_cast<float>(R_wc(2, 1)),
                r22 = static_cast<float>(R_wc(2, 2));
    const Eigen::Vector3d sun_c = R_wc.transpose() * sun_w;
    const float s0 = static_cast<float>(sun_c.x()), s1 = static_cast<float>(sun_c.y()),
                s2 = static_cast<float>(sun_c.z());
    const float ground = static_cast<float>(photo.ground_e_per_s_sr() * ex);
    const float cos_disk = static_cast<float>(std::cos(kSunRadiusRad));
    const float disk =
        s.scene.sun.disk ? static_cast<float>(photo.sun_disk_e_per_s_sr() * ex) : 0.f;
    const float exf = static_cast<float>(ex);
    const float half_bins = 0.5f * kAureoleBins;
    // Radiance (electrons per pixel) along a camera ray; *cls: 0 sky, 1 lit ground, 2 shadow.
    auto radiance = [&](float x, float y, float z, float o, std::uint8_t* cls) {
      const float dz = r20 * x + r21 * y + r22 * z;
      if (dz < 0) {
        const float f = dynamic ? shadow_at(x, y, z, dz) : 1.f;
        *cls = f < 1.f ? 2 : 1;
        return ground * o * f;
      }
      *cls = 0;
      const float c = s0 * x + s1 * y + s2 * z;
      int bin = static_cast<int>((c + 1.0f) * half_bins);
      bin = bin < 0 ? 0 : (bin >= kAureoleBins ? kAureoleBins - 1 : bin);
      float v = aureole[bin] * exf * o;
      if (c > cos_disk) v += disk * o;
      return v;
    };
    for (int y = 0; y < win.height; ++y) {
      const std::size_t src = static_cast<std::size_t>(win.y + y) * W + win.x;
      float* out = bg.data() + static_cast<std::size_t>(y) * win.width;
      std::uint8_t* cl = bg_class.data() + static_cast<std::size_t>(y) * win.width;
      const float* px = rx.data() + src;
      const float* py = ry.data() + src;
      const float* pz = rz.data() + src;
      const float* po = omega.data() + src;
      for (int x = 0; x < win.width; ++x) out[x] = radiance(px[x], py[x], pz[x], po[x], &cl[x]);
    }
    // A pixel integrates the radiance over its area: where the horizon or a shadow's edge crosses
    // it (its class differs from a neighbour's), the point sample at its centre would move the
    // edge in whole-pixel steps. There the radiance is averaged over 4 x 4 sub-pixel rays
    // (interpolated from the ray table), so an edge moves smoothly with the camera.
    for (int y = 0; y < win.height; ++y) {
      std::uint8_t* cl = bg_class.data() + static_cast<std::size_t>(y) * win.width;
      const std::uint8_t* below = y + 1 < win.height ? cl + win.width : nullptr;
      for (int x = 0; x < win.width; ++x) {
        const std::uint8_t c = cl[x] & 3;
        const bool right = x + 1 < win.width && (cl[x + 1] & 3) != c;
        const bool down = below && (below[x] & 3) != c;
        if (!right && !down) continue;
        cl[x] |= 4;
        if (right) cl[x + 1] |= 4;
        if (down) bg_class[static_cast<std::size_t>(y + 1) * win.width + x] |= 4;
      }
    }
    const int H = s.sensor.height;
    for (int y = 0; y < win.height; ++y) {
      const std::uint8_t* cl = bg_class.data() + static_cast<std::size_t>(y) * win.width;
      float* out = bg.data() + static_cast<std::size_t>(y) * win.width;
      const int v = win.y + y;
      for (int x = 0; x < win.width; ++x) {
        if (!(cl[x] & 4)) continue;
        const int u = win.x + x;
        const std::size_t i = static_cast<std::size_t>(v) * W + u;
        // Ray derivatives per pixel (central differences, one-sided at the sensor's edge).
        const std::size_t il = u > 0 ? i - 1 : i, ir = u + 1 < W ? i + 1 : i;
        const std::size_t iu = v > 0 ? i - W : i, id = v + 1 < H ? i + W : i;
        if (omega[il] == 0 || omega[ir] == 0 || omega[iu] == 0 || omega[id] == 0) continue;
        const float sx = 1.f / static_cast<float>(ir - il);
        const float sy = static_cast<float>(W) / static_cast<float>(id - iu);
        const float dxx = (rx[ir] - rx[il]) * sx, dxy = (ry[ir] - ry[il]) * sx,
                    dxz = (rz[ir] - rz[il]) * sx;
        const float dyx = (rx[id] - rx[iu]) * sy, dyy = (ry[id] - ry[iu]) * sy,
                    dyz = (rz[id] - rz[iu]) * sy;
        float sum = 0;
        std::uint8_t unused = 0;
        for (int j = 0; j < 4; ++j) {
          const float fy = (static_cast<float>(j) + 0.5f) * 0.25f - 0.5f;
          for (int k = 0; k < 4; ++k) {
            const float fx = (static_cast<float>(k) + 0.5f) * 0.25f - 0.5f;
            sum += radiance(rx[i] + fx * dxx + fy * dyx, ry[i] + fx * dxy + fy * dyy,
                            rz[i] + fx * dxz + fy * dyz, omega[i], &unused);
          }
        }
        out[x] = sum * (1.f / 16.f);
      }
    }
    bg_R = R_wc;
    bg_win = win;
    bg_exposure_s = ex;
    bg_valid = true;
  }

  // Adds a spot of `total_e` electrons (at full weight) centred at full-sensor pixel (u, v);
  // row_weight(window row) scales each row (the LED's on-fraction over that row's exposure).
  // Returns the largest pixel share of the spot (for the peak SBR).
  template <typename RowWeight>
  double add_spot(double u, double v, double total_e, double sigma_px, double halo_sigma_px,
                  double halo_share, RowWeight&& row_weight, bool draw) {
    const double wide = halo_share > 0 ? std::max(sigma_px, halo_sigma_px) : sigma_px;
    const int r = std::min(kMaxSpotRadius, static_cast<int>(std::ceil(4 * wide + 1)));
    const int cu = static_cast<int>(std::lround(u)), cv = static_cast<int>(std::lround(v));
    std::array<double, 2 * kMaxSpotRadius + 1> wx{}, wy{}, hx{}, hy{};
    const double a = 1.0 / (std::sqrt(2.0) * sigma_px);
    const double b = halo_share > 0 ? 1.0 / (std::sqrt(2.0) * halo_sigma_px) : 0.0;
    for (int k = -r; k <= r; ++k) {
      wx[k + r] = pixel_weight(cu + k, u, a);
      wy[k + r] = pixel_weight(cv + k, v, a);
      if (halo_share > 0) {
        hx[k + r] = pixel_weight(cu + k, u, b);
        hy[k + r] = pixel_weight(cv + k, v, b);
      }
    }
    double peak = 0;
    for (int j = -r; j <= r; ++j)
      for (int i = -r; i <= r; ++i)
        peak = std::max(
            peak, (1 - halo_share) * wx[i + r] * wy[j + r] + halo_share * hx[i + r] * hy[j + r]);
    if (!draw || total_e <= 0) return peak;
    Box box{std::max(cu - r, win.x) - win.x, std::max(cv - r, win.y) - win.y,
            std::min(cu + r, win.x + win.width - 1) - win.x,
            std::min(cv + r, win.y + win.height - 1) - win.y};
    if (box.x0 > box.x1 || box.y0 > box.y1) return peak;
    for (int y = box.y0; y <= box.y1; ++y) {
      const int j = y + win.y - cv + r;
      const double rw = row_weight(y) * total_e;
      if (rw <= 0) continue;
      float* out = extra.data() + static_cast<std::size_t>(y) * win.width;
      for (int x = box.x0; x <= box.x1; ++x) {
        const int i = x + win.x - cu + r;
        out[x] += static_cast<float>(
            rw * ((1 - halo_share) * wx[i] * wy[j] + halo_share * hx[i] * hy[j]));
      }
    }
    if (touched.size() < touched.capacity())
      touched.push_back(box);
    else
      touched_overflow = true;  // never expected (capacity is sized): the window is cleared
    return peak;
  }

  void psf_for(double peak_nm, double* core, double* halo, double* share) const {
    const double blur = s.optics.psf_sigma_px;
    if (s.optics.psf == PsfKind::kGaussian) {
      *core = blur;
      *halo = blur;
      *share = 0;
      return;
    }
    // Airy-ish: the Airy core is close to a Gaussian of sigma 0.42 lambda N; the 16 % in its
    // rings is modelled as a halo of sigma 2.5 lambda N.
    const double ln_px = peak_nm * 1e-9 * s.optics.f_number / (s.sensor.pixel_size_um * 1e-6);
    *core = std::hypot(blur, 0.42 * ln_px);
    *halo = std::hypot(blur, 2.5 * ln_px);
    *share = 0.16;
  }

  // Simulation time of mid-exposure of a full-sensor row, for a frame starting at t0.
  double row_mid_s(double t0, double row) const {
    return t0 + (row - win.y) * row_offset_s() + exposure_s() / 2;
  }

  bool project_world(double t, const Eigen::Vector3d& X, Eigen::Vector2d* px, double* range,
                     Eigen::Vector3d* dir_to_camera) const {
    Eigen::Matrix3d R;
    Eigen::Vector3d C;
    traj.camera_pose(t, &R, &C);
    const Eigen::Vector3d d = X - C;
    *range = d.norm();
    *dir_to_camera = -d / std::max(*range, 1e-12);
    return s.camera_model->project(R.transpose() * d, px);
  }

  // The projection of X at the mid-exposure time of the row it lands on (rolling shutter).
  bool project_at_row(double t0, const Eigen::Vector3d& X, Eigen::Vector2d* px, double* range,
                      Eigen::Vector3d* dir, double* t_row) const {
    double t = row_mid_s(t0, win.y + (win.height - 1) / 2.0);
    bool ok = project_world(t, X, px, range, dir);
    if (ok && s.sensor.rolling_shutter) {
      for (int it = 0; it < 3 && ok; ++it) {
        t = row_mid_s(t0, px->y());
        ok = project_world(t, X, px, range, dir);
      }
    }
    *t_row = t;
    return ok;
  }

  bool in_window(const Eigen::Vector2d& p) const {
    return p.x() >= win.x - 0.5 && p.x() < win.x + win.width - 0.5 && p.y() >= win.y - 0.5 &&
           p.y() < win.y + win.height - 0.5;
  }

  void advance_scintillation(double dt) {
    const double tau = s.atmosphere.scintillation_time_s;
    const double rho = std::exp(-std::max(dt, 0.0) / tau);
    const double q = std::sqrt(std::max(0.0, 1 - rho * rho));
    for (auto& z : scint_z) z = rho * z + q * scene_rng.gaussian();
  }

  // Fills truth for the frame starting at t0 and, when draw, renders its sources into extra.
  void sources(double t0, FrameTruth& ft, bool draw) {
    const double ex = exposure_s();
    const double atten_per_m = s.atmosphere.attenuation_db_per_km / 1000.0 * std::log(10.0) / 10.0;
    for (std::size_t k = 0; k < s.beacons.beacons.size(); ++k) {
      const Beacon& b = s.beacons.beacons[k];
      BeaconTruth& bt = ft.beacons[k];
      bt = BeaconTruth{};
      bt.id = b.id;
      Eigen::Vector2d px;
      double range = 0, t_row = 0;
      Eigen::Vector3d dir;
      const bool ok = project_at_row(t0, b.position_m, &px, &range, &dir, &t_row);
      bt.range_m = range;
      bt.row_mid_exposure_ns = static_cast<double>(s.start_time_ns) + t_row * 1e9;
      const double row_start = t_row - ex / 2;
      bt.on = clocks[k].on_at(t_row);
      bt.on_fraction = clocks[k].on_fraction(row_start, row_start + ex);
      const double si = s.atmosphere.scintillation_index *
                        std::pow(range / s.atmosphere.scintillation_reference_m, 11.0 / 6.0);
      const double sl2 = std::log1p(si);
      bt.scintillation_gain = std::exp(std::sqrt(sl2) * scint_z[k] - sl2 / 2);
      if (!ok) continue;
      bt.projects = true;
      bt.pixel = px;
      bt.in_view = in_window(px);
      bt.signal_e = led_e_per_w_sr * Photometry::intensity_w_sr(s.beacons.led, dir) /
                    (range * range) * std::exp(-atten_per_m * range) * ex;
      const int iu = std::clamp(static_cast<int>(std::lround(px.x())), 0, s.sensor.width - 1);
      const int iv = std::clamp(static_cast<int>(std::lround(px.y())), 0, s.sensor.height - 1);
      bt.background_e = background_rate(static_cast<std::size_t>(iv) * s.sensor.width + iu) * ex;
      double core, halo, share;
      psf_for(s.beacons.led.peak_nm, &core, &halo, &share);
      const BeaconClock& clk = clocks[k];
      const double rs = row_offset_s();
      auto weight = [&](int y) {
        if (rs == 0) return bt.on_fraction;
        const double a = t0 + y * rs;
        return clk.on_fraction(a, a + ex);
      };
      const bool visible =
          draw && px.x() > win.x - kMaxSpotRadius && px.x() < win.x + win.width + kMaxSpotRadius &&
          px.y() > win.y - kMaxSpotRadius && px.y() < win.y + win.height + kMaxSpotRadius;
      bt.occluded = b.occluded_at(t_row);
      const double peak = add_spot(px.x(), px.y(), bt.signal_e * bt.scintillation_gain, core, halo,
                                   share, weight, visible && !bt.occluded);
      bt.peak_sbr = bt.background_e > 0 ? bt.signal_e * peak / bt.background_e : 0.0;
    }
    if (!draw) return;
    for (std::size_t k = 0; k < s.scene.flicker_lights.size(); ++k) {
      const FlickerLight& f = s.scene.flicker_lights[k];
      Eigen::Vector2d px;
      double range = 0, t_row = 0;
      Eigen::Vector3d dir;
      if (!project_at_row(t0, f.position_m, &px, &range, &dir, &t_row)) continue;
      const double e = flicker_e_per_w_sr[k] * Photometry::intensity_w_sr(f.emitter, dir) /
                       (range * range) * std::exp(-atten_per_m * range) * ex;
      const double w = 2 * M_PI * f.frequency_hz, ph = f.phase_deg * kDeg;
      const double rs = row_offset_s();
      auto weight = [&](int y) {
        const double a = t0 + y * rs, b2 = a + ex;
        if (w == 0) return 1 + f.modulation_depth * std::cos(ph);
        return 1 + f.modulation_depth * (std::sin(w * b2 + ph) - std::sin(w * a + ph)) / (w * ex);
      };
      double core, halo, share;
      psf_for(f.emitter.peak_nm, &core, &halo, &share);
      add_spot(px.x(), px.y(), e, core, halo, share, weight, true);
    }
    const auto& g = s.scene.glints;
    if (g.rate_per_mpx > 0) {
      const double mean = g.rate_per_mpx * win.width * win.height * 1e-6;
      const int n = std::min(kMaxGlints, static_cast<int>(scene_rng.poisson(mean)));
      const double lmin = std::log(g.min_e), lmax = std::log(g.max_e);
      for (int i = 0; i < n; ++i) {
        const double u = win.x - 0.5 + scene_rng.uniform() * win.width;
        const double v = win.y - 0.5 + scene_rng.uniform() * win.height;
        const double e = std::exp(lmin + (lmax - lmin) * scene_rng.uniform());
        const int iu = std::clamp(static_cast<int>(std::lround(u)), 0, s.sensor.width - 1);
        const int iv = std::clamp(static_cast<int>(std::lround(v)), 0, s.sensor.height - 1);
        const std::size_t idx = static_cast<std::size_t>(iv) * s.sensor.width + iu;
        const Eigen::Vector3d d = R_wc * Eigen::Vector3d(rx[idx], ry[idx], rz[idx]);
        if (omega[idx] <= 0 || d.z() >= 0) continue;  // leaves glint on the ground only
        add_spot(
            u, v, e, g.sigma_px, g.sigma_px, 0, [](int) { return 1.0; }, true);
      }
    }
  }

  void quantize() {
    const auto& se = s.sensor;
    const float fw = static_cast<float>(se.full_well_e);
    const float gain = static_cast<float>(se.dn_per_e());
    const float read = static_cast<float>(se.read_noise_e);
    const float black = static_cast<float>(se.black_level_dn) + 0.5f;
    const float max_dn = static_cast<float>((1 << se.bit_depth) - 1);
    const std::size_t n = static_cast<std::size_t>(win.width) * win.height;
    const float* b = bg.data();
    float* e = extra.data();
    std::uint16_t* out = pixels.data();
    const float read2 = read * read;
    for (std::size_t i = 0; i < n; ++i) {
      const float mu = b[i] + e[i];
      float el;
      if (mu >= 16.f) {
        // Normal approximation; far from full well, shot and read noise are one Gaussian.
        const float sq = std::sqrt(mu);
        if (mu + 6.f * sq < fw) {
          el = mu + std::sqrt(mu + read2) * noise_rng.gaussian();
        } else {
          el = std::min(mu + sq * noise_rng.gaussian(), fw) + read * noise_rng.gaussian();
        }
      } else {
        el = std::min(static_cast<float>(noise_rng.poisson(mu)), fw) + read * noise_rng.gaussian();
      }
      float dn = black + gain * el;
      dn = dn < 0 ? 0 : (dn > max_dn ? max_dn : dn);
      out[i] = static_cast<std::uint16_t>(dn);
    }
    if (touched_overflow) std::fill_n(extra.data(), n, 0.f);
    touched_overflow = false;
    for (const Box& bx : touched)
      for (int y = bx.y0; y <= bx.y1; ++y)
        std::fill_n(extra.data() + static_cast<std::size_t>(y) * win.width + bx.x0,
                    bx.x1 - bx.x0 + 1, 0.f);
    touched.clear();
  }

  void fill_pose(double t_mid, FrameTruth& ft) const {
    const resect::Pose p = traj.body_pose(t_mid);
    ft.R_world_body = p.R_world_body;
    ft.position_m = p.position_m;
  }
};

SyntheticCamera::SyntheticCamera(const Scenario& scenario) {
  validate(scenario);
  try {
    impl_ = std::make_unique<Impl>(scenario);
  } catch (const std::invalid_argument& e) {
    throw ScenarioError(scenario.source + ": key 'beacons.code': " + e.what());
  }
  auto& im = *impl_;
  const auto& se = im.s.sensor;
  im.info.model = se.model;
  im.info.full_width = se.width;
  im.info.full_height = se.height;
  im.info.bit_depth = se.bit_depth;
  im.info.rolling_shutter = se.rolling_shutter;
  im.info.pixel_size_um = se.pixel_size_um;
  im.win = se.window.width > 0 ? se.window : source::Window{0, 0, se.width, se.height};
  im.frame_limit = im.s.frames;
}

SyntheticCamera::~SyntheticCamera() = default;

const source::SensorInfo& SyntheticCamera::sensor() const { return impl_->info; }
const Scenario& SyntheticCamera::scenario() const { return impl_->s; }

void SyntheticCamera::start() {
  auto& im = *impl_;
  if (im.started) return;
  // Buffers are sized once; a restart after stop() carries on in time and sequence, as the
  // monotonic clock and a sensor's frame counter would (the stream never goes back).
  if (!im.prepared) im.precompute();
  im.prepared = true;
  im.started = true;
}

void SyntheticCamera::stop() { impl_->started = false; }

void SyntheticCamera::set_frame_limit(std::int64_t frames) { impl_->frame_limit = frames; }

double SyntheticCamera::frame_period_s(const source::Window& w) const { return impl_->period_s(w); }

source::NextStatus SyntheticCamera::next(std::chrono::nanoseconds /*timeout*/,
                                         source::FrameView* out) {
  auto& im = *impl_;
  if (!im.started) {
    im.error = "next() before start()";
    return source::NextStatus::kError;
  }
  im.n_skipped = 0;
  for (;;) {
    if (im.frame_limit > 0 && im.sequence >= static_cast<std::uint64_t>(im.frame_limit))
      return source::NextStatus::kEnd;
    if (im.pending_set) {
      im.win = im.pending;
      im.pending_set = false;
    }
    const std::uint64_t seq = im.sequence++;
    im.scene_rng.reseed(mix_seed(im.s.seed, seq, 1));
    im.noise_rng.reseed(mix_seed(im.s.seed, seq, 2));
    const double jitter = im.s.sensor.frame_jitter_us * 1e-6 * im.scene_rng.gaussian();
    const double t0 = std::max(im.t_last_s, im.t_nominal_s + jitter);
    im.t_nominal_s += im.period_s(im.win);
    im.advance_scintillation(t0 - im.t_last_s);
    im.t_last_s = t0;
    const bool dropped = im.scene_rng.uniform() < im.s.sensor.drop_probability;
    const double t_mid = t0 + (im.win.height - 1) * im.row_offset_s() / 2 + im.exposure_s() / 2;
    im.frame_t_s = t_mid;
    im.traj.camera_pose(t_mid, &im.R_wc, &im.C_w);
    im.update_shadows();
    FrameTruth& ft = dropped ? im.skipped[std::min(im.n_skipped, kMaxSkippedTruths - 1)] : im.truth;
    ft.sequence = seq;
    ft.timestamp_ns = im.s.start_time_ns + std::llround(t0 * 1e9);
    ft.dropped = dropped;
    im.fill_pose(t_mid, ft);
    if (dropped) {
      im.sources(t0, ft, false);
      if (im.n_skipped < kMaxSkippedTruths) ++im.n_skipped;
      continue;
    }
    im.render_background();
    im.sources(t0, ft, true);
    im.quantize();
    source::FrameView& f = *out;
    f.pixels = std::span<const std::uint16_t>(
        im.pixels.data(), static_cast<std::size_t>(im.win.width) * im.win.height);
    f.width = im.win.width;
    f.height = im.win.height;
    f.stride_px = im.win.width;
    f.bit_depth = im.s.sensor.bit_depth;
    f.window = im.win;
    f.timestamp_ns = ft.timestamp_ns;
    f.line_time_ns = im.s.sensor.rolling_shutter ? std::llround(im.line_s() * 1e9) : 0;
    f.exposure_ns = std::llround(im.exposure_s() * 1e9);
    f.analogue_gain = im.s.sensor.analogue_gain;
    f.sequence = seq;
    return source::NextStatus::kFrame;
  }
}

bool SyntheticCamera::request_window(const source::Window& w) {
  auto& im = *impl_;
  const source::Window full{0, 0, im.s.sensor.width, im.s.sensor.height};
  if (w.width <= 0 || w.height <= 0 || !full.contains(w)) return false;
  im.pending = w;
  im.pending_set = true;
  return true;
}

source::Window SyntheticCamera::window() const {
  return impl_->pending_set ? impl_->pending : impl_->win;
}

std::string_view SyntheticCamera::last_error() const { return impl_->error; }

const FrameTruth& SyntheticCamera::truth() const { return impl_->truth; }

std::span<const FrameTruth> SyntheticCamera::skipped_truths() const {
  return {impl_->skipped.data(), impl_->n_skipped};
}

}  // namespace lps::sim
