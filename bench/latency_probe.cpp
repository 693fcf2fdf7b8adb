// End-to-end latency probe: runs the real uvdar-rx on its fake camera, subscribes over
// loopback and measures, per frame report, CLOCK_MONOTONIC at reception minus the frame's
// delivery time stamped by the capture thread (t_delivered_mono_ns). Same host, same
// clock: no synchronisation needed. Prints p50 / p99 / max.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "drivers/time_util.hpp"
#include "protocol/client.hpp"

int main(int argc, char** argv) {
  const std::string daemon = argc > 1 ? argv[1] : "build/release/daemon/uvdar-rx";
  const int frames = argc > 2 ? std::atoi(argv[2]) : 600;
  const double rate = argc > 3 ? std::atof(argv[3]) : 60;
  const std::uint16_t port = 24977;
  const std::string cfg = "/tmp/uvdar-latency-" + std::to_string(getpid()) + ".toml";
  std::ofstream(cfg) << "[daemon]\nwait_for_subscriber = true\nlog_level = \"warn\"\n[network]\nbind = \"127.0.0.1\"\nport = "
                     << port << "\n[[camera]]\nbackend = \"fake\"\n[camera.clock]\nrate_hz = " << rate << "\n";
  const pid_t pid = fork();
  if (pid == 0) {
    execl(daemon.c_str(), daemon.c_str(), "--config", cfg.c_str(), nullptr);
    std::perror("exec uvdar-rx");
    _exit(127);
  }
  uvdar::protocol::ClientOptions opt;
  opt.daemon_port = port;
  uvdar::protocol::Client client(opt);
  if (auto err = client.open(); !err.empty()) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  std::vector<double> us;
  const std::int64_t deadline = uvdar::drivers::mono_ns() + std::int64_t(frames / rate * 1e9) + 5'000'000'000;
  while (int(us.size()) < frames && uvdar::drivers::mono_ns() < deadline) {
    auto ev = client.poll(std::chrono::milliseconds(100));
    if (!ev) continue;
    if (auto* r = std::get_if<uvdar::protocol::FrameReport>(&*ev)) {
      const std::int64_t now = uvdar::drivers::mono_ns();
      if (r->header.trigger_seq >= 30) us.push_back(double(now - r->header.t_delivered_mono_ns) / 1000.0);
    }
  }
  kill(pid, SIGTERM);
  waitpid(pid, nullptr, 0);
  std::remove(cfg.c_str());
  if (us.empty()) {
    std::fprintf(stderr, "no frame reports received\n");
    return 1;
  }
  std::sort(us.begin(), us.end());
  auto pct = [&](double p) { return us[std::min(us.size() - 1, std::size_t(p * double(us.size())))]; };
  std::printf("latency frame delivered -> datagram received (loopback, %zu frames at %.0f Hz): p50 %.1f us, p99 %.1f us, max %.1f us\n",
              us.size(), rate, pct(0.5), pct(0.99), us.back());
  return 0;
}
