#pragma once
// Runs a helper program for an integration test (roscore, a ROS node, a probe script) in a
// process group of its own, with extra environment and its output in a file; on destruction
// it signals the whole group (a roscore's rosmaster and rosout too) and reaps it.
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace uvdar::test {

class ChildProcess {
 public:
  ChildProcess(std::vector<std::string> argv, std::vector<std::pair<std::string, std::string>> env,
               std::string output_path)
      : output_path_(std::move(output_path)) {
    pid_ = ::fork();
    if (pid_ == 0) {
      ::setpgid(0, 0);
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a killed test leaves no helper behind
      for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
      const int out = ::open(output_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(out, 1);
      ::dup2(out, 2);
      std::vector<char*> args;
      for (auto& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      std::_Exit(127);
    }
    if (pid_ > 0) ::setpgid(pid_, pid_);  // also here: no race with the first kill below
    pgid_ = pid_;
  }
  ~ChildProcess() { stop(SIGTERM, std::chrono::seconds(20)); }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // Signals the process group; escalates to SIGKILL after `grace`, and kills whatever the
  // leader left behind in its group. Returns the leader's exit code (-1 after a signal, -2
  // if it had to be killed).
  int stop(int sig, std::chrono::milliseconds grace) {
    if (pgid_ <= 0) return exit_code_;
    if (running()) {
      ::kill(-pgid_, sig);
      if (wait_exit(grace) == -2) {
        ::kill(-pgid_, SIGKILL);
        wait_exit(std::chrono::seconds(10));
        exit_code_ = -2;
      }
    }
    ::kill(-pgid_, SIGKILL);
    pgid_ = -1;
    return exit_code_;
  }
  // Waits for the process to exit; its exit code, -1 after a signal, -2 on timeout.
  int wait_exit(std::chrono::milliseconds timeout) {
    if (pid_ <= 0) return exit_code_;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    do {
      if (!running()) return exit_code_;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    } while (std::chrono::steady_clock::now() < deadline);
    return -2;
  }
  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) != pid_) return true;
    pid_ = -1;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return false;
  }
  std::string output() const {
    std::ifstream in(output_path_);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

 private:
  std::string output_path_;
  pid_t pid_ = -1;
  pid_t pgid_ = -1;
  int exit_code_ = -1;
};

}  // namespace uvdar::test
