// The link to the tractor controller: one byte stream out (NMEA) and in (the maintenance protocol).
//
// Kinds: a serial device (termios raw 8N1, no flow control, any standard baud 9600 .. 921600),
// a pseudo-terminal whose slave is symlinked to a path (what gpsd, pyserial and the host tools
// open like a serial device; the twin of a real port on this machine), stdout (output only) and
// a file (output only, appended). Reads are non-blocking; a write is all or nothing within a
// deadline: an epoch that cannot be written whole in time is dropped and counted, never
// half-written (a tractor controller would take a torn sentence's start as a fix).
// termios and the pty calls live only in serial_link.cpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

namespace lps::serial {

struct LinkError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The standard rates accepted (bits per second).
bool supported_baud(int baud);
std::string supported_bauds();  // "9600, 19200, ..."

enum class WriteStatus : std::uint8_t {
  kOk,
  kDropped,  // nothing written: the line could not take it whole in time (counted)
  kError,    // the device failed (unplugged); error() says why
};

class SerialLink {
 public:
  // A serial device at baud. Throws LinkError naming the path (missing, busy, not a tty is
  // accepted for pipes and files) or the unsupported baud with the supported list.
  static SerialLink open_device(const std::string& path, int baud);
  // A new pseudo-terminal; its slave is symlinked at link_path (an existing symlink there is
  // replaced, any other file is refused) and removed again by the destructor. baud is nominal.
  static SerialLink open_pty(const std::string& link_path, int baud);
  static SerialLink open_stdout();
  static SerialLink open_file(const std::string& path);

  SerialLink(SerialLink&& o) noexcept;
  SerialLink& operator=(SerialLink&&) = delete;
  SerialLink(const SerialLink&) = delete;
  ~SerialLink();

  // A descriptor to poll for input, or -1 when the link is output only.
  int input_fd() const { return in_fd_; }
  // Reads what is available now (non-blocking); 0 when nothing. -1 on a device error.
  long read_some(std::span<std::uint8_t> out) noexcept;
  // Writes all of bytes or nothing, waiting at most timeout_ns for the line to take them.
  WriteStatus write_all(std::string_view bytes, std::int64_t timeout_ns) noexcept;

  const std::string& description() const { return description_; }  // "pty /dev/pts/3 -> LINK"
  const std::string& error() const { return error_; }
  int baud() const { return baud_; }
  // Seconds the line needs for n bytes at its baud (10 bits a byte, 8N1); 0 for stdout/files.
  double line_seconds(std::size_t n) const;
  // Times stale, unread pty output was discarded to make room for a new epoch.
  std::uint64_t stale_flushes() const { return stale_flushes_; }

 private:
  static constexpr long kPtyQueueBytes = 3072;  // below the tty layer's 4 KiB input buffer
  SerialLink() = default;
  std::uint64_t stale_flushes_ = 0;
  int in_fd_ = -1, out_fd_ = -1;
  int pty_slave_fd_ = -1;  // held open so the master never reads EIO between clients
  bool owns_out_ = true;
  int baud_ = 0;
  bool line_ = false;  // a device or pty: the baud limits the rate
  std::string link_path_;
  std::string description_;
  std::string error_;
};

}  // namespace lps::serial
