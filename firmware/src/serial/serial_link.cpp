// SerialLink: termios, posix_openpt and poll-bounded writes.
#include "serial/serial_link.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace lps::serial {
namespace {

struct BaudEntry {
  int baud;
  speed_t speed;
};
constexpr BaudEntry kBauds[] = {
    {9600, B9600},     {19200, B19200},   {38400, B38400},   {57600, B57600},   {115200, B115200},
    {230400, B230400}, {460800, B460800}, {500000, B500000}, {576000, B576000}, {921600, B921600}};

speed_t speed_of(int baud) {
  for (const BaudEntry& e : kBauds)
    if (e.baud == baud) return e.speed;
  throw LinkError("baud rate " + std::to_string(baud) + " is not supported (" + supported_bauds() +
                  ")");
}

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Raw 8N1, no flow control, reads never block in the driver.
bool make_raw(int fd, speed_t speed) {
  termios tio{};
  if (tcgetattr(fd, &tio) != 0) return false;
  cfmakeraw(&tio);
  cfsetispeed(&tio, speed);
  cfsetospeed(&tio, speed);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB | PARENB);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  return tcsetattr(fd, TCSANOW, &tio) == 0;
}

void set_nonblocking(int fd) { fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK); }

}  // namespace

bool supported_baud(int baud) {
  for (const BaudEntry& e : kBauds)
    if (e.baud == baud) return true;
  return false;
}

std::string supported_bauds() {
  std::string s;
  for (const BaudEntry& e : kBauds) s += (s.empty() ? "" : ", ") + std::to_string(e.baud);
  return s;
}

SerialLink SerialLink::open_device(const std::string& path, int baud) {
  const speed_t speed = speed_of(baud);
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0)
    throw LinkError("serial port " + path + ": " + std::strerror(errno) +
                    (errno == ENOENT   ? " (is the adapter plugged in? `lps ports` lists ports)"
                     : errno == EACCES ? " (add the user to group dialout)"
                                       : ""));
  SerialLink l;
  l.in_fd_ = l.out_fd_ = fd;
  l.baud_ = baud;
  if (isatty(fd)) {
    if (!make_raw(fd, speed)) {
      const int err = errno;
      ::close(fd);
      throw LinkError("serial port " + path + ": cannot set raw " + std::to_string(baud) +
                      " baud: " + std::strerror(err));
    }
    l.line_ = true;
  }
  l.description_ = "serial " + path + " " + std::to_string(baud) + " baud";
  return l;
}

SerialLink SerialLink::open_pty(const std::string& link_path, int baud) {
  const speed_t speed = speed_of(baud);
  struct stat st {};
  if (lstat(link_path.c_str(), &st) == 0 && !S_ISLNK(st.st_mode))
    throw LinkError("pty link " + link_path +
                    ": exists and is not a symlink (refusing to replace it)");
  const int master = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (master < 0) throw LinkError(std::string("posix_openpt: ") + std::strerror(errno));
  char name[128] = {};
  if (grantpt(master) != 0 || unlockpt(master) != 0 || ptsname_r(master, name, sizeof name) != 0) {
    const int err = errno;
    ::close(master);
    throw LinkError(std::string("pty set-up: ") + std::strerror(err));
  }
  const int slave = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (slave < 0 || !make_raw(slave, speed)) {
    const int err = errno;
    ::close(master);
    if (slave >= 0) ::close(slave);
    throw LinkError(std::string("pty ") + name + ": " + std::strerror(err));
  }
  set_nonblocking(master);
  ::unlink(link_path.c_str());
  if (symlink(name, link_path.c_str()) != 0) {
    const int err = errno;
    ::close(master);
    ::close(slave);
    throw LinkError("pty link " + link_path + ": " + std::strerror(err));
  }
  SerialLink l;
  l.in_fd_ = l.out_fd_ = master;
  l.pty_slave_fd_ = slave;
  l.baud_ = baud;
  l.line_ = false;  // a pty has no line rate; the baud is what the peer sets
  l.link_path_ = link_path;
  l.description_ = std::string("pty ") + name + " -> " + link_path;
  return l;
}

SerialLink SerialLink::open_stdout() {
  SerialLink l;
  l.out_fd_ = STDOUT_FILENO;
  l.owns_out_ = false;
  l.description_ = "stdout";
  return l;
}

SerialLink SerialLink::open_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) throw LinkError("output file " + path + ": " + std::strerror(errno));
  SerialLink l;
  l.out_fd_ = fd;
  l.description_ = "file " + path;
  return l;
}

SerialLink::SerialLink(SerialLink&& o) noexcept
    : in_fd_(o.in_fd_),
      out_fd_(o.out_fd_),
      pty_slave_fd_(o.pty_slave_fd_),
      owns_out_(o.owns_out_),
      baud_(o.baud_),
      line_(o.line_),
      link_path_(std::move(o.link_path_)),
      description_(std::move(o.description_)),
      error_(std::move(o.error_)) {
  o.in_fd_ = o.out_fd_ = o.pty_slave_fd_ = -1;
  o.link_path_.clear();
}

SerialLink::~SerialLink() {
  if (!link_path_.empty()) ::unlink(link_path_.c_str());
  if (pty_slave_fd_ >= 0) ::close(pty_slave_fd_);
  if (out_fd_ >= 0 && owns_out_) ::close(out_fd_);
  if (in_fd_ >= 0 && in_fd_ != out_fd_) ::close(in_fd_);
}

long SerialLink::read_some(std::span<std::uint8_t> out) noexcept {
  if (in_fd_ < 0) return 0;
  const ssize_t n = ::read(in_fd_, out.data(), out.size());
  if (n >= 0) return static_cast<long>(n);
  if (errno == EAGAIN || errno == EINTR) return 0;
  error_ = std::string("read: ") + std::strerror(errno);
  return -1;
}

WriteStatus SerialLink::write_all(std::string_view bytes, std::int64_t timeout_ns) noexcept {
  if (out_fd_ < 0) return WriteStatus::kError;
  if (pty_slave_fd_ >= 0) {
    // Nobody may be reading the pty: what waits in the slave's input queue is stale. Make room
    // for the new epoch by discarding it (a client then sees fresh epochs, never old ones).
    int pending = 0;
    if (ioctl(pty_slave_fd_, FIONREAD, &pending) == 0 &&
        pending + static_cast<long>(bytes.size()) > kPtyQueueBytes) {
      tcflush(pty_slave_fd_, TCIFLUSH);
      ++stale_flushes_;
    }
  }
  // All or nothing: an epoch is dropped before a byte is written when the line cannot take it
  // within the timeout; a write that has begun is finished (a torn sentence would be read as a
  // fix by some controllers) unless the device stops taking bytes for a whole second more.
  const std::int64_t deadline = now_ns() + timeout_ns;
  const std::int64_t hard_deadline = deadline + 1'000'000'000;
  std::size_t done = 0;
  bool reflushed = false;
  while (done < bytes.size()) {
    const ssize_t n = ::write(out_fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR) {
      error_ = std::string("write: ") + std::strerror(errno);
      return WriteStatus::kError;
    }
    // A pty full although its queue was made room for: FIONREAD does not count what the kernel
    // has yet to hand from the master's flip buffer to the slave's queue (a work queue, late on
    // a loaded machine), so stale bytes still arrived. Nobody is reading; discard them and this
    // epoch's own start with them, and write the epoch again whole (once per epoch).
    if (pty_slave_fd_ >= 0 && !reflushed) {
      reflushed = true;
      tcflush(pty_slave_fd_, TCIFLUSH);
      ++stale_flushes_;
      done = 0;
      continue;
    }
    const std::int64_t t = now_ns();
    if (t >= deadline && done == 0) return WriteStatus::kDropped;
    if (t >= hard_deadline) {
      error_ = "write: the device stopped taking bytes mid-epoch";
      return WriteStatus::kError;
    }
    const std::int64_t left = (done == 0 ? deadline : hard_deadline) - t;
    pollfd p{out_fd_, POLLOUT, 0};
    ::poll(&p, 1, static_cast<int>(left / 1'000'000) + 1);
  }
  return WriteStatus::kOk;
}

double SerialLink::line_seconds(std::size_t n) const {
  return line_ && baud_ > 0 ? 10.0 * static_cast<double>(n) / baud_ : 0.0;
}

}  // namespace lps::serial
