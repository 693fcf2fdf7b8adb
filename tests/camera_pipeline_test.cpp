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
  int flagged = 0;
  for (const FrameResult& r : results) {
    if (r.gap_before) {
      ++flagged;
      EXPECT_EQ(r.meta.trigger_seq, 32u);
    }
    if (r.meta.trigger_seq >= 15) {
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
