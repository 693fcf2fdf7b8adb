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
#include <cstdlib>
#include <filesystem>
#include <fstream>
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

// A UDP port that was free a moment ago.
inline std::uint16_t free_udp_port() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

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

}  // namespace uvdar::test
