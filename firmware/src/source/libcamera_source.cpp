// LibcameraSource: the one file that includes libcamera headers (0.0.3 Debian, 0.5 Raspberry Pi).
//
// Threading: libcamera completes requests on its own thread; on_complete() only pushes the
// request onto a fixed-capacity ring under a mutex. next() waits on it, unpacks the buffer into
// the preallocated pixel buffer, reads the metadata and queues the request again, so the frame
// view stays valid until the following next() while the camera already refills the buffer.
#include "source/libcamera_source.hpp"

#include <sys/mman.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <optional>

#include <libcamera/camera.h>
#include <libcamera/camera_manager.h>
#include <libcamera/control_ids.h>
#include <libcamera/controls.h>
#include <libcamera/formats.h>
#include <libcamera/framebuffer.h>
#include <libcamera/framebuffer_allocator.h>
#include <libcamera/property_ids.h>
#include <libcamera/request.h>
#include <libcamera/stream.h>
#include <libcamera/version.h>

#include "source/pixel_formats.hpp"
#include "source/subdev_crop.hpp"

// sensorConfig arrived in libcamera 0.2; ExposureTimeMode/AnalogueGainMode replaced AeEnable in
// 0.5 (the Raspberry Pi fork 0.5 has both the new controls and sensorConfig).
#define LPS_LIBCAMERA_AT_LEAST(major, minor) \
  (LIBCAMERA_VERSION_MAJOR > (major) ||      \
   (LIBCAMERA_VERSION_MAJOR == (major) && LIBCAMERA_VERSION_MINOR >= (minor)))

namespace lps::source {
namespace {

namespace lc = libcamera;

// libcamera allows one CameraManager per process: sources and list_cameras() share it.
std::shared_ptr<lc::CameraManager> shared_manager() {
  static std::mutex mutex;
  static std::weak_ptr<lc::CameraManager> weak;
  const std::lock_guard lock(mutex);
  if (auto m = weak.lock()) return m;
  std::shared_ptr<lc::CameraManager> m(new lc::CameraManager, [](lc::CameraManager* cm) {
    cm->stop();
    delete cm;
  });
  if (const int ret = m->start(); ret != 0) {
    throw SourceError(std::string("libcamera: the camera manager failed to start: ") +
                      std::strerror(-ret));
  }
  weak = m;
  return m;
}

std::string camera_model(const lc::Camera& cam) {
  const auto model = cam.properties().get(lc::properties::Model);
  return model ? std::string(*model) : std::string("unknown");  // string_view from 0.6
}

std::vector<SensorMode> camera_modes(lc::Camera& cam) {
  std::vector<SensorMode> modes;
  auto config = cam.generateConfiguration({lc::StreamRole::Raw});
  if (!config || config->empty()) return modes;
  // Copied: validate() below may rewrite the stream configuration that owns them.
  const lc::StreamFormats formats = config->at(0).formats();
  lc::StreamConfiguration& cfg = config->at(0);
  for (const lc::PixelFormat& pf : formats.pixelformats()) {
    const std::string name = pf.toString();
    const auto info = describe_pixel_format(name);
    if (!info) continue;
    for (const lc::Size& s : formats.sizes(pf)) {
      // A format given as a size range (vimc) yields libcamera's list of common sizes, some of
      // which the pipeline would adjust (vimc wants multiples of 6): list only what validates.
      cfg.pixelFormat = pf;
      cfg.size = s;
      if (config->validate() == lc::CameraConfiguration::Invalid || cfg.pixelFormat != pf ||
          cfg.size != s)
        continue;
      modes.push_back(
          {static_cast<int>(s.width), static_cast<int>(s.height), info->bit_depth, name});
    }
  }
  return modes;
}

std::string camera_list(const std::vector<std::shared_ptr<lc::Camera>>& cams) {
  std::string out;
  for (std::size_t i = 0; i < cams.size(); ++i) {
    if (i) out += ", ";
    out += std::to_string(i) + ": '" + cams[i]->id() + "' (" + camera_model(*cams[i]) + ")";
  }
  return out;
}

bool all_digits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

std::shared_ptr<lc::Camera> find_camera(lc::CameraManager& cm, const std::string& wanted) {
  const auto cams = cm.cameras();
  const std::string looked_for =
      wanted.empty() ? std::string("any camera") : "camera '" + wanted + "'";
  if (cams.empty()) {
    throw SourceError("libcamera: no cameras found (looked for " + looked_for + "; libcamera " +
                      cm.version() +
                      " enumerated none: is a sensor connected and enabled, and is udev "
                      "running so libcamera can see its media devices?)");
  }
  if (wanted.empty()) return cams.front();
  if (all_digits(wanted)) {
    const auto index = std::stoul(wanted);
    if (index < cams.size()) return cams[index];
  }
  if (auto cam = cm.get(wanted)) return cam;
  throw SourceError("libcamera: " + looked_for + " not found; cameras: " + camera_list(cams) +
                    " (hint: give the id or the index)");
}

// A buffer's first plane mapped once at start (the pixels; later planes are chroma).
struct Mapping {
  const lc::FrameBuffer* buffer = nullptr;
  void* base = MAP_FAILED;
  std::size_t map_bytes = 0;
  const std::uint8_t* data = nullptr;
  std::size_t length = 0;
};

}  // namespace

void LibcameraConfig::validate() const {
  const auto bad = [](const std::string& field, const std::string& value, const char* allowed) {
    throw SourceError("libcamera config: " + field + " = " + value + " is invalid (" + allowed +
                      ")");
  };
  if (mode_width <= 0 || mode_height <= 0 || mode_width > 16384 || mode_height > 16384)
    bad("mode_width x mode_height", std::to_string(mode_width) + "x" + std::to_string(mode_height),
        "1..16384 a side");
  if (bit_depth != 0 && (bit_depth < 8 || bit_depth > 16))
    bad("bit_depth", std::to_string(bit_depth), "8..16, or 0 for any");
  if (!pixel_format.empty() && !describe_pixel_format(pixel_format))
    bad("pixel_format", "'" + pixel_format + "'",
        "a raw, luma, YUV or RGB libcamera format such as R10_CSI2P, SRGGB10, YUYV, BGR888");
  if (exposure_us <= 0 || exposure_us > 10'000'000)
    bad("exposure_us", std::to_string(exposure_us), "1..10000000");
  if (!(analogue_gain >= 1.0 && analogue_gain <= 64.0))
    bad("analogue_gain", std::to_string(analogue_gain), "1..64");
  if (frame_duration_min_us < 0 || frame_duration_max_us < 0 ||
      (frame_duration_max_us != 0 && frame_duration_max_us < frame_duration_min_us))
    bad("frame_duration_min_us/max_us",
        std::to_string(frame_duration_min_us) + "/" + std::to_string(frame_duration_max_us),
        "both >= 0 and max >= min, or both 0");
  if (buffer_count < 2 || buffer_count > 32)
    bad("buffer_count", std::to_string(buffer_count), "2..32");
  if (line_time_ns < 0) bad("line_time_ns", std::to_string(line_time_ns), ">= 0");
}

std::vector<CameraDescription> list_cameras() {
  const auto cm = shared_manager();
  std::vector<CameraDescription> out;
  for (const auto& cam : cm->cameras()) {
    CameraDescription d;
    d.id = cam->id();
    d.model = camera_model(*cam);
    if (const auto size = cam->properties().get(lc::properties::PixelArraySize)) {
      d.full_width = static_cast<int>(size->width);
      d.full_height = static_cast<int>(size->height);
    }
    d.modes = camera_modes(*cam);
    out.push_back(std::move(d));
  }
  return out;
}

struct LibcameraSource::Impl {
  LibcameraConfig config;
  std::shared_ptr<lc::CameraManager> manager;  // declared first: destroyed after the camera
  std::shared_ptr<lc::Camera> camera;
  bool acquired = false;
  SensorInfo sensor;
  std::string camera_id;
  SensorMode mode;
  PixelFormatInfo format;
  Window window;  // the sensor crop the mode reads out, in full-sensor pixels

  std::unique_ptr<lc::CameraConfiguration> stream_config;
  lc::Stream* stream = nullptr;
  std::size_t stride_bytes = 0;
  std::unique_ptr<lc::FrameBufferAllocator> allocator;
  std::vector<std::unique_ptr<lc::Request>> requests;
  std::vector<Mapping> mappings;
  bool running = false;

  std::mutex mutex;
  std::condition_variable ready;
  std::vector<lc::Request*> ring;  // completed requests, capacity = requests.size()
  std::size_t ring_head = 0, ring_count = 0;

  std::vector<std::uint16_t> pixels;
  std::string last_error;
  bool have_prev = false;
  std::uint64_t prev_sequence = 0, dropped = 0;
  std::optional<Window> pending_window;

  void open_camera() {
    manager = shared_manager();
    camera = find_camera(*manager, config.camera);
    if (camera->acquire() != 0) {
      throw SourceError("libcamera: camera '" + camera->id() +
                        "' is in use by another process or source");
    }
    acquired = true;
    sensor.model = camera_model(*camera);
    sensor.bit_depth = config.bit_depth;
    sensor.rolling_shutter = config.rolling_shutter;
    if (const auto cell = camera->properties().get(lc::properties::UnitCellSize))
      sensor.pixel_size_um = cell->width / 1000.0;  // nanometres
    const auto modes = camera_modes(*camera);
    if (!config.pixel_format.empty()) {
      std::vector<SensorMode> same_format;
      for (const auto& m : modes)
        if (m.format == config.pixel_format) same_format.push_back(m);
      if (same_format.empty()) {
        throw SourceError("libcamera: camera '" + camera->id() + "' does not offer format " +
                          config.pixel_format + "; available modes: " + describe_modes(modes));
      }
      mode = select_mode(same_format, config.mode_width, config.mode_height, config.bit_depth,
                         camera->id());
    } else {
      mode =
          select_mode(modes, config.mode_width, config.mode_height, config.bit_depth, camera->id());
    }
    format = *describe_pixel_format(mode.format);
    sensor.bit_depth = format.bit_depth;
    if (const auto size = camera->properties().get(lc::properties::PixelArraySize)) {
      sensor.full_width = static_cast<int>(size->width);
      sensor.full_height = static_cast<int>(size->height);
    } else {  // a sensor without PixelArraySize (vimc) is as large as its largest mode
      for (const auto& m : modes) {
        if (m.width * m.height > sensor.full_width * sensor.full_height) {
          sensor.full_width = m.width;
          sensor.full_height = m.height;
        }
      }
    }
    sensor.full_width = std::max(sensor.full_width, mode.width);
    sensor.full_height = std::max(sensor.full_height, mode.height);
    camera_id = camera->id();
    if (!window.width) window = {0, 0, mode.width, mode.height};
    pixels.assign(static_cast<std::size_t>(sensor.full_width) * sensor.full_height, 0);
  }

  void close_camera() {
    if (camera && acquired) camera->release();
    acquired = false;
    camera.reset();
    manager.reset();
  }

  bool has_control(const lc::ControlId& id) const {
    return camera->controls().find(&id) != camera->controls().end();
  }

  void check_range(const lc::ControlId& id, std::int64_t value, const char* field) const {
    const auto it = camera->controls().find(&id);
    if (it == camera->controls().end()) return;
    const auto& info = it->second;
    if (info.min().type() != lc::ControlTypeInteger32 ||
        info.max().type() != lc::ControlTypeInteger32)
      return;
    const std::int64_t lo = info.min().get<std::int32_t>();
    const std::int64_t hi = info.max().get<std::int32_t>();
    if (hi > lo && (value < lo || value > hi)) {
      throw SourceError("libcamera: " + std::string(field) + " = " + std::to_string(value) +
                        " is outside the camera's range " + std::to_string(lo) + ".." +
                        std::to_string(hi));
    }
  }

  lc::ControlList start_controls() const {
    lc::ControlList c(camera->controls());
#if LPS_LIBCAMERA_AT_LEAST(0, 5)
    if (has_control(lc::controls::ExposureTimeMode))
      c.set(lc::controls::ExposureTimeMode, lc::controls::ExposureTimeModeManual);
    if (has_control(lc::controls::AnalogueGainMode))
      c.set(lc::controls::AnalogueGainMode, lc::controls::AnalogueGainModeManual);
#else
    if (has_control(lc::controls::AeEnable)) c.set(lc::controls::AeEnable, false);
#endif
    if (has_control(lc::controls::ExposureTime))
      c.set(lc::controls::ExposureTime, static_cast<std::int32_t>(config.exposure_us));
    if (has_control(lc::controls::AnalogueGain))
      c.set(lc::controls::AnalogueGain, static_cast<float>(config.analogue_gain));
    if ((config.frame_duration_min_us != 0 || config.frame_duration_max_us != 0) &&
        has_control(lc::controls::FrameDurationLimits)) {
      const std::int64_t lo = config.frame_duration_min_us;
      const std::int64_t hi = config.frame_duration_max_us ? config.frame_duration_max_us : lo;
      const std::array<std::int64_t, 2> limits{lo, hi};
      c.set(lc::controls::FrameDurationLimits, lc::Span<const std::int64_t, 2>(limits));
    }
    return c;
  }

  void on_complete(lc::Request* request) {
    if (request->status() == lc::Request::RequestCancelled) return;
    {
      const std::lock_guard lock(mutex);
      if (ring_count == ring.size()) return;  // cannot happen: one slot per request
      ring[(ring_head + ring_count) % ring.size()] = request;
      ++ring_count;
    }
    ready.notify_one();
  }

  void configure_and_start() {
    const std::string what = "libcamera: camera '" + camera->id() + "' mode " +
                             std::to_string(mode.width) + "x" + std::to_string(mode.height) + " " +
                             mode.format;
    stream_config = camera->generateConfiguration({lc::StreamRole::Raw});
    if (!stream_config || stream_config->empty())
      throw SourceError(what + ": the camera offers no raw stream");
    lc::StreamConfiguration& cfg = stream_config->at(0);
    cfg.pixelFormat = lc::PixelFormat::fromString(mode.format);
    cfg.size = lc::Size(static_cast<unsigned>(mode.width), static_cast<unsigned>(mode.height));
    cfg.bufferCount = static_cast<unsigned>(config.buffer_count);
#if LPS_LIBCAMERA_AT_LEAST(0, 2)
    if (format.kind == FormatKind::kRawMono || format.kind == FormatKind::kRawBayer) {
      stream_config->sensorConfig = lc::SensorConfiguration();
      stream_config->sensorConfig->bitDepth = static_cast<unsigned>(mode.bit_depth);
      stream_config->sensorConfig->outputSize = cfg.size;
    }
#endif
    const auto status = stream_config->validate();
    if (status == lc::CameraConfiguration::Invalid)
      throw SourceError(what + ": libcamera rejected the configuration as invalid");
    if (cfg.pixelFormat.toString() != mode.format ||
        cfg.size != lc::Size(static_cast<unsigned>(mode.width), static_cast<unsigned>(mode.height)))
      throw SourceError(what + ": libcamera adjusted the stream to " + cfg.toString() +
                        " (hint: choose one of the listed modes exactly)");
    if (const int ret = camera->configure(stream_config.get()); ret != 0)
      throw SourceError(what + ": configure failed: " + std::strerror(-ret));
    stream = cfg.stream();
    stride_bytes = cfg.stride;
    if (stride_bytes < packed_row_bytes(format.packing, mode.width))
      stride_bytes = packed_row_bytes(format.packing, mode.width);

    allocator = std::make_unique<lc::FrameBufferAllocator>(camera);
    if (allocator->allocate(stream) < 0) throw SourceError(what + ": buffer allocation failed");
    for (const auto& buffer : allocator->buffers(stream)) {
      const auto& plane = buffer->planes().front();
      Mapping m;
      m.buffer = buffer.get();
      m.map_bytes = std::size_t{plane.offset} + plane.length;
      m.base = mmap(nullptr, m.map_bytes, PROT_READ, MAP_SHARED, plane.fd.get(), 0);
      if (m.base == MAP_FAILED)
        throw SourceError(what + ": mapping a frame buffer failed: " + std::strerror(errno));
      m.data = static_cast<const std::uint8_t*>(m.base) + plane.offset;
      m.length = plane.length;
      mappings.push_back(m);
      std::unique_ptr<lc::Request> request = camera->createRequest(requests.size());
      if (!request) throw SourceError(what + ": creating a request failed");
      if (request->addBuffer(stream, buffer.get()) != 0)
        throw SourceError(what + ": attaching a buffer to a request failed");
      requests.push_back(std::move(request));
    }
    ring.assign(requests.size(), nullptr);
    ring_head = ring_count = 0;
    camera->requestCompleted.connect(this, &Impl::on_complete);

    check_range(lc::controls::ExposureTime, config.exposure_us, "exposure_us");
    lc::ControlList controls = start_controls();
    if (const int ret = camera->start(&controls); ret != 0)
      throw SourceError(what + ": start failed: " + std::strerror(-ret));
    running = true;
    for (auto& request : requests) {
      if (const int ret = camera->queueRequest(request.get()); ret != 0)
        throw SourceError(what + ": queueing a request failed: " + std::strerror(-ret));
    }
    have_prev = false;
  }

  void stop_and_free() {
    if (running) camera->stop();
    running = false;
    if (camera) camera->requestCompleted.disconnect(this, &Impl::on_complete);
    {
      const std::lock_guard lock(mutex);
      ring_count = 0;
    }
    requests.clear();
    for (auto& m : mappings) munmap(m.base, m.map_bytes);
    mappings.clear();
    if (allocator && stream) allocator->free(stream);
    allocator.reset();
    stream_config.reset();
    stream = nullptr;
  }

  NextStatus fail(std::string message) {
    last_error = std::move(message);
    return NextStatus::kError;
  }

  // The windowed-readout switch: stop, set the sensor crop, re-open (libcamera enumerates the
  // sensor's sizes when its manager starts, so it must see the new crop), restart in that mode.
  NextStatus apply_window(const Window& w) {
    stop_and_free();
    close_camera();
    const auto crop = set_subdev_crop(config.sensor_subdev, w);
    if (!crop.ok) return fail("libcamera: windowed readout failed: " + crop.error);
    try {
      config.mode_width = crop.applied.width;
      config.mode_height = crop.applied.height;
      window = crop.applied;
      open_camera();
      configure_and_start();
    } catch (const SourceError& e) {
      return fail(std::string("libcamera: restarting in the window failed: ") + e.what());
    }
    return NextStatus::kTimeout;  // no frame yet; the caller carries on
  }
};

LibcameraSource::LibcameraSource(LibcameraConfig config) : impl_(std::make_unique<Impl>()) {
  config.validate();
  impl_->config = std::move(config);
  try {
    impl_->open_camera();
  } catch (...) {
    // No destructor runs for a constructor that throws: release the camera here, or it stays
    // acquired until the camera manager stops (libcamera: "Removing camera while still in use").
    impl_->close_camera();
    throw;
  }
}

LibcameraSource::~LibcameraSource() {
  impl_->stop_and_free();
  impl_->close_camera();
}

const SensorInfo& LibcameraSource::sensor() const { return impl_->sensor; }
Window LibcameraSource::window() const {
  return impl_->pending_window ? *impl_->pending_window : impl_->window;
}
std::string_view LibcameraSource::last_error() const { return impl_->last_error; }
const SensorMode& LibcameraSource::mode() const { return impl_->mode; }
const std::string& LibcameraSource::camera_id() const { return impl_->camera_id; }
std::uint64_t LibcameraSource::dropped_frames() const { return impl_->dropped; }

void LibcameraSource::start() {
  if (impl_->running) return;
  impl_->last_error.reserve(256);
  impl_->dropped = 0;
  try {
    impl_->configure_and_start();
  } catch (...) {
    impl_->stop_and_free();
    throw;
  }
}

void LibcameraSource::stop() { impl_->stop_and_free(); }

bool LibcameraSource::request_window(const Window& w) {
  Impl& d = *impl_;
  const Window full{0, 0, d.sensor.full_width, d.sensor.full_height};
  if (w.width <= 0 || w.height <= 0 || !full.contains(w)) {
    d.last_error = "libcamera: window (" + std::to_string(w.x) + "," + std::to_string(w.y) + " " +
                   std::to_string(w.width) + "x" + std::to_string(w.height) +
                   ") does not lie on the " + std::to_string(full.width) + "x" +
                   std::to_string(full.height) + " sensor";
    return false;
  }
  if (w == d.window) {
    d.pending_window.reset();
    return true;
  }
  const auto probe = get_subdev_crop(d.config.sensor_subdev);
  if (!probe.ok) {
    d.last_error = "libcamera: windowed readout unsupported: " + probe.error;
    return false;
  }
  d.pending_window = w;
  return true;
}

NextStatus LibcameraSource::next(std::chrono::nanoseconds timeout, FrameView* out) {
  Impl& d = *impl_;
  if (d.pending_window) {
    const Window w = *d.pending_window;
    d.pending_window.reset();
    return d.apply_window(w);
  }
  if (!d.running) return d.fail("libcamera: next() called while the camera is not started");

  lc::Request* request = nullptr;
  {
    std::unique_lock lock(d.mutex);
    if (!d.ready.wait_for(lock, timeout, [&] { return d.ring_count > 0; })) {
      d.last_error = "libcamera: no frame from the camera within the timeout";
      return NextStatus::kTimeout;
    }
    request = d.ring[d.ring_head];
    d.ring_head = (d.ring_head + 1) % d.ring.size();
    --d.ring_count;
  }

  lc::FrameBuffer* buffer = request->findBuffer(d.stream);
  NextStatus status = NextStatus::kFrame;
  FrameView f;
  const Mapping* map = nullptr;
  for (const auto& m : d.mappings)
    if (m.buffer == buffer) map = &m;
  if (buffer == nullptr || map == nullptr) {
    status = d.fail("libcamera: a completed request carries no known buffer");
  } else if (buffer->metadata().status != lc::FrameMetadata::FrameSuccess) {
    status = d.fail("libcamera: frame " + std::to_string(buffer->metadata().sequence) +
                    " completed with an error (the sensor or the receiver dropped data)");
  } else {
    const auto& meta = buffer->metadata();
    const lc::ControlList& md = request->metadata();
    const auto ts = md.get(lc::controls::SensorTimestamp);
    f.timestamp_ns = ts ? *ts : static_cast<std::int64_t>(meta.timestamp);
    const auto exposure = md.get(lc::controls::ExposureTime);
    f.exposure_ns = (exposure ? std::int64_t{*exposure} : d.config.exposure_us) * 1000;
    const auto gain = md.get(lc::controls::AnalogueGain);
    f.analogue_gain = gain ? double{*gain} : d.config.analogue_gain;
    f.sequence = meta.sequence;
    f.width = d.mode.width;
    f.height = d.mode.height;
    f.stride_px = d.mode.width;
    f.bit_depth = d.format.bit_depth;
    f.window = d.window;
    f.line_time_ns = d.config.rolling_shutter ? d.config.line_time_ns : 0;
    const std::size_t used = meta.planes().empty()
                                 ? map->length
                                 : std::min<std::size_t>(meta.planes()[0].bytesused, map->length);
    if (!unpack_frame(d.format.packing, std::span(map->data, used), d.stride_bytes, f.width,
                      f.height, d.pixels, f.stride_px)) {
      status = d.fail("libcamera: frame " + std::to_string(f.sequence) + " buffer holds " +
                      std::to_string(used) + " bytes, too few for " + std::to_string(f.width) +
                      "x" + std::to_string(f.height) + " " + d.mode.format);
    } else {
      f.pixels = std::span<const std::uint16_t>(d.pixels.data(),
                                                static_cast<std::size_t>(f.width) * f.height);
      if (d.have_prev && f.sequence > d.prev_sequence + 1)
        d.dropped += f.sequence - d.prev_sequence - 1;
      d.have_prev = true;
      d.prev_sequence = f.sequence;
      *out = f;
    }
  }
  // Recycle: the pixels are copied out, so the buffer goes straight back to the camera.
  request->reuse(lc::Request::ReuseBuffers);
  if (const int ret = d.camera->queueRequest(request); ret != 0 && status == NextStatus::kFrame) {
    d.last_error = std::string("libcamera: re-queueing a request failed: ") + std::strerror(-ret);
  }
  return status;
}

}  // namespace lps::source
