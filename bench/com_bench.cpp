// What the message receiver (pipeline/com_receiver.*) adds to the tracker thread, per frame:
// the tracker alone on the same frames is the baseline, run beside it. Two LEDs of one drone
// send our framing on a clock 3000 ppm off the trigger (a bit slips every 333 frames), so
// about half of the frames are read across a slip: the worst case of the receiver's search.
// The maximum of one frame's receiver update is reported too (a period end with a slip).
// The soft-bit pair does the same through 1 ms exposures, whose mixed samples the receiver
// tries both ways; `readings` / 2^24 bounds the false frames to expect in the run.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <vector>

#include "fakes/scene.hpp"
#include "pipeline/code_book.hpp"
#include "pipeline/com_receiver.hpp"
#include "pipeline/tracker.hpp"

namespace {
using namespace uvdar;

struct DriftingDrone {
  static constexpr std::uint64_t kFrames = 6000;  // 18 slips
  pipeline::CodeBook book = pipeline::CodeBook::builtin_l12();
  fakes::TxMessages tx = fakes::make_messages(fakes::MessageFraming::kOurs, 3, 4, 42, 9, book.length());
  std::vector<std::vector<pipeline::DetectedPoint>> frames;
  DriftingDrone() {
    frames.resize(kFrames);
    for (std::uint64_t seq = 0; seq < kFrames; ++seq) {
      const long long k = (long long)std::floor(double(seq + 1) * 1.003 + 0.5);
      for (int led = 0; led < 2; ++led)
        if (fakes::ours_led_bit(book, tx, led, k)) frames[seq].push_back({100.0f + 25.0f * float(led), 300.0f, 200, 0});
    }
  }
};

void BM_TrackerOnly(benchmark::State& s) {
  const DriftingDrone d;
  pipeline::Tracker tracker(d.book, {}, {});
  std::uint64_t seq = 0;
  for (auto _ : s) {
    const auto& pts = d.frames[seq % DriftingDrone::kFrames];
    tracker.update(++seq, {pts.data(), pts.size()});
  }
  s.SetLabel("2 LEDs, ours at 3000 ppm");
}

// The receiver after the tracker, its slowest update() timed with steady_clock.
struct TimedReceiver {
  pipeline::MessageReceiver rx;
  pipeline::FrameMessages out;
  std::uint64_t messages = 0;
  double max_us = 0;
  explicit TimedReceiver(int code_length) : rx(code_length, {}) {}
  void update(std::uint64_t seq, pipeline::Tracker& tracker) {
    const auto t0 = std::chrono::steady_clock::now();
    rx.update(seq, tracker, out);
    const auto t1 = std::chrono::steady_clock::now();
    max_us = std::max(max_us, std::chrono::duration<double, std::micro>(t1 - t0).count());
    messages += out.count;
  }
  void report(benchmark::State& s) const {
    s.counters["messages"] = double(messages);
    s.counters["slipped"] = double(rx.counters().ours_accepted_slipped);
    s.counters["flipped"] = double(rx.counters().ours_accepted_flipped);
    s.counters["readings"] = double(rx.counters().ours_readings);
    s.counters["rx_max_us"] = max_us;
  }
};

void BM_TrackerAndMessageReceiver(benchmark::State& s) {
  const DriftingDrone d;
  pipeline::Tracker tracker(d.book, {}, {});
  TimedReceiver rx(d.book.length());
  std::uint64_t seq = 0;
  for (auto _ : s) {
    const auto& pts = d.frames[seq % DriftingDrone::kFrames];
    tracker.update(++seq, {pts.data(), pts.size()});
    rx.update(seq, tracker);
  }
  rx.report(s);
  s.SetLabel("2 LEDs, ours at 3000 ppm");
}

// The same drone seen through 1 ms exposures (6 % of a bit): around each slip about 20
// frames straddle a bit boundary. LED 0 is bright and saturates, LED 1 dim and linear; the
// tracker reads soft bits from probes (local mode) and marks the mixed ones unsure, and the
// receiver tries those bits both ways (MessageReceiver::ours_try_frames).
struct StraddledDrone {
  static constexpr std::uint64_t kFrames = 6000;
  pipeline::CodeBook book = pipeline::CodeBook::builtin_l12();
  fakes::TxMessages tx = fakes::make_messages(fakes::MessageFraming::kOurs, 3, 4, 42, 9, book.length());
  std::vector<std::array<float, 2>> light;  // per frame, per LED: the probe's amplitude
  static constexpr std::array<float, 2> kX{100.0f, 125.0f};
  StraddledDrone() {
    light.resize(kFrames);
    for (std::uint64_t seq = 0; seq < kFrames; ++seq) {
      const double t0 = double(seq + 1) * 1.003 + 0.37;
      for (int led = 0; led < 2; ++led) {
        const double share = fakes::ours_lit_share(book, tx, led, t0, t0 + 0.06);
        light[seq][std::size_t(led)] = led == 0 ? float(400 * (1 - std::pow(1 - share, 2.5))) : float(160 * share);
      }
    }
  }
  // Frame seq's points and the probes of the tracker's current tracks.
  void frame(std::uint64_t seq, const pipeline::Tracker& tracker, std::vector<pipeline::DetectedPoint>& pts,
             std::vector<pipeline::Probe>& probes) const {
    const auto& a = light[seq % kFrames];
    pts.clear();
    probes.clear();
    for (std::size_t led = 0; led < 2; ++led)
      if (a[led] > 50) pts.push_back({kX[led], 300.0f, std::uint16_t(a[led]), 0});
    for (const pipeline::Track& t : tracker.tracks()) {
      const std::size_t led = std::abs(t.x - kX[0]) < std::abs(t.x - kX[1]) ? 0 : 1;
      probes.push_back({t.id, a[led], 2.0f, kX[led], 300.0f});
    }
  }
};

pipeline::TrackerParams soft_bits() {
  pipeline::TrackerParams p;
  p.soft_bits = true;
  return p;
}

// The tracker alone (the baseline) or with the receiver after it, on the same frames.
void soft_pair(benchmark::State& s, bool with_receiver) {
  const StraddledDrone d;
  pipeline::Tracker tracker(d.book, soft_bits(), {});
  TimedReceiver rx(d.book.length());
  std::vector<pipeline::DetectedPoint> pts;
  std::vector<pipeline::Probe> probes;
  std::uint64_t seq = 0;
  for (auto _ : s) {
    d.frame(seq, tracker, pts, probes);
    tracker.update(++seq, pts, probes);
    if (with_receiver) rx.update(seq, tracker);
  }
  if (with_receiver) rx.report(s);
  s.SetLabel("2 LEDs, 1 ms exposures, ours at 3000 ppm");
}

void BM_SoftTrackerOnly(benchmark::State& s) { soft_pair(s, false); }
void BM_SoftTrackerAndMessageReceiver(benchmark::State& s) { soft_pair(s, true); }

}  // namespace

BENCHMARK(BM_TrackerOnly)->Iterations(30000);
BENCHMARK(BM_TrackerAndMessageReceiver)->Iterations(30000);
BENCHMARK(BM_SoftTrackerOnly)->Iterations(30000);
BENCHMARK(BM_SoftTrackerAndMessageReceiver)->Iterations(30000);
BENCHMARK_MAIN();
