// What the message receiver (pipeline/com_receiver.*) adds to the tracker thread, per frame:
// the tracker alone on the same frames is the baseline, run beside it. Two LEDs of one drone
// send our framing on a clock 3000 ppm off the trigger (a bit slips every 333 frames), so
// about half of the frames are read across a slip: the worst case of the receiver's search.
// The maximum of one frame's receiver update is reported too (a period end with a slip).
#include <benchmark/benchmark.h>

#include <algorithm>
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

void BM_TrackerAndMessageReceiver(benchmark::State& s) {
  const DriftingDrone d;
  pipeline::Tracker tracker(d.book, {}, {});
  pipeline::MessageReceiver rx(d.book.length(), {});
  pipeline::FrameMessages out;
  std::uint64_t seq = 0, messages = 0;
  double max_us = 0;
  for (auto _ : s) {
    const auto& pts = d.frames[seq % DriftingDrone::kFrames];
    tracker.update(++seq, {pts.data(), pts.size()});
    const auto t0 = std::chrono::steady_clock::now();
    rx.update(seq, tracker, out);
    const auto t1 = std::chrono::steady_clock::now();
    max_us = std::max(max_us, std::chrono::duration<double, std::micro>(t1 - t0).count());
    messages += out.count;
  }
  s.counters["messages"] = double(messages);
  s.counters["slipped"] = double(rx.counters().ours_accepted_slipped);
  s.counters["rx_max_us"] = max_us;
  s.SetLabel("2 LEDs, ours at 3000 ppm");
}

}  // namespace

BENCHMARK(BM_TrackerOnly)->Iterations(30000);
BENCHMARK(BM_TrackerAndMessageReceiver)->Iterations(30000);
BENCHMARK_MAIN();
