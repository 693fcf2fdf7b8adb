// The re-acquisition metric (bench/reacquire_scoring.hpp) on synthetic report streams.
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "bench/reacquire_scoring.hpp"

using namespace uvdar;

namespace {
fakes::LedTruth led(int signal, double x, double y, bool visible = true) {
  fakes::LedTruth t;
  t.signal = signal;
  t.transmitter = 0;
  t.pixel = {x, y};
  t.in_image = visible;
  t.occluded = !visible;
  t.facing = 1;
  return t;
}
pipeline::FrameResult reports(std::initializer_list<std::tuple<int, float, float>> tracks) {
  pipeline::FrameResult r;
  for (auto [sig, x, y] : tracks) {
    pipeline::TrackReport& t = r.tracks[r.count++];
    t.signal = std::int16_t(sig);
    t.x = x;
    t.y = y;
  }
  return r;
}

// Signal 3 in view at (100, 100) for frames 0-29, hidden 30-59, back at (200, 100) from 60;
// the receiver reports its ID at the new place from frame 60 + k on. `stale_until`: the old
// track keeps reporting the ID at (100, 100) until then.
std::vector<bench::ReacqEvent> run(int k, std::uint64_t stale_until = 0, std::uint64_t end = 200, bool id_before = true) {
  bench::ReacqParams p;
  p.max_missed = 10;
  bench::ReacqScorer s(p);
  for (std::uint64_t seq = 0; seq < end; ++seq) {
    const bool hidden = seq >= 30 && seq < 60;
    const std::vector<fakes::LedTruth> truth{seq < 60 ? led(3, 100, 100, !hidden) : led(3, 200, 100)};
    std::vector<std::tuple<int, float, float>> r;
    if (seq < 30) r.push_back({id_before ? 3 : -1, 100.5f, 100.f});
    if (seq >= 30 && seq < stale_until) r.push_back({3, 100.f, 100.f});
    if (seq >= 60 + std::uint64_t(k)) r.push_back({3, 200.5f, 100.f});
    else if (seq >= 60) r.push_back({-1, 200.f, 100.f});  // tracked, no ID yet
    pipeline::FrameResult fr;
    for (auto [sig, x, y] : r) {
      pipeline::TrackReport& t = fr.tracks[fr.count++];
      t.signal = std::int16_t(sig);
      t.x = x;
      t.y = y;
    }
    if (seq == 35) s.add_missing(seq, truth);  // a lost frame on the way changes nothing
    else s.add(seq, truth, fr);
  }
  return s.events();
}
}  // namespace

TEST(ReacqScorer, FramesFromReappearanceToTheIdAreK) {
  for (int k : {0, 7, 16, 40}) {
    const auto ev = run(k);
    ASSERT_EQ(ev.size(), 1u) << "k " << k;
    EXPECT_FALSE(ev[0].jump);
    EXPECT_EQ(ev[0].vanished_seq, 30u);
    EXPECT_EQ(ev[0].reappeared_seq, 60u);
    EXPECT_EQ(ev[0].frames_to_id, k);
    EXPECT_TRUE(ev[0].had_id_before);
    EXPECT_FALSE(ev[0].never);
    EXPECT_EQ(ev[0].stale_frames, 0u);
  }
}

TEST(ReacqScorer, NoIdBeforeTheRunEndsIsNeverOrTooShortToJudge) {
  const auto never = run(1000);  // in view 140 frames without its ID
  ASSERT_EQ(never.size(), 1u);
  EXPECT_TRUE(never[0].never);
  EXPECT_EQ(never[0].frames_to_id, -1);
  const auto short_run = run(1000, 0, 80);  // only 20 frames in view: not judged
  EXPECT_TRUE(short_run[0].censored);
  EXPECT_FALSE(short_run[0].never);
}

TEST(ReacqScorer, ASignalNeverDecodedBeforeItVanishedIsNotAReacquisition) {
  const auto ev = run(5, 0, 200, false);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_FALSE(ev[0].had_id_before);
  std::vector<std::map<std::string, std::vector<bench::ReacqEvent>>> v(1);
  v[0]["local"] = ev;
  const auto rows = bench::summarize_reacq("occlusion", v, {0});
  EXPECT_EQ(rows[0].events, 0u);
  EXPECT_EQ(rows[0].unacquired, 1u);
  EXPECT_TRUE(std::isnan(rows[0].median_frames));
}

TEST(ReacqScorer, AnIdLeftAtTheOldPlacePastMaxMissedIsStale) {
  // Vanished at 30: frames 30-40 are within max_missed (10), 41-49 are stale: 9 frames.
  EXPECT_EQ(run(5, 50)[0].stale_frames, 9u);
  EXPECT_EQ(run(5, 41)[0].stale_frames, 0u) << "gone within max_missed";
}

TEST(ReacqScorer, AJumpInViewIsAnEvent) {
  bench::ReacqScorer s(bench::ReacqParams{});
  for (std::uint64_t seq = 0; seq < 100; ++seq) {
    const double x = seq < 50 ? 100 : 160;
    s.add(seq, {led(2, x, 100)}, seq < 50 || seq >= 53 ? reports({{2, float(x), 100.f}}) : reports({}));
  }
  const auto ev = s.events();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_TRUE(ev[0].jump);
  EXPECT_EQ(ev[0].reappeared_seq, 50u);
  EXPECT_EQ(ev[0].frames_to_id, 3);
}

TEST(ReacqSummary, MedianAndP95PooledOverVariantsNeverLast) {
  auto ev = [](std::int64_t f, bool never = false) {
    bench::ReacqEvent e;
    e.transmitter = 0;
    e.reappeared_seq = 10;
    e.frames_to_id = f;
    e.never = never;
    e.had_id_before = true;
    return e;
  };
  std::vector<std::map<std::string, std::vector<bench::ReacqEvent>>> v(2);
  v[0]["local"] = {ev(10), ev(12), ev(14)};
  v[1]["local"] = {ev(16), ev(-1, true)};
  const auto rows = bench::summarize_reacq("occlusion", v, {0, 1});
  ASSERT_EQ(rows.size(), 2u);  // all, transmitter 0
  EXPECT_EQ(rows[0].transmitter, -1);
  EXPECT_EQ(rows[0].events, 5u);
  EXPECT_EQ(rows[0].never, 1u);
  EXPECT_EQ(rows[0].median_frames, 14);
  EXPECT_TRUE(std::isinf(rows[0].p95_frames));
  EXPECT_EQ(rows[0].worst_median_frames, 16);  // variant 0: 12; variant 1 (16, never): 16 (nearest rank)
  EXPECT_TRUE(std::isinf(rows[0].worst_p95_frames));
  EXPECT_EQ(rows[0].worst_seed, 1u);
  std::ostringstream csv;
  bench::write_reacq_csv(csv, rows);
  EXPECT_NE(csv.str().find("occlusion,local,all,5,0,1,0,0,14.0,inf,inf,"), std::string::npos) << csv.str();
}
