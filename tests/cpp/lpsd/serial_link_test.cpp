// The serial link over a real pseudo-terminal: what lpsd writes arrives at a client opening the
// link path; what the client writes comes out of read_some; nobody reading never blocks.
#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <string>

#include "serial/serial_link.hpp"

namespace {

using lps::serial::LinkError;
using lps::serial::SerialLink;
using lps::serial::WriteStatus;

std::string temp_link() {
  return "/tmp/lps_test_pty_" + std::to_string(::getpid()) + "_" +
         std::to_string(std::chrono::steady_clock::now().time_since_epoch().count());
}

std::string read_for(int fd, std::size_t want, int timeout_ms) {
  std::string got;
  char buf[4096];
  while (got.size() < want) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) break;
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) break;
    got.append(buf, static_cast<std::size_t>(n));
  }
  return got;
}

int open_client(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY);
  if (fd >= 0) {
    termios t{};
    tcgetattr(fd, &t);
    cfmakeraw(&t);
    tcsetattr(fd, TCSANOW, &t);
  }
  return fd;
}

TEST(SerialLink, PtyCarriesBothDirectionsAndRemovesItsLink) {
  const std::string link = temp_link();
  {
    SerialLink l = SerialLink::open_pty(link, 115200);
    struct stat st {};
    ASSERT_EQ(::lstat(link.c_str(), &st), 0);
    EXPECT_TRUE(S_ISLNK(st.st_mode));
    const int c = open_client(link);
    ASSERT_GE(c, 0);
    const std::string epoch = "$GNGGA,1*00\r\n$GNRMC,2*00\r\n";
    ASSERT_EQ(l.write_all(epoch, 50'000'000), WriteStatus::kOk);
    EXPECT_EQ(read_for(c, epoch.size(), 1000), epoch);  // raw: CR LF untouched
    const std::string req = "$PLPSC,VERSION*2A\r\n";
    ASSERT_EQ(::write(c, req.data(), req.size()), static_cast<ssize_t>(req.size()));
    std::string got;
    std::uint8_t buf[256];
    for (int i = 0; i < 100 && got.size() < req.size(); ++i) {
      const long n = l.read_some(buf);
      ASSERT_GE(n, 0);
      got.append(reinterpret_cast<char*>(buf), static_cast<std::size_t>(n));
      if (n == 0) ::usleep(2000);
    }
    EXPECT_EQ(got, req);
    ::close(c);
  }
  struct stat st {};
  EXPECT_NE(::lstat(link.c_str(), &st), 0) << "the link outlived the SerialLink";
}

TEST(SerialLink, NobodyReadingNeverBlocksAndALateClientSeesFreshEpochs) {
  const std::string link = temp_link();
  SerialLink l = SerialLink::open_pty(link, 115200);
  const std::string epoch(300, 'x');
  int written = 0;
  for (int i = 0; i < 200; ++i) {  // 60 kB into a pty nobody reads (a blocked write hangs here)
    const WriteStatus s = l.write_all(epoch, 20'000'000);
    ASSERT_NE(s, WriteStatus::kError) << l.error();
    written += s == WriteStatus::kOk;
  }
  // Without discarding, everything after the first ~4 KiB (13 epochs) would be dropped.
  EXPECT_GT(written, 150) << "stale output was not discarded to make room";
  EXPECT_GT(l.stale_flushes(), 0u);
  const int c = open_client(link);
  ASSERT_GE(c, 0);
  const std::string fresh = "$GNGGA,fresh*00\r\n";
  ASSERT_EQ(l.write_all(fresh, 50'000'000), WriteStatus::kOk);
  const std::string got = read_for(c, 1 << 20, 200);
  // Bounded: what the tty layer holds, not the 60 kB written. That is its 4 KiB line buffer and
  // what sits in the flip buffer, which the kernel hands to the line discipline from a work
  // queue: FIONREAD does not count it, so on a loaded machine more of it survives the flush
  // (13.5 kB seen in a CI run, 4-8 KiB when idle).
  EXPECT_LE(got.size(), 32768u + fresh.size()) << "stale output was not discarded";
  EXPECT_EQ(got.substr(got.size() - fresh.size()), fresh);
  ::close(c);
}

TEST(SerialLink, RefusesUnsupportedBaudsAndMissingPortsByName) {
  try {
    SerialLink::open_device("/dev/null", 12345);
    FAIL();
  } catch (const LinkError& e) {
    EXPECT_NE(std::string(e.what()).find("12345"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("921600"), std::string::npos);  // the supported list
  }
  try {
    SerialLink::open_device("/dev/ttyNOPE9", 115200);
    FAIL();
  } catch (const LinkError& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/ttyNOPE9"), std::string::npos);
  }
  for (int b : {9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600})
    EXPECT_TRUE(lps::serial::supported_baud(b)) << b;
}

TEST(SerialLink, RefusesToReplaceARegularFileWithItsLink) {
  const std::string path = temp_link();
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fclose(f);
  }
  EXPECT_THROW(SerialLink::open_pty(path, 115200), LinkError);
  struct stat st {};
  ASSERT_EQ(::lstat(path.c_str(), &st), 0);
  EXPECT_TRUE(S_ISREG(st.st_mode));
  ::unlink(path.c_str());
}

}  // namespace

namespace {

TEST(SerialLink, ADeviceIsSetRawAtTheRequestedBaud) {
  // A pty's slave is a real kernel tty: termios applies to it as to /dev/ttyUSB0.
  const int master = posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(grantpt(master), 0);
  ASSERT_EQ(unlockpt(master), 0);
  char name[128] = {};
  ASSERT_EQ(ptsname_r(master, name, sizeof name), 0);
  for (const int baud : {9600, 115200, 921600}) {
    SerialLink l = SerialLink::open_device(name, baud);
    ASSERT_GE(l.input_fd(), 0);
    termios t{};
    ASSERT_EQ(tcgetattr(l.input_fd(), &t), 0);
    const speed_t want = baud == 9600 ? B9600 : baud == 115200 ? B115200 : B921600;
    EXPECT_EQ(cfgetospeed(&t), want) << baud;
    EXPECT_EQ(t.c_lflag & (ICANON | ECHO | ISIG), 0u) << "not raw";
    EXPECT_EQ(t.c_oflag & OPOST, 0u) << "output post-processing would turn LF into CR LF";
    EXPECT_EQ(t.c_cflag & CSIZE, static_cast<tcflag_t>(CS8));
    EXPECT_EQ(t.c_cflag & (PARENB | CSTOPB | CRTSCTS), 0u) << "not 8N1 without flow control";
    EXPECT_DOUBLE_EQ(l.line_seconds(100), 1000.0 / baud);
    // Bytes written go out unchanged.
    const std::string epoch = "$GNHDT,90.000,T*1B\r\n";
    ASSERT_EQ(l.write_all(epoch, 50'000'000), WriteStatus::kOk);
    EXPECT_EQ(read_for(master, epoch.size(), 1000), epoch);
  }
  ::close(master);
}

}  // namespace
