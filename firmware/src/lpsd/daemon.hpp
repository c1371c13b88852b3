// lpsd's daemon: owns the source, the pipeline, the NMEA writer, the link and the maintenance
// server, and runs the loop — frame in, epoch out, protocol bytes answered between frames.
//
// Time (docs/conventions.md): frames carry CLOCK_MONOTONIC sensor timestamps. A simulated or
// replayed source is put on this machine's monotonic clock (the synthetic camera starts at
// "now"; a replay is offset so that its first frame is "now") and, paced in real time, each
// frame is released when its readout would end, with absolute-deadline sleeps. UTC of an epoch is
// its reference time plus (CLOCK_REALTIME - CLOCK_MONOTONIC), sampled at that epoch: the system
// clock (NTP/PTP-disciplined on the unit) is the only UTC source. Latency is the time from the
// closing frame's sensor timestamp to the epoch's write() returning, kept for the last 4096
// epochs (p50/p99 in STATUS and at exit).
// Uploads: map and calibration are checked before commit and applied live; a new config applies
// at the next start; a new firmware binary is started with --self-test and rolled back when that
// fails. Signals: SIGINT/SIGTERM end the loop cleanly (the link's pty symlink is removed).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "camera/rig.hpp"
#include "decode/window_controller.hpp"
#include "lpsd/config.hpp"
#include "lpsd/pipeline.hpp"
#include "map/beacon_map.hpp"
#include "nmea/epoch_writer.hpp"
#include "protocol/file_store.hpp"
#include "protocol/maintenance.hpp"
#include "serial/serial_link.hpp"
#include "sim/scenario.hpp"
#include "sim/trajectory.hpp"
#include "source/frame_source.hpp"
#include "source/threaded_source.hpp"

namespace lps::lpsd {

inline constexpr const char* kVersion = "lpsd 0.2.0";

struct DaemonOptions {
  std::string config_path;
  std::optional<std::string> serial;  // overrides serial.port: a device, "-", pty:LINK, file:PATH
  std::optional<int> baud;
  std::optional<std::string> store_dir;
  double duration_s = -1;  // < 0: until a signal
  bool quiet = false;
  std::string truth_path;  // synthetic source: the true pose of every epoch (CSV, lps analyze)
  std::string observations_path;  // every identified centroid and epoch pose (JSON Lines)
};

struct RunSummary {
  std::uint64_t frames = 0, epochs = 0, written = 0, dropped_epochs = 0;
  std::uint64_t validated = 0, degraded = 0, coasting = 0, no_fix = 0;
  double latency_p50_ms = 0, latency_p99_ms = 0, latency_max_ms = 0;
  bool latency_measured = false;
  double pipeline_cpu_us_per_frame = 0;  // this thread's CPU in Pipeline::process per frame
  double source_cpu_us_per_frame = 0;    // the source's: next() and its producer threads
                                         // (the simulator renders)
  int exit_code = 0;
};

class Daemon : private protocol::MaintenanceBackend {
 public:
  // Builds everything from the configuration; throws (ConfigError, map::MapError,
  // source::SourceError, serial::LinkError, std::invalid_argument) with a message for the user.
  explicit Daemon(const DaemonOptions& options);
  ~Daemon() override;

  // Runs until the duration, a signal, or the end of a finite source.
  RunSummary run(const std::atomic<bool>& stop);
  std::string summary_json(const RunSummary& s) const;

 private:
  // MaintenanceBackend
  std::optional<std::size_t> get_parameter(std::string_view name, std::span<char> out) override;
  protocol::Reason set_parameter(std::string_view name, std::string_view value) override;
  std::size_t status(std::span<char> out) override;
  std::string_view version() override { return kVersion; }
  protocol::Reason check_upload(protocol::FileKind kind, const std::string& staged_path,
                                std::string* detail) override;
  void committed(protocol::FileKind kind) override;

  void emit_epoch(const EpochResult& e);
  EpochResult no_fix_epoch(std::int64_t utc_ns) const;  // on the grid instant utc_ns
  void emit_no_fix(std::int64_t now_ns);
  void write_epoch(std::int64_t frame_timestamp_ns);
  void service_link(std::int64_t now_ns);
  void process_other_camera(std::size_t k, std::int64_t release0_ns);
  bool apply_output(const nmea::OutputConfig& out, double rate_hz);
  void latency_percentiles(double* p50, double* p99, double* max) const;
  void percentiles(const std::array<std::int64_t, 4096>& ring, double* p50, double* p99,
                   double* max) const;

  DaemonOptions options_;
  LpsdConfig config_;
  std::unique_ptr<sim::Scenario> scenario_;
  std::unique_ptr<sim::TrajectoryModel> trajectory_;
  std::FILE* truth_ = nullptr;
  std::FILE* observations_ = nullptr;
  void log_observations(std::size_t source_index);
  void log_epoch(const EpochResult& e);
  std::int64_t utc_offset_ns_ = 0;  // UTC - source time, refreshed every epoch
  std::unique_ptr<map::BeaconMap> map_;
  std::unique_ptr<camera::Rig> rig_;
  std::vector<std::unique_ptr<source::FrameSource>> sources_;  // one per source camera
  std::vector<std::size_t> camera_indices_;                    // their rig cameras
  std::vector<source::ThreadedSource*> producers_;  // the simulated cameras' threads (in sources_)
  source::FrameView other_view_;
  DetectionParams det_;
  std::unique_ptr<Pipeline> pipeline_;
  std::unique_ptr<decode::WindowController> windows_;
  std::unique_ptr<nmea::EpochWriter> writer_;
  std::unique_ptr<serial::SerialLink> link_;
  // Without a configured store, a temporary directory that only satisfies the server (every
  // upload is refused); removed when the daemon ends, or when its construction fails. Declared
  // before store_ so that it outlives it.
  struct ScratchDir {
    std::string path;
    ScratchDir() = default;
    ScratchDir(const ScratchDir&) = delete;
    ScratchDir& operator=(const ScratchDir&) = delete;
    ~ScratchDir();
  };
  ScratchDir scratch_store_;
  std::unique_ptr<protocol::FileStore> store_;
  std::unique_ptr<protocol::MaintenanceServer> server_;
  std::string sensor_text_;
  std::string source_text_;
  std::string firmware_state_ = "ok";
  bool fifo_ = false;
  std::int64_t source_offset_ns_ = 0;  // source time + offset = CLOCK_MONOTONIC
  bool offset_known_ = false;
  bool realtime_ = true;
  std::int64_t first_ts_ns_ = -1;
  double readout_line_ns_ = 0;  // simulated sources: the release time's row term
  std::int64_t start_ns_ = 0;
  std::int64_t last_write_ns_ = 0;
  std::int64_t last_frame_rx_ns_ = 0;     // when source 0's last frame came
  std::int64_t last_emitted_utc_ns_ = 0;  // the newest epoch on the line: time only goes on
  bool have_emitted_ = false;
  static constexpr std::size_t kLatencies = 4096;
  std::array<std::int64_t, kLatencies> latency_ns_{};     // write() - sensor timestamp
  std::array<std::int64_t, kLatencies> processing_ns_{};  // write() - frame available
  std::int64_t frame_available_ns_ = 0;
  std::uint64_t source_late_frames_ = 0;
  mutable std::array<std::int64_t, kLatencies> latency_scratch_{};
  std::size_t latency_count_ = 0, latency_head_ = 0;
  RunSummary summary_;
  std::int64_t pipeline_cpu_ns_ = 0, source_cpu_ns_ = 0;
  EpochResult last_epoch_;
};

// Resolves serial.port / --serial into a link.
std::unique_ptr<serial::SerialLink> open_link(const std::string& spec, int baud);

}  // namespace lps::lpsd
