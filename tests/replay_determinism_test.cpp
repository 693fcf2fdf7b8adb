// Replay as fast as possible (speed = 0) is reproducible: the real uvdar-rx binary, run
// three times on one recording (once with a busy loop on every core beside it), sends the
// same reports every time, field for field, but for the host-clock stamps. Received
// through the client library on loopback, so a report the kernel drops is seen (a gap in
// the datagram sequence) and that run is repeated; a report the daemon never sends (a
// frame missing from a loss-free stream) fails the test.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "daemon_process.hpp"
#include "drivers/recording.hpp"
#include "fakes/frame_renderer.hpp"
#include "fakes/scenario.hpp"
#include "protocol/client.hpp"

using namespace uvdar;
using test::DaemonProcess;

namespace {

// Moving transmitters at 8-20 m with drifting clocks, trigger jitter, missed triggers and
// dropped frames: tracks move (ROIs follow predictions), dim LEDs need the probes, and the
// gaps make the detector extrapolate predictions over more than one frame.
constexpr const char* kScenario = R"(title = "determinism"
frames = 240
short_frames_per_step = 240
seed = 909
[timing]
exposure_us = 1000
trigger_jitter_us = 150
missed_trigger_probability = 0.03
frame_drop_probability = 0.01
[background]
level = 6
[[transmitter]]
distance_m = 8
lateral_m = -0.8
signals = [0, 1, -1, -1]
clock_ppm = 5000
velocity = [0.3, 0.0, 0.0]
[[transmitter]]
distance_m = 12
lateral_m = 1.0
height_m = -0.3
signals = [4, 5, -1, -1]
clock_ppm = -3000
clock_phase_bits = 6.4
velocity = [-0.25, 0.05, 0.0]
[[transmitter]]
distance_m = 20
lateral_m = 0.2
height_m = 0.4
heading_deg = 45
signals = [8, 9, 10, -1]
clock_phase_bits = 2.7
)";

// Writes the scenario as a recording; returns the recorded trigger sequence numbers.
std::vector<std::uint64_t> make_recording(const std::string& dir) {
  fakes::ScenarioResult sr = fakes::parse_scenario(kScenario, "determinism");
  EXPECT_TRUE(sr.ok()) << (sr.errors.empty() ? "" : sr.errors.front());
  const fakes::Scenario& sc = sr.scenario;
  std::shared_ptr<const pipeline::CameraModel> model = pipeline::make_ocam(pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "b").calib);
  auto scene = std::make_shared<fakes::SceneModel>(sc.build(true), pipeline::CodeBook::builtin_l12(), model);
  fakes::FrameRenderer renderer(scene);
  std::vector<std::uint8_t> frame(std::size_t(renderer.width()) * std::size_t(renderer.height()));
  std::vector<fakes::LedTruth> truth;
  drivers::RecordingWriter writer;
  EXPECT_EQ(writer.open(dir), "");
  std::vector<std::uint64_t> seqs;
  for (std::uint64_t seq = 0; seq < std::uint64_t(sc.total_frames(true)); ++seq) {
    if (scene->trigger_missed(seq) || scene->frame_dropped(seq)) continue;
    renderer.render(seq, frame.data(), truth);
    const std::int64_t t_ns = 1'700'000'000'000'000'000 + std::int64_t(scene->trigger_time(seq) * 1e9);
    EXPECT_EQ(writer.write({frame.data(), renderer.width(), renderer.height(), renderer.width()}, seq, t_ns, 1000), "");
    seqs.push_back(seq);
  }
  return seqs;
}

// Every field of a report but the host-clock stamps (t_trigger_mono_ns is the host's
// clock when replaying as fast as possible; t_delivered_mono_ns and t_sent_real_ns always
// are). Floats in hex: equal means bit for bit.
std::string canonical(const protocol::FrameReport& r) {
  const auto& h = r.header;
  char buf[256];
  std::snprintf(buf, sizeof buf, "cam %u seq %" PRIu64 " t %" PRId64 " flags %u parts %u targets %u |", h.camera_id,
                h.trigger_seq, h.t_trigger_real_ns, h.flags, h.part_count, h.total_targets);
  std::string s = buf;
  for (const auto& t : r.targets) {
    std::snprintf(buf, sizeof buf, " [%u %d %d %a %a,%a %a,%a,%a %a,%a,%a %u %u %u]", t.track_id, t.signal_id,
                  t.target_id, double(t.confidence), double(t.x), double(t.y), double(t.bearing_camera[0]),
                  double(t.bearing_camera[1]), double(t.bearing_camera[2]), double(t.bearing_body[0]),
                  double(t.bearing_body[1]), double(t.bearing_body[2]), t.peak, t.flags, t.age_frames);
    s += buf;
  }
  return s;
}

struct ReplayRun {
  std::vector<std::string> reports;
  std::vector<std::uint64_t> seqs;
  std::size_t with_ids = 0;  // reports with at least one decoded ID
  bool end_of_stream = false;
  std::uint64_t eos_frames = 0;
  std::uint64_t lost_datagrams = 0, incomplete_frames = 0;
  int exit_code = -3;
  std::string log;
  [[nodiscard]] bool kernel_lost_some() const { return lost_datagrams > 0 || incomplete_frames > 0 || !end_of_stream; }
};

ReplayRun replay_once(const std::string& dir) {
  const std::uint16_t port = test::free_udp_port();
  DaemonProcess d("[daemon]\nwait_for_subscriber = true\n[network]\nbind = \"127.0.0.1\"\nport = " +
                  std::to_string(port) + "\n[[camera]]\nbackend = \"replay\"\n[camera.replay]\npath = \"" + dir +
                  "\"\nspeed = 0\n");
  protocol::Client client(test::client_options(port));
  ReplayRun run;
  EXPECT_EQ(client.open(), "");
  // Until end-of-stream; or, should the kernel drop that last datagram, until the daemon
  // has exited and nothing more arrives.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  auto last_datagram = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() < deadline) {
    auto ev = client.poll(std::chrono::milliseconds(100));
    if (!ev) {
      if (d.wait_exit(std::chrono::milliseconds(0)) != -2 &&
          std::chrono::steady_clock::now() - last_datagram > std::chrono::seconds(2))
        break;
      continue;
    }
    last_datagram = std::chrono::steady_clock::now();
    if (auto* r = std::get_if<protocol::FrameReport>(&*ev)) {
      run.reports.push_back(canonical(*r));
      run.seqs.push_back(r->header.trigger_seq);
      bool decoded = false;
      for (const auto& t : r->targets) decoded |= t.signal_id >= 0;
      run.with_ids += decoded;
    } else if (auto* e = std::get_if<protocol::EndOfStream>(&*ev)) {
      run.end_of_stream = true;
      run.eos_frames = e->frames;
      break;
    }
  }
  run.lost_datagrams = client.stats().lost_datagrams;
  run.incomplete_frames = client.stats().incomplete_frames;
  run.exit_code = d.wait_exit(std::chrono::seconds(10));
  run.log = d.log();
  return run;
}

// A busy loop per core, in child processes, for as long as it lives.
class CpuHog {
 public:
  CpuHog() {
    const unsigned n = std::max(1u, std::thread::hardware_concurrency());
    for (unsigned i = 0; i < n; ++i) {
      const pid_t pid = ::fork();
      if (pid == 0) {
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);
        volatile std::uint64_t spin = 0;
        for (;;) spin = spin + 1;
      }
      if (pid > 0) pids_.push_back(pid);
    }
  }
  ~CpuHog() {
    for (pid_t p : pids_) ::kill(p, SIGKILL);
    for (pid_t p : pids_) ::waitpid(p, nullptr, 0);
  }
  [[nodiscard]] std::size_t size() const { return pids_.size(); }
  CpuHog(const CpuHog&) = delete;
  CpuHog& operator=(const CpuHog&) = delete;

 private:
  std::vector<pid_t> pids_;
};

// Replays until a run arrives whole (the kernel may drop datagrams on loopback when the
// receiver is starved; such a run says nothing about the daemon and is repeated).
ReplayRun complete_replay(const std::string& dir, const std::vector<std::uint64_t>& recorded, const char* what) {
  constexpr int kAttempts = 4;
  ReplayRun run;
  for (int attempt = 1; attempt <= kAttempts; ++attempt) {
    run = replay_once(dir);
    if (!run.kernel_lost_some()) break;
    std::fprintf(stderr, "%s, attempt %d: %" PRIu64 " datagrams lost, %" PRIu64 " frames incomplete, end of stream %s: repeated\n",
                 what, attempt, run.lost_datagrams, run.incomplete_frames, run.end_of_stream ? "received" : "missing");
  }
  EXPECT_FALSE(run.kernel_lost_some()) << what << ": every one of " << kAttempts
                                        << " attempts lost datagrams on loopback; nothing to compare\n" << run.log;
  EXPECT_EQ(run.exit_code, 0) << what << "\n" << run.log;
  if (!run.kernel_lost_some()) {
    // Nothing was lost on the way, so every missing frame is one the daemon dropped.
    EXPECT_EQ(run.seqs, recorded) << what << ": the daemon did not report every recorded frame once, in order\n" << run.log;
    EXPECT_EQ(run.eos_frames, recorded.size()) << what << ": end-of-stream frame count";
  }
  return run;
}

void expect_same_stream(const ReplayRun& a, const ReplayRun& b, const char* what) {
  const std::size_t n = std::min(a.reports.size(), b.reports.size());
  std::size_t first_diff = n;
  std::size_t differing = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (a.reports[i] != b.reports[i]) {
      if (first_diff == n) first_diff = i;
      ++differing;
    }
  EXPECT_EQ(a.reports.size(), b.reports.size()) << what;
  EXPECT_EQ(differing, 0u) << what << ": " << differing << " of " << n << " reports differ; the first, report " << first_diff
                           << ":\n  first run: " << (first_diff < n ? a.reports[first_diff] : "")
                           << "\n  this run:  " << (first_diff < n ? b.reports[first_diff] : "");
}

// The recording's directory, removed however the test ends (it holds some 80 MB).
struct TempDir {
  std::string path;
  explicit TempDir(std::string p) : path(std::move(p)) { std::filesystem::remove_all(path); }
  ~TempDir() { std::filesystem::remove_all(path); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

}  // namespace

TEST(DaemonReplayDeterminism, SpeedZeroGivesIdenticalReportsEveryRunAlsoUnderCpuLoad) {
  const TempDir tmp(test::temp_path("determinism-recording"));
  const std::string& dir = tmp.path;
  const std::vector<std::uint64_t> recorded = make_recording(dir);
  ASSERT_GT(recorded.size(), 200u);
  ASSERT_LT(recorded.size(), 240u) << "the scenario has gaps";

  const ReplayRun first = complete_replay(dir, recorded, "run 1");
  const ReplayRun second = complete_replay(dir, recorded, "run 2");
  ReplayRun loaded;
  {
    CpuHog hog;
    ASSERT_GT(hog.size(), 0u);
    loaded = complete_replay(dir, recorded, "run 3 (a busy loop on every core beside it)");
  }
  // The stream must say something for the comparison to mean anything.
  EXPECT_GT(first.with_ids, recorded.size() / 2) << "most reports carry decoded IDs";

  expect_same_stream(first, second, "run 2 against run 1");
  expect_same_stream(first, loaded, "run 3 (under load) against run 1");
}
