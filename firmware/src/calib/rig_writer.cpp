// Rig YAML writer and atomic file replacement.
#include "calib/rig_writer.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "calib/field_refinement.hpp"

namespace lps::calib {
namespace {

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

template <typename It>
std::string list(It begin, It end) {
  std::string s = "[";
  for (It it = begin; it != end; ++it) s += (it == begin ? "" : ", ") + num(*it);
  return s + "]";
}

}  // namespace

std::string format_rig_yaml(const camera::RigConfig& rig, const std::string& header) {
  std::ostringstream o;
  std::istringstream h(header);
  for (std::string line; std::getline(h, line);)
    o << "#" << (line.empty() ? "" : " ") << line << "\n";
  o << "cameras:\n";
  for (const auto& c : rig.cameras) {
    o << "  - name: " << c.name << "\n";
    if (const auto* p = std::get_if<camera::PinholeParams>(&c.params)) {
      o << "    model: pinhole\n    intrinsics:\n";
      o << "      width: " << p->width << "\n      height: " << p->height << "\n";
      o << "      fx: " << num(p->fx) << "\n      fy: " << num(p->fy) << "\n";
      o << "      cx: " << num(p->cx) << "\n      cy: " << num(p->cy) << "\n";
      const bool rational = p->distortion[5] != 0 || p->distortion[6] != 0 || p->distortion[7] != 0;
      o << "      distortion: "
        << list(p->distortion.begin(), p->distortion.begin() + (rational ? 8 : 5)) << "\n";
    } else if (const auto* f = std::get_if<camera::FisheyeParams>(&c.params)) {
      o << "    model: fisheye\n    intrinsics:\n";
      o << "      width: " << f->width << "\n      height: " << f->height << "\n";
      o << "      fx: " << num(f->fx) << "\n      fy: " << num(f->fy) << "\n";
      o << "      cx: " << num(f->cx) << "\n      cy: " << num(f->cy) << "\n";
      o << "      alpha: " << num(f->alpha) << "\n";
      o << "      k: " << list(f->k.begin(), f->k.end()) << "\n";
      if (f->max_field_of_view_deg > 0) {
        o << "    options:\n      max_field_of_view_deg: " << num(f->max_field_of_view_deg) << "\n";
      }
    } else {
      const auto& m = std::get<camera::OcamParams>(c.params);
      o << "    model: ocam\n    intrinsics:\n";
      o << "      width: " << m.width << "\n      height: " << m.height << "\n";
      o << "      centre_px: [" << num(m.centre_px.x()) << ", " << num(m.centre_px.y()) << "]\n";
      o << "      affine: [" << num(m.c) << ", " << num(m.d) << ", " << num(m.e) << "]\n";
      o << "      pol: " << list(m.pol.begin(), m.pol.end()) << "\n";
      if (!m.invpol.empty())
        o << "      invpol: " << list(m.invpol.begin(), m.invpol.end()) << "\n";
      const double deg = 180.0 / 3.14159265358979323846;
      o << "    options:\n      projection: "
        << (m.projection == camera::OcamParams::Projection::kExact ? "exact" : "invpol") << "\n";
      o << "      misalignment_deg: [" << num(m.misalignment_rad.x() * deg) << ", "
        << num(m.misalignment_rad.y() * deg) << ", " << num(m.misalignment_rad.z() * deg) << "]\n";
      o << "      min_radius_px: " << num(m.min_radius_px) << "\n";
      o << "      max_radius_px: " << num(m.max_radius_px) << "\n";
    }
    const auto& R = c.R_body_camera;
    o << "    R_body_camera: [";
    for (int r = 0; r < 3; ++r) {
      o << (r ? ", " : "") << "[" << num(R(r, 0)) << ", " << num(R(r, 1)) << ", " << num(R(r, 2))
        << "]";
    }
    o << "]\n";
    o << "    t_body_camera_m: [" << num(c.t_body_camera_m.x()) << ", "
      << num(c.t_body_camera_m.y()) << ", " << num(c.t_body_camera_m.z()) << "]\n";
    o << "    pixel_sigma_px: " << num(c.pixel_sigma_px) << "\n";
  }
  return o.str();
}

void write_file_atomically(const std::string& path, const std::string& text) {
  const std::filesystem::path target(path);
  const std::filesystem::path dir =
      target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
  std::string tmpl = (dir / ("." + target.filename().string() + ".XXXXXX")).string();
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0) {
    throw CalibError(path + ": cannot create a temporary file in " + dir.string() + ": " +
                     std::strerror(errno));
  }
  std::size_t done = 0;
  bool ok = true;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      ok = false;
      break;
    }
    done += static_cast<std::size_t>(n);
  }
  const int err = errno;
  ok = ok && ::fchmod(fd, 0644) == 0 && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok || ::rename(tmpl.c_str(), path.c_str()) != 0) {
    const int e = ok ? errno : err;
    ::unlink(tmpl.c_str());
    throw CalibError(path + ": cannot write: " + std::strerror(e) + " (the old file is untouched)");
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace lps::calib
