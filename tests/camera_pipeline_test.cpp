#include <gtest/gtest.h>

#include <thread>

#include "pipeline/camera_pipeline.hpp"
#include "pipeline/frame_pool.hpp"
#include "test_util.hpp"

using namespace uvdar::pipeline;

namespace {

struct Harness {
  CodeBook book = CodeBook::builtin_l12();
  FramePool pool{8, 200, 100};
  std::unique_ptr<CameraPipeline> pipe;
  explicit Harness(CameraPipelineConfig cfg = {}) {
    cfg.width = 200;
    cfg.height = 100;
    auto model = make_pinhole(200, 100, {200, 200, 100, 50}, {0, 0, 0, 0, 0});
    pipe = std::make_unique<CameraPipeline>(cfg, book, std::move(model));
    pipe->start();
  }
  // A frame with LED `id` drawn at (60, 40) if its code bit for `seq` is 1.
  bool submit(std::uint64_t seq, int id, bool retry_until_accepted = false) {
    int slot = -1;
    for (int i = 0; i < 2000 && slot < 0; ++i) {
      slot = pool.acquire();
      if (slot < 0) std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    if (slot < 0) return false;
    uvdar::test::Image img(200, 100, 5);
    if (book.code(id)[seq % 12]) img.spot(60.3, 40.6, 200, 0.9);
    std::copy(img.px.begin(), img.px.end(), pool.data(std::size_t(slot)));
    FrameHandle h;
    h.view = pool.view(std::size_t(slot));
    h.meta.trigger_seq = seq;
    h.releaser = &pool;
    h.buffer_index = std::uint32_t(slot);
    if (!retry_until_accepted) return pipe->submit(h);
    // A lossless pipeline refuses a frame while its ring is full and keeps it: offer it
    // again until the detector has made room.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!pipe->submit(h)) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    return true;
  }
  // Collects results until `seq` has come out (or a timeout).
  std::vector<FrameResult> collect_until(std::uint64_t seq) {
    std::vector<FrameResult> out;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < deadline) {
      if (FrameResult* r = pipe->results().front()) {
        out.push_back(*r);
        pipe->results().pop();
        if (r->meta.end_of_stream || out.back().meta.trigger_seq >= seq) break;
      } else {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    }
    return out;
  }
};

}  // namespace

TEST(CameraPipeline, FrameGapBecomesErasureAndTheIdSurvives) {
  Harness h;
  const int id = 9;
  std::vector<FrameResult> results;
  for (std::uint64_t seq = 0; seq < 60; ++seq) {
    if (seq == 30 || seq == 31) continue;  // missed triggers
    ASSERT_TRUE(h.submit(seq, id));
    auto got = h.collect_until(seq);  // one at a time: nothing is dropped
    results.insert(results.end(), got.begin(), got.end());
  }
  ASSERT_EQ(results.size(), 58u);
  // The ID is up once the track (from seq 0) has shown its confirmation's samples, before
  // the gap at 30, and must hold through it.
  const std::uint64_t id_from = std::uint64_t(Tracker(h.book, {}, {}).confirm_samples());
  ASSERT_LT(id_from, 30u);
  int flagged = 0;
  for (const FrameResult& r : results) {
    if (r.gap_before) {
      ++flagged;
      EXPECT_EQ(r.meta.trigger_seq, 32u);
    }
    if (r.meta.trigger_seq >= id_from) {
      ASSERT_EQ(r.count, 1u) << r.meta.trigger_seq;
      EXPECT_EQ(r.tracks[0].signal, id) << "seq " << r.meta.trigger_seq;
      EXPECT_EQ(r.tracks[0].target, id / 4);
    }
  }
  EXPECT_EQ(flagged, 1);
  EXPECT_EQ(h.pipe->counters().gaps.load(), 1u);
  h.pipe->stop();
  EXPECT_EQ(h.pool.free_count(), h.pool.size()) << "every buffer handed back";
}

TEST(CameraPipeline, FullRingsDropAndCountWithoutBlocking) {
  CameraPipelineConfig cfg;
  cfg.frame_ring = 2;
  cfg.detection_ring = 2;
  cfg.result_ring = 2;
  Harness h(cfg);
  // Nobody reads the results: after two, the tracker's ring is full and reports drop. The
  // first 100 frames are paced so that they reach the tracker; the last 100 are a flood
  // that the capture side must drop rather than wait for.
  int accepted = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (std::uint64_t seq = 0; seq < 200; ++seq) {
    accepted += h.submit(seq, 1);
    if (seq < 100) std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto& c = h.pipe->counters();
  EXPECT_EQ(c.frames_in.load() + c.drops_capture.load(), 200u);
  EXPECT_GT(c.drops_report.load(), 0u) << "in " << c.frames_in.load() << " tracked " << c.frames_tracked.load()
                                       << " drops " << c.drops_capture.load() << "/" << c.drops_detect.load();
  EXPECT_EQ(c.frames_in.load(), std::uint64_t(accepted));
  h.pipe->stop();
  EXPECT_EQ(h.pool.free_count(), h.pool.size());
}

TEST(CameraPipeline, LosslessModeRefusesInsteadOfDropping) {
  CameraPipelineConfig cfg;
  cfg.lossless = true;
  cfg.frame_ring = 2;
  cfg.result_ring = 2;
  Harness h(cfg);
  std::uint64_t next = 0, seen = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (seen < 100 && std::chrono::steady_clock::now() < deadline) {
    if (next < 100 && h.submit(next, 3)) ++next;  // refused frames are retried
    while (FrameResult* r = h.pipe->results().front()) {
      EXPECT_EQ(r->meta.trigger_seq, seen) << "every frame, in order";
      ++seen;
      h.pipe->results().pop();
    }
  }
  EXPECT_EQ(seen, 100u);
  EXPECT_EQ(h.pipe->counters().drops_capture.load() + h.pipe->counters().drops_detect.load() +
                h.pipe->counters().drops_report.load(),
            0u);
}

// Five frames into a ring of four, then end of stream: a lossless pipeline (as replay
// runs) refuses instead of dropping, so however slowly the detector runs all five come
// out, and end of stream after them.
TEST(CameraPipeline, EndOfStreamArrivesAfterTheLastFrame) {
  CameraPipelineConfig cfg;
  cfg.lossless = true;
  Harness h(cfg);
  for (std::uint64_t seq = 0; seq < 5; ++seq) ASSERT_TRUE(h.submit(seq, 0, true)) << seq;
  FrameHandle eos;
  eos.meta.end_of_stream = true;
  while (!h.pipe->submit(eos)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const auto got = h.collect_until(~0ull);
  ASSERT_FALSE(got.empty());
  EXPECT_TRUE(got.back().meta.end_of_stream);
  ASSERT_EQ(got.size(), 6u);
  for (std::uint64_t seq = 0; seq < 5; ++seq) EXPECT_EQ(got[seq].meta.trigger_seq, seq);
  EXPECT_EQ(h.pipe->counters().drops_capture.load() + h.pipe->counters().drops_detect.load() +
                h.pipe->counters().drops_report.load(),
            0u);
}

namespace {

// How the frames go in: lossless, each result awaited before the next frame (the tracker is
// never behind); lossless, as fast as the rings take them; live, in bursts of 4 frames (a
// late capture thread's backlog), each burst's results awaited before the next burst, so
// that the rings (8) never fill and no frame is dropped.
enum class Feed { kLosslessPaced, kLosslessFlood, kLiveBursts };

// Two LEDs blinking IDs 2 and 7 while they move (0.7 and -0.4 px per frame), with a missed
// trigger.
std::vector<FrameResult> run_two_leds(Feed feed) {
  const bool one_at_a_time = feed == Feed::kLosslessPaced;
  CameraPipelineConfig cfg;
  cfg.lossless = feed != Feed::kLiveBursts;
  cfg.frame_ring = 8;
  cfg.detection_ring = 8;
  cfg.result_ring = 128;  // every result fits: nobody needs to read them during the run
  Harness h(cfg);
  std::vector<FrameResult> out;
  std::uint64_t last = 0;
  for (std::uint64_t seq = 0; seq < 80; ++seq) {
    if (seq == 41) continue;
    int slot = h.pool.acquire();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (slot < 0 && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::yield();
      slot = h.pool.acquire();
    }
    if (slot < 0) return {};
    uvdar::test::Image img(200, 100, 5);
    if (h.book.code(2)[seq % 12]) img.spot(40.3 + 0.7 * double(seq), 30.6, 200, 0.9);
    if (h.book.code(7)[seq % 12]) img.spot(150.2 - 0.4 * double(seq), 70.1, 120, 0.9);
    std::copy(img.px.begin(), img.px.end(), h.pool.data(std::size_t(slot)));
    FrameHandle f;
    f.view = h.pool.view(std::size_t(slot));
    f.meta.trigger_seq = seq;
    f.releaser = &h.pool;
    f.buffer_index = std::uint32_t(slot);
    if (feed == Feed::kLiveBursts) {
      if (!h.pipe->submit(f)) return {};  // live: a refused frame was dropped
    } else {
      while (!h.pipe->submit(f)) std::this_thread::yield();  // refused, still ours: again
    }
    last = seq;
    if (one_at_a_time || (feed == Feed::kLiveBursts && seq % 4 == 3)) {
      auto got = h.collect_until(seq);
      out.insert(out.end(), got.begin(), got.end());
    }
  }
  if (feed == Feed::kLosslessFlood) out = h.collect_until(last);
  return out;
}

}  // namespace

static void expect_same_results(const std::vector<FrameResult>& paced, const std::vector<FrameResult>& other, int attempt) {
  ASSERT_EQ(other.size(), paced.size()) << "attempt " << attempt;
  for (std::size_t i = 0; i < paced.size(); ++i) {
    const FrameResult& a = paced[i];
    const FrameResult& b = other[i];
    ASSERT_EQ(a.meta.trigger_seq, b.meta.trigger_seq);
    ASSERT_EQ(a.points, b.points) << "seq " << a.meta.trigger_seq << ", attempt " << attempt;
    ASSERT_EQ(a.count, b.count) << "seq " << a.meta.trigger_seq << ", attempt " << attempt;
    for (std::uint32_t k = 0; k < a.count; ++k) {
      const TrackReport& p = a.tracks[k];
      const TrackReport& q = b.tracks[k];
      const std::string where = "seq " + std::to_string(a.meta.trigger_seq) + " track " + std::to_string(p.track_id) +
                                ", attempt " + std::to_string(attempt);
      EXPECT_EQ(p.track_id, q.track_id) << where;
      EXPECT_EQ(p.signal, q.signal) << where;
      EXPECT_EQ(p.x, q.x) << where;
      EXPECT_EQ(p.y, q.y) << where;
      EXPECT_EQ(p.predicted, q.predicted) << where;
      EXPECT_EQ(p.probe_amplitude, q.probe_amplitude) << where;
      EXPECT_EQ(p.probe_noise, q.probe_noise) << where;
      EXPECT_EQ(p.confidence, q.confidence) << where;
    }
  }
}

// The detector is never ahead of the predictions in lossless mode: however far the frames
// run ahead of the tracker, each is detected and probed with the predictions made from all
// frames before it, so the results equal those of a run that waits for every frame.
TEST(CameraPipeline, LosslessResultsDoNotDependOnHowFastFramesArrive) {
  const std::vector<FrameResult> paced = run_two_leds(Feed::kLosslessPaced);
  ASSERT_EQ(paced.size(), 79u);
  for (int attempt = 0; attempt < 5; ++attempt) expect_same_results(paced, run_two_leds(Feed::kLosslessFlood), attempt);
  // The probes ran on every frame (they need predictions for exactly that frame), and the
  // IDs were decoded.
  int probed = 0, tracks = 0;
  bool id2 = false, id7 = false;
  for (const FrameResult& r : paced)
    for (std::uint32_t k = 0; k < r.count; ++k) {
      ++tracks;
      probed += r.tracks[k].probe_noise > 0;
      id2 |= r.tracks[k].signal == 2;
      id7 |= r.tracks[k].signal == 7;
    }
  EXPECT_GT(probed, tracks * 9 / 10);
  EXPECT_TRUE(id2 && id7);
}

// Live, the detector waits for the tracker too, as long as that costs no frame: frames that
// come in a burst (a capture thread late by a few frames, as at start-up on a loaded
// machine) are each detected and probed with the predictions from all frames before them,
// so a live run that drops nothing gives the lossless results. (Without the wait, the
// burst's later frames met older predictions, or none at all at the start: no probes.)
TEST(CameraPipeline, LiveResultsEqualLosslessOnesWhenNoFrameIsDropped) {
  const std::vector<FrameResult> paced = run_two_leds(Feed::kLosslessPaced);
  ASSERT_EQ(paced.size(), 79u);
  for (int attempt = 0; attempt < 5; ++attempt) expect_same_results(paced, run_two_leds(Feed::kLiveBursts), attempt);
}

// Predictions made for an older frame are moved to the frame asked for along each
// track's velocity; those for the frame itself come back as they are.
TEST(PredictionFeed, MovesOlderPredictionsBySequenceDifference) {
  PredictionFeed feed;
  EXPECT_EQ(feed.for_frame(3), nullptr) << "nothing published yet";
  Predictions& w = feed.write_slot();
  w.for_seq = 10;
  w.count = 2;
  w.points[0] = {100.f, 50.f, 3, 7, 2.f, -1.f};
  w.points[1] = {20.f, 30.f, -1, 9, 0.f, 0.5f};
  feed.publish();
  const Predictions* same = feed.for_frame(10);
  ASSERT_NE(same, nullptr);
  EXPECT_EQ(same->for_seq, 10u);
  EXPECT_EQ(same->points[0].x, 100.f);
  const Predictions* later = feed.for_frame(13);  // two frames missed, or the tracker is behind
  ASSERT_NE(later, nullptr);
  EXPECT_EQ(later->for_seq, 13u);
  ASSERT_EQ(later->count, 2u);
  EXPECT_FLOAT_EQ(later->points[0].x, 106.f);
  EXPECT_FLOAT_EQ(later->points[0].y, 47.f);
  EXPECT_EQ(later->points[0].track_id, 7u);
  EXPECT_EQ(later->points[0].signal, 3);
  EXPECT_FLOAT_EQ(later->points[1].x, 20.f);
  EXPECT_FLOAT_EQ(later->points[1].y, 31.5f);
  EXPECT_FLOAT_EQ(feed.for_frame(9)->points[0].x, 98.f) << "sequence restarted: moved back";
}

// The wait returns once predictions made after tracking the given frame are out, and
// gives up when told to.
TEST(PredictionFeed, WaitTrackedReturnsWithThePredictionsFromThatFrame) {
  PredictionFeed feed;
  int sleeps = 0;
  EXPECT_FALSE(feed.wait_tracked(4, [] { return false; }, [&] { ++sleeps; }, 10, 1'000'000))
      << "nothing published, not waiting: gives up";
  std::atomic<bool> returned{false};
  std::uint64_t seen_for = 0;
  std::thread waiter([&] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    const bool ok = feed.wait_tracked(5, [&] { return std::chrono::steady_clock::now() < deadline; }, [] {}, 100, 10'000'000);
    seen_for = ok ? feed.for_frame(6)->for_seq : 0;
    returned = true;
  });
  for (std::uint64_t s : {3, 4, 5}) {  // predictions for frames up to 5: frame 5 not yet tracked
    feed.write_slot().for_seq = s;
    feed.publish();
  }
  feed.write_slot().for_seq = 6;  // made after tracking frame 5
  feed.publish();
  waiter.join();
  EXPECT_TRUE(returned);
  EXPECT_EQ(seen_for, 6u);
}
