// The daemon's watchdog pings (WATCHDOG=1) follow the pipeline's progress: with the test hook
// that freezes the detector thread, they stop while STATUS= goes on; systemd would then kill
// and restart the service (tests/systemd/boot_test.sh sees that under real systemd).
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <string>

#include "tests/daemon_process.hpp"

namespace uvdar {
namespace {

using test::DaemonProcess;

// Plays systemd's notify socket.
class NotifySocket {
 public:
  NotifySocket() : path_(test::temp_path("watchdog-notify.sock")) {
    ::unlink(path_.c_str());
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path_.c_str(), sizeof addr.sun_path - 1);
    bound_ = ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  }
  ~NotifySocket() {
    ::close(fd_);
    ::unlink(path_.c_str());
  }
  [[nodiscard]] bool bound() const { return bound_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  // The next datagram, or empty after `timeout`.
  std::string next(std::chrono::milliseconds timeout) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, int(timeout.count())) <= 0) return {};
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    return n > 0 ? std::string(buf, std::size_t(n)) : std::string();
  }

 private:
  std::string path_;
  int fd_ = -1;
  bool bound_ = false;
};

DaemonProcess start_daemon(const NotifySocket& sock, const char* freeze_after_s) {
  const std::uint16_t port = test::free_udp_port();
  std::vector<std::pair<std::string, std::string>> env = {
      {"NOTIFY_SOCKET", sock.path()}, {"WATCHDOG_USEC", "3000000"}, {"WATCHDOG_PID", "$PID"}};
  if (freeze_after_s) env.emplace_back("UVDAR_TEST_FREEZE_DETECTOR_AFTER_S", freeze_after_s);
  return DaemonProcess("[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) +
                           "\n[[camera]]\nbackend = \"fake\"\n",
                       {}, env);
}

// Reads notifications until `quiet_statuses` STATUS= datagrams in a row came without a
// WATCHDOG=1 between them (true), or the deadline passed (false). Counts pings seen before.
bool wait_for_pings_to_stop(NotifySocket& sock, int quiet_statuses, std::chrono::seconds within, int& pings) {
  const auto deadline = std::chrono::steady_clock::now() + within;
  int quiet = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    const std::string msg = sock.next(std::chrono::milliseconds(200));
    if (msg.find("WATCHDOG=1") != std::string::npos) {
      ++pings;
      quiet = 0;
    } else if (msg.find("STATUS=") != std::string::npos && ++quiet >= quiet_statuses) {
      return true;
    }
  }
  return false;
}

TEST(DaemonWatchdog, FrozenDetectorStopsThePingsWhileStatusGoesOn) {
  NotifySocket sock;
  ASSERT_TRUE(sock.bound());
  DaemonProcess d = start_daemon(sock, "2");
  int pings = 0;
  // The stall limit is half of WATCHDOG_USEC (1.5 s); then 5 status ticks (5 s, more than the
  // 3-s watchdog systemd would allow) pass without a ping.
  EXPECT_TRUE(wait_for_pings_to_stop(sock, 5, std::chrono::seconds(30), pings))
      << "WATCHDOG=1 went on with the detector thread frozen\n" << d.log();
  EXPECT_GT(pings, 0) << "no WATCHDOG=1 before the freeze\n" << d.log();
  EXPECT_NE(d.log().find("test hook UVDAR_TEST_FREEZE_DETECTOR_AFTER_S"), std::string::npos) << d.log();
  ::kill(d.pid(), SIGKILL);  // its detector thread never returns: SIGTERM would wait on it
  d.wait_exit(std::chrono::seconds(10));
}

// The control: without the hook, the same reading sees the pings go on.
TEST(DaemonWatchdog, RunningPipelineKeepsPinging) {
  NotifySocket sock;
  ASSERT_TRUE(sock.bound());
  DaemonProcess d = start_daemon(sock, nullptr);
  int pings = 0;
  EXPECT_FALSE(wait_for_pings_to_stop(sock, 3, std::chrono::seconds(8), pings)) << d.log();
  EXPECT_GE(pings, 5) << d.log();
  EXPECT_EQ(d.stop(), 0);
}

TEST(DaemonWatchdog, BadHookValueIsAConfigError) {
  NotifySocket sock;
  DaemonProcess d = start_daemon(sock, "soon");
  EXPECT_EQ(d.wait_exit(std::chrono::seconds(10)), 2);
  EXPECT_NE(d.log().find("UVDAR_TEST_FREEZE_DETECTOR_AFTER_S='soon' must be a number of seconds"), std::string::npos)
      << d.log();
}

}  // namespace
}  // namespace uvdar
