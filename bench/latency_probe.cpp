// End-to-end latency probe: runs the real uvdar-rx on its fake camera, subscribes over
// loopback and measures, per frame report, CLOCK_MONOTONIC at reception minus
// - the frame's delivery time stamped by the capture thread (t_delivered_mono_ns): the
//   receiver's own latency, from the camera handing over the frame to the datagram in the
//   subscriber's socket;
// - the trigger edge (t_trigger_mono_ns): the same plus the fake camera's rendering, which
//   a real camera replaces with its exposure and readout.
// Same host, same clock: no synchronisation needed. Prints p50 / p99 / max of both, and the
// CPU time each daemon thread used per second of the run (/proc/PID/task/*/stat), so the
// cost of the consumers' spin before they sleep is measured beside the latency it buys.
//
// usage: uvdar_latency_probe [daemon] [frames] [rate_hz] [realtime_priority] [web]
//   realtime_priority > 0 runs the pipeline threads SCHED_FIFO (as the systemd unit does);
//   needs root or CAP_SYS_NICE. bench/latency_under_load.sh runs it beside stress-ng.
//   web = 1 turns the live view on and polls it as an open page does (state every 200 ms,
//   each new frame), so that the cost of the page shows in the same figures.
#include <dirent.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <thread>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "drivers/time_util.hpp"
#include "protocol/client.hpp"
#include "tests/raw_http.hpp"  // the page's requests, over a raw socket

namespace {

// CPU time in ns per thread name ("uvdar-det0", ...), summed over same names: the first
// field of /proc/PID/task/TID/schedstat (ns resolution, where stat has 10 ms ticks).
std::map<std::string, long> thread_cpu_ns(pid_t pid) {
  std::map<std::string, long> out;
  const std::string dir = "/proc/" + std::to_string(pid) + "/task";
  DIR* d = opendir(dir.c_str());
  if (!d) return out;
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] == '.') continue;
    std::ifstream f(dir + "/" + e->d_name + "/stat");
    std::string line;
    if (!std::getline(f, line)) continue;
    const auto open = line.find('('), close = line.rfind(')');
    if (open == std::string::npos || close == std::string::npos) continue;
    const std::string name = line.substr(open + 1, close - open - 1);
    std::ifstream sched(dir + "/" + e->d_name + "/schedstat");
    long run_ns = 0;
    if (sched >> run_ns) out[name] += run_ns;
  }
  closedir(d);
  return out;
}

struct Percentiles {
  double p50, p99, max;
};
Percentiles percentiles(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  auto at = [&](double p) { return v[std::min(v.size() - 1, std::size_t(p * double(v.size())))]; };
  return {at(0.5), at(0.99), v.back()};
}

}  // namespace

int main(int argc, char** argv) {
  const std::string daemon = argc > 1 ? argv[1] : "build/release/daemon/uvdar-rx";
  const int frames = argc > 2 ? std::atoi(argv[2]) : 600;
  const double rate = argc > 3 ? std::atof(argv[3]) : 60;
  const int rt_priority = argc > 4 ? std::atoi(argv[4]) : 0;
  const bool web = argc > 5 && std::atoi(argv[5]) != 0;
  const std::uint16_t port = std::uint16_t(24000 + getpid() % 1000);
  const std::uint16_t web_port = std::uint16_t(port + 1000);
  const std::string cfg = "/tmp/uvdar-latency-" + std::to_string(getpid()) + ".toml";
  std::ofstream(cfg) << "[daemon]\nwait_for_subscriber = true\nlog_level = \"warn\"\nrealtime_priority = " << rt_priority
                     << "\n[network]\nbind = \"127.0.0.1\"\nport = " << port << "\n[web]\nenabled = " << (web ? "true" : "false")
                     << "\nport = " << web_port << "\n[[camera]]\nbackend = \"fake\"\n[camera.clock]\nrate_hz = "
                     << rate << "\n";
  const pid_t pid = fork();
  if (pid == 0) {
    execl(daemon.c_str(), daemon.c_str(), "--config", cfg.c_str(), nullptr);
    std::perror("exec uvdar-rx");
    _exit(127);
  }
  // The subscriber (a flight controller's receiving task) runs at the daemon's priority too:
  // otherwise its own wake-up under load is what this measures.
  if (rt_priority > 0) {
    sched_param sp{};
    sp.sched_priority = rt_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) std::perror("probe: SCHED_FIFO");
  }
  uvdar::protocol::ClientOptions opt;
  opt.daemon_port = port;
  opt.kernel_timestamps = true;
  uvdar::protocol::Client client(opt);
  if (auto err = client.open(); !err.empty()) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  std::vector<double> delivered_us, edge_us, encoded_us, queued_us;
  timespec rt_ts{}, mono_ts{};
  clock_gettime(CLOCK_REALTIME, &rt_ts);
  clock_gettime(CLOCK_MONOTONIC, &mono_ts);
  // CLOCK_REALTIME - CLOCK_MONOTONIC, to place t_sent_real_ns on the monotonic clock.
  const std::int64_t real_minus_mono = (std::int64_t(rt_ts.tv_sec) - std::int64_t(mono_ts.tv_sec)) * 1'000'000'000 +
                                       (std::int64_t(rt_ts.tv_nsec) - std::int64_t(mono_ts.tv_nsec));
  std::map<std::string, long> cpu_start;
  std::int64_t t_start = 0;
  std::uint64_t frames_start = 0, frames_end = 0;
  // An open page: the browser's requests, over a raw socket.
  std::atomic<bool> stop_page{false};
  std::atomic<long> page_frames{0};
  std::thread page;
  if (web) page = std::thread([&] {
    std::string last;
    while (!stop_page.load()) {
      const auto state = uvdar::test::http_get(web_port, "/api/state");
      const std::size_t at = state.body.find("\"image\":{\"seq\":");
      const std::string seq = at == std::string::npos ? "" : state.body.substr(at + 16, state.body.find(',', at) - at - 16);
      if (!seq.empty() && seq != last && uvdar::test::http_get(web_port, "/api/frame?camera=0").status == 200) {
        last = seq;
        ++page_frames;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  const std::int64_t deadline = uvdar::drivers::mono_ns() + std::int64_t(frames / rate * 1e9) + 10'000'000'000;
  while (int(delivered_us.size()) < frames && uvdar::drivers::mono_ns() < deadline) {
    auto ev = client.poll(std::chrono::milliseconds(100));
    if (!ev) continue;
    if (auto* r = std::get_if<uvdar::protocol::FrameReport>(&*ev)) {
      const std::int64_t now = uvdar::drivers::mono_ns();
      if (r->header.trigger_seq < 30) continue;  // start-up
      if (t_start == 0) {
        t_start = now;
        cpu_start = thread_cpu_ns(pid);
        frames_start = r->header.trigger_seq;
      }
      frames_end = r->header.trigger_seq;
      delivered_us.push_back(double(now - r->header.t_delivered_mono_ns) / 1000.0);
      edge_us.push_back(double(now - r->header.t_trigger_mono_ns) / 1000.0);
      queued_us.push_back(double(client.last_receive_real_ns() - real_minus_mono - r->header.t_delivered_mono_ns) / 1000.0);
      encoded_us.push_back(double(r->header.t_sent_real_ns - real_minus_mono - r->header.t_delivered_mono_ns) / 1000.0);
    }
  }
  const double seconds = double(uvdar::drivers::mono_ns() - t_start) / 1e9;
  const std::map<std::string, long> cpu_end = thread_cpu_ns(pid);
  stop_page.store(true);
  if (page.joinable()) page.join();
  kill(pid, SIGTERM);
  waitpid(pid, nullptr, 0);
  std::remove(cfg.c_str());
  if (delivered_us.empty()) {
    std::fprintf(stderr, "no frame reports received\n");
    return 1;
  }
  const Percentiles d = percentiles(delivered_us), e = percentiles(edge_us), c = percentiles(encoded_us),
                    q = percentiles(queued_us);
  std::printf("latency, %zu frames at %.0f Hz, SCHED_FIFO %s:\n", delivered_us.size(), rate,
              rt_priority > 0 ? std::to_string(rt_priority).c_str() : "off");
  std::printf("  frame delivered -> datagram received: p50 %.1f us, p99 %.1f us, max %.1f us\n", d.p50, d.p99, d.max);
  std::printf("  of which delivered -> encoded:     p50 %.1f us, p99 %.1f us, max %.1f us (pipeline threads, then the network thread's wake-up)\n",
              c.p50, c.p99, c.max);
  std::printf("  delivered -> in the subscriber's socket (kernel stamp): p50 %.1f us, p99 %.1f us, max %.1f us\n", q.p50, q.p99,
              q.max);
  std::printf("  trigger edge    -> datagram received: p50 %.1f us, p99 %.1f us, max %.1f us (includes the fake's rendering)\n",
              e.p50, e.p99, e.max);
  const double triggers = double(std::max<std::uint64_t>(1, frames_end - frames_start));
  std::printf("  CPU per thread (%% of one core over %.1f s; us per trigger):", seconds);
  for (const auto& [name, end] : cpu_end) {
    const auto it = cpu_start.find(name);
    const long used = end - (it == cpu_start.end() ? 0 : it->second);
    std::printf(" %s %.2f%% %.1f us;", name.c_str(), 100.0 * double(used) * 1e-9 / std::max(seconds, 1e-9),
                double(used) * 1e-3 / triggers);
  }
  std::printf("\n");
  if (web) {
    const auto enc = cpu_end.find("uvdar-webenc");
    const auto enc0 = cpu_start.find("uvdar-webenc");
    const long enc_ns = enc == cpu_end.end() ? 0 : enc->second - (enc0 == cpu_start.end() ? 0 : enc0->second);
    std::printf("  live view: the page got %ld frames; encoder thread %.2f ms CPU per frame it got\n", page_frames.load(),
                page_frames.load() ? double(enc_ns) * 1e-6 / double(page_frames.load()) : 0.0);
  }
  return 0;
}
