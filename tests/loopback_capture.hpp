#pragma once
// A loopback packet capture for tests (dumpcap, shipped with tshark, or tcpdump), the child
// processes it needs, a UDP sender and a temporary directory that removes itself.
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
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace uvdar::test {

using namespace std::chrono_literals;

// The program's path from PATH, or "" if it is not installed.
inline std::string find_program(const std::string& name) {
  const std::string path = std::getenv("PATH") ? std::getenv("PATH") : "/usr/bin:/bin";
  std::size_t start = 0;
  while (start <= path.size()) {
    const std::size_t end = std::min(path.find(':', start), path.size());
    const std::string candidate = path.substr(start, end - start) + "/" + name;
    if (end > start && ::access(candidate.c_str(), X_OK) == 0) return candidate;
    start = end + 1;
  }
  return "";
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A temporary directory for this test's files, removed with everything in it.
struct TempDir {
  std::string path;
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "uvdar-wireshark-XXXXXX").string();
    if (::mkdtemp(tmpl.data())) path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
  std::string operator/(const std::string& name) const { return path + "/" + name; }
};

// A child process with stdout and stderr in files; killed if still running at the end.
class Child {
 public:
  Child(std::vector<std::string> args, const std::string& out, const std::string& err) : err_(err) {
    pid_ = ::fork();
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(o, 1);
      ::dup2(e, 2);
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      std::_Exit(127);
    }
  }
  ~Child() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  // Exit status, -1 if killed by a signal, -2 if still running at the deadline.
  int wait(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (pid_ > 0) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        break;
      }
      if (std::chrono::steady_clock::now() >= deadline) return -2;
      std::this_thread::sleep_for(10ms);
    }
    return code_;
  }
  bool running() { return wait(0ms) == -2; }
  void signal(int sig) {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  std::string err() const { return read_file(err_); }

 private:
  std::string err_;
  pid_t pid_ = -1;
  int code_ = -1;
};

// Runs a program to completion (generous deadline); returns its exit status.
inline int run(const std::vector<std::string>& args, const std::string& out, const std::string& err,
        std::chrono::milliseconds timeout = 120s) {
  Child c(args, out, err);
  return c.wait(timeout);
}

// A UDP socket bound to a loopback port of its own: sends from it (replies come back to it),
// and holds the port for as long as it lives.
class UdpSender {
 public:
  UdpSender() : fd_(::socket(AF_INET, SOCK_DGRAM, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }
  ~UdpSender() { ::close(fd_); }
  void send(std::uint16_t port, const std::vector<std::uint8_t>& d) const {
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(port);
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::sendto(fd_, d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to),
              ssize_t(d.size()));
  }
  [[nodiscard]] std::uint16_t port() const { return port_; }

 private:
  int fd_;
  std::uint16_t port_ = 0;
};

// A loopback capture by dumpcap (shipped with tshark) or tcpdump.
class Capture {
 public:
  Capture(const std::string& pcap, const std::string& err, const std::string& filter) {
    if (const std::string dumpcap = find_program("dumpcap"); !dumpcap.empty()) {
      tool_ = dumpcap;
      child_ = std::make_unique<Child>(std::vector<std::string>{dumpcap, "-i", "lo", "-f", filter, "-P", "-w", pcap},
                                       "/dev/null", err);
    } else if (const std::string tcpdump = find_program("tcpdump"); !tcpdump.empty()) {
      tool_ = tcpdump;
      // -U: each packet is written at once (the test waits for its sentinel in the file).
      child_ = std::make_unique<Child>(std::vector<std::string>{tcpdump, "-i", "lo", "-U", "-n", "-w", pcap, filter},
                                       "/dev/null", err);
    }
  }
  [[nodiscard]] bool have_tool() const { return child_ != nullptr; }
  // Stops the capture (the file is complete); returns the packets the kernel or the tool
  // dropped, or -1 if the tool did not say.
  long stop() {
    child_->signal(SIGINT);
    EXPECT_GE(child_->wait(30s), 0) << tool_ << " did not stop: " << child_->err();
    const std::string e = child_->err();
    long dropped = -1;
    // dumpcap: "Packets received/dropped on interface 'Loopback: lo': 412/0 (...)".
    if (const std::size_t at = e.find("received/dropped on interface"); at != std::string::npos) {
      const std::size_t colon = e.find("': ", at);
      unsigned long rx = 0, drop = 0;
      if (colon != std::string::npos && std::sscanf(e.c_str() + colon + 3, "%lu/%lu", &rx, &drop) == 2) dropped = long(drop);
    }
    // tcpdump: "0 packets dropped by kernel".
    if (const std::size_t at = e.find(" packets dropped by kernel"); at != std::string::npos) {
      const std::size_t start = e.rfind('\n', at);
      dropped = std::atol(e.c_str() + (start == std::string::npos ? 0 : start + 1));
    }
    return dropped;
  }
  [[nodiscard]] std::string log() const { return child_ ? child_->err() : ""; }

  // Sends `datagram` (again every 100 ms: the tool may say it captures before the kernel
  // hands it packets) until the capture file holds it; then the capture has everything sent
  // before it. Returns "" or why not.
  std::string sent_and_captured(const UdpSender& sender, std::uint16_t port, const std::vector<std::uint8_t>& datagram,
                                const std::string& pcap, std::chrono::milliseconds timeout) {
    const std::string needle(datagram.begin(), datagram.end());
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    auto next_send = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() < deadline) {
      if (std::chrono::steady_clock::now() >= next_send) {
        sender.send(port, datagram);
        next_send += 100ms;
      }
      if (read_file(pcap).find(needle) != std::string::npos) return "";
      if (!child_->running())
        return tool_ + " could not capture on lo (run the test as root, or let your user capture: "
                       "sudo dpkg-reconfigure wireshark-common, answer yes, and join group wireshark):\n" + log();
      std::this_thread::sleep_for(20ms);
    }
    return "the capture file never showed the datagram sent to port " + std::to_string(port) + " within " +
           std::to_string(timeout.count()) + " ms:\n" + log();
  }

 private:
  std::string tool_;
  std::unique_ptr<Child> child_;
};

}  // namespace uvdar::test
