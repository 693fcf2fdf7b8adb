#pragma once
// Runs the real uvdar-rx binary for integration tests: writes its config to a temporary
// file, starts it with extra environment, captures stderr, stops it on destruction.
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "protocol/client.hpp"

namespace uvdar::test {

// A client of the daemon under test on `port`, with a lease that outlives any test pause.
inline protocol::ClientOptions client_options(std::uint16_t port) {
  protocol::ClientOptions o;
  o.daemon_port = port;
  o.lease_ms = 5000;
  return o;
}

// A loopback port of `type` (SOCK_DGRAM, SOCK_STREAM) that was free a moment ago: another
// process may take it before the daemon binds it. start_serving() below retries on another
// port when that happens.
inline std::uint16_t free_port(int type) {
  const int fd = ::socket(AF_INET, type, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}
inline std::uint16_t free_udp_port() { return free_port(SOCK_DGRAM); }

inline std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("uvdar-it-" + std::to_string(::getpid()) + "-" + name)).string();
}

class DaemonProcess {
 public:
  DaemonProcess(const std::string& config_text, std::vector<std::string> extra_args = {},
                std::vector<std::pair<std::string, std::string>> env = {}) {
    static int counter = 0;
    const std::string tag = std::to_string(++counter);
    config_path_ = temp_path("config-" + tag + ".toml");
    log_path_ = temp_path("daemon-" + tag + ".log");
    std::ofstream(config_path_) << config_text;
    pid_ = ::fork();
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a killed test leaves no daemon behind
      for (const auto& [k, v] : env) ::setenv(k.c_str(), v == "$PID" ? std::to_string(::getpid()).c_str() : v.c_str(), 1);
      const int log = ::open(log_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(log, 2);
      ::dup2(log, 1);
      std::vector<std::string> args = {UVDAR_DAEMON_BIN, "--config", config_path_};
      args.insert(args.end(), extra_args.begin(), extra_args.end());
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      std::_Exit(127);
    }
  }
  ~DaemonProcess() {
    stop();
    std::filesystem::remove(config_path_);
    std::filesystem::remove(log_path_);
  }
  // Sends SIGTERM (if still running) and returns the exit status, or -1 on a signal.
  int stop() {
    if (pid_ <= 0) return exit_code_;
    ::kill(pid_, SIGTERM);
    return wait_exit(std::chrono::seconds(10));
  }
  // Waits for the daemon to exit by itself; returns its exit code (-2 on timeout).
  int wait_exit(std::chrono::milliseconds timeout) {
    if (pid_ <= 0) return exit_code_;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        return exit_code_;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -2;
  }
  // Waits until the log contains `text`; false if the daemon exited or time ran out first.
  bool wait_for_log(const std::string& text, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      if (log().find(text) != std::string::npos) return true;
      if (pid_ > 0) {
        int status = 0;
        if (::waitpid(pid_, &status, WNOHANG) == pid_) {
          pid_ = -1;
          exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        }
      }
      if (pid_ <= 0) return log().find(text) != std::string::npos;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  std::string log() const {
    std::ifstream in(log_path_);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  [[nodiscard]] pid_t pid() const { return pid_; }

 private:
  std::string config_path_, log_path_;
  pid_t pid_ = -1;
  int exit_code_ = -1;
};

// A daemon serving protocol v1 on `port` (its log says so), or why it is not.
struct ServingDaemon {
  std::unique_ptr<DaemonProcess> daemon;
  std::uint16_t port = 0;
  std::string why;  // empty when serving
  explicit operator bool() const { return why.empty(); }
};

// Starts the daemon with config_for(port) on a free port and waits (generously: a loaded
// machine or a sanitizer build starts slowly) until it serves. A port taken by another
// process between free_udp_port() and the daemon's bind is no failure: the daemon says
// "cannot bind" and is started again on another port.
inline ServingDaemon start_serving(const std::function<std::string(std::uint16_t)>& config_for,
                                   std::vector<std::string> extra_args = {},
                                   std::vector<std::pair<std::string, std::string>> env = {},
                                   std::chrono::milliseconds timeout = std::chrono::seconds(30)) {
  ServingDaemon s;
  for (int attempt = 0; attempt < 5; ++attempt) {
    s.port = free_udp_port();
    s.daemon = std::make_unique<DaemonProcess>(config_for(s.port), extra_args, env);
    if (s.daemon->wait_for_log("serving protocol v", timeout)) {
      s.why.clear();
      return s;
    }
    s.why = "the daemon did not start serving within " + std::to_string(timeout.count()) + " ms:\n" + s.daemon->log();
    if (s.daemon->log().find("cannot bind UDP") == std::string::npos) return s;
  }
  return s;
}

// The kernel's counters of the UDP socket bound to `port` (from /proc/net/udp): bytes
// waiting in its receive queue, and datagrams dropped because that queue was full.
struct UdpSocketCounters {
  std::uint64_t rx_queue_bytes = 0;
  std::uint64_t drops = 0;
};
inline std::optional<UdpSocketCounters> udp_socket_counters(std::uint16_t port) {
  std::ifstream in("/proc/net/udp");
  std::string line;
  std::getline(in, line);  // the column names
  while (std::getline(in, line)) {
    unsigned sl = 0, local_ip = 0, local_port = 0, rem_ip = 0, rem_port = 0, state = 0;
    unsigned long tx = 0, rx = 0, drops = 0;
    char rest[256] = {};
    if (std::sscanf(line.c_str(), " %u: %8X:%4X %8X:%4X %2X %8lX:%8lX %255[^\n]", &sl, &local_ip, &local_port, &rem_ip,
                    &rem_port, &state, &tx, &rx, rest) != 9 ||
        local_port != port)
      continue;
    // The drops column is the last one.
    std::string r = rest;
    r.erase(r.find_last_not_of(' ') + 1);
    const std::size_t last = r.find_last_of(' ');
    drops = std::stoul(last == std::string::npos ? r : r.substr(last + 1));
    return UdpSocketCounters{rx, drops};
  }
  return std::nullopt;
}

}  // namespace uvdar::test
