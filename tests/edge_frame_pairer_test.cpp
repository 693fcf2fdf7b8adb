// Pairing hardware-triggered frames with the GPIO edges that triggered them.
#include <gtest/gtest.h>

#include <random>

#include "drivers/edge_frame_pairer.hpp"

using uvdar::drivers::ClockEdge;
using uvdar::drivers::EdgeFramePairer;
using uvdar::drivers::EdgeKind;

namespace {
constexpr std::int64_t kP = 16'666'667;
ClockEdge edge(std::uint64_t seq) { return {EdgeKind::kFalling, 1'000'000'000 + std::int64_t(seq) * kP, seq}; }
// Edge `seq` of a clock of period `period_ns` that started at 1 s.
ClockEdge periodic_edge(std::int64_t period_ns, std::uint64_t seq) {
  return {EdgeKind::kRising, 1'000'000'000 + std::int64_t(seq) * period_ns, seq};
}
}  // namespace

TEST(EdgeFramePairer, PairsEachFrameWithItsEdgeDespiteJitter) {
  EdgeFramePairer p(kP, 4'000'000);  // expected 4 ms; the real latency is 7 ms +- 1 ms
  std::mt19937 rng(3);
  std::uniform_int_distribution<std::int64_t> jitter(-1'000'000, 1'000'000);
  for (std::uint64_t s = 0; s < 200; ++s) {
    p.on_edge(edge(s));
    ClockEdge got;
    ASSERT_TRUE(p.pair(edge(s).t_mono_ns + 7'000'000 + jitter(rng), got)) << s;
    EXPECT_EQ(got.seq, s);
  }
  // The least of the last kLatencySamples (7 ms - 1 ms jitter at best): delays only add.
  EXPECT_GE(p.latency_ns(), 6'000'000) << "the latency estimate follows the real one";
  EXPECT_LT(p.latency_ns(), 6'600'000) << "the latency estimate follows the real one";
  EXPECT_EQ(p.frames_without_edge(), 0u);
  EXPECT_EQ(p.edges_without_frame(), 0u);
}

TEST(EdgeFramePairer, LatencyLongerThanAPeriodStillPairs) {
  // USB transfer of a large frame: 25 ms after a 16.7 ms edge period. Two edges are pending
  // when each frame arrives; the latency says which one it belongs to.
  EdgeFramePairer p(kP, 24'000'000);
  p.on_edge(edge(0));
  p.on_edge(edge(1));
  for (std::uint64_t s = 0; s < 50; ++s) {
    p.on_edge(edge(s + 2));
    ClockEdge got;
    ASSERT_TRUE(p.pair(edge(s).t_mono_ns + 25'000'000, got));
    EXPECT_EQ(got.seq, s);
  }
}

TEST(EdgeFramePairer, LostFramesBecomeEdgesWithoutFrameAndStrayFramesAreCounted) {
  EdgeFramePairer p(kP, 5'000'000);
  ClockEdge got;
  for (std::uint64_t s = 0; s < 10; ++s) p.on_edge(edge(s));
  ASSERT_TRUE(p.pair(edge(0).t_mono_ns + 5'000'000, got));
  EXPECT_EQ(got.seq, 0u);
  // Frames 1..3 never arrive; frame 4 does.
  ASSERT_TRUE(p.pair(edge(4).t_mono_ns + 5'000'000, got));
  EXPECT_EQ(got.seq, 4u);
  EXPECT_EQ(p.edges_without_frame(), 3u);
  // A frame half-way between edges 5 and 6 (a camera that triggered on noise): no edge
  // is within half a period of arrival - latency... except 5 at exactly half: make it 0.6.
  EXPECT_FALSE(p.pair(edge(4).t_mono_ns + 5'000'000 + kP / 10, got)) << "edge 4 is taken; 5 is too far ahead";
  EXPECT_EQ(p.frames_without_edge(), 1u);
  ASSERT_TRUE(p.pair(edge(5).t_mono_ns + 5'000'000, got));
  EXPECT_EQ(got.seq, 5u);
}

TEST(EdgeFramePairer, ACameraThatStopsDeliveringOverflowsIntoEdgesWithoutFrame) {
  EdgeFramePairer p(kP, 5'000'000);
  for (std::uint64_t s = 0; s < 100; ++s) p.on_edge(edge(s));
  EXPECT_EQ(p.edges_without_frame(), 100u - 64u);
  ClockEdge got;
  ASSERT_TRUE(p.pair(edge(99).t_mono_ns + 5'000'000, got));
  EXPECT_EQ(got.seq, 99u);
  EXPECT_EQ(p.edges_without_frame(), 99u);
}

// A capture thread that fell behind sends two software triggers back to back (each stamped
// when its command went out); the camera takes one frame, for the later one. The frame gets
// that edge, the earlier one is an edge without frame, and the frames after pair right
// instead of each taking the edge before its own.
TEST(EdgeFramePairer, OneFrameForTwoTriggersSentBackToBackIsAGapNotAGuess) {
  // A capture thread that fell behind sends two software triggers 1 ms apart; the camera
  // takes one frame for them. Which trigger it answered is unknown, so the frame is a gap
  // (counted), and so are both edges; the frames after them pair again.
  constexpr std::int64_t kP10 = 100'000'000;  // 10 Hz
  EdgeFramePairer p(kP10, 3'000'000);
  const auto at = [](std::uint64_t seq, std::int64_t t) { return ClockEdge{EdgeKind::kFalling, t, seq}; };
  ClockEdge got;
  p.on_edge(at(0, 1'000'000'000));
  ASSERT_TRUE(p.pair(1'003'000'000, got));
  EXPECT_EQ(got.seq, 0u);
  // Triggers 1 and 2 go out 150 and 151 ms later; one frame comes 3 ms after the second.
  p.on_edge(at(1, 1'150'000'000));
  p.on_edge(at(2, 1'151'000'000));
  EXPECT_FALSE(p.pair(1'154'000'000, got)) << "paired with " << got.seq;
  EXPECT_EQ(p.frames_without_edge(), 1u);
  for (std::uint64_t s = 3; s < 20; ++s) {
    const std::int64_t t = 1'151'000'000 + std::int64_t(s - 2) * kP10;
    p.on_edge(at(s, t));
    ASSERT_TRUE(p.pair(t + 3'000'000, got)) << s;
    EXPECT_EQ(got.seq, s);
  }
  EXPECT_EQ(p.edges_without_frame(), 2u);
  EXPECT_EQ(p.frames_without_edge(), 1u);
}

// Start-up deliveries are the slowest, and the device clock map's offset is the least
// delay seen so far: mapped from two slow start-up frames, a frame takes a later edge's
// number. The map is trusted only after kSettleFrames stamped frames, counted again after
// a reset, a device clock jump, or a frame that lowers the offset by more than a quarter
// period (the frames before it were mapped that much too late).
TEST(EdgeFramePairer, OnlyMappingsFromASettledOffsetArePairable) {
  EdgeFramePairer p(kP, 2'000'000);
  const std::int64_t device_base = 5'000'000'000'000;  // the camera's own clock
  std::int64_t jump = 0;                                  // added to the device clock
  const auto map = [&](std::uint64_t seq, std::int64_t delay_ns) {
    const std::int64_t taken = edge(seq).t_mono_ns + 1'000'000;
    p.map_device_time(device_base + jump + (taken - edge(0).t_mono_ns), taken + delay_ns);
    return p.last_mapping_estimated();
  };
  const int settle = EdgeFramePairer::kSettleFrames;
  std::uint64_t seq = 0;
  // Slow start-up deliveries (1.6 periods late), then prompt ones.
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(map(seq++, kP * 16 / 10)) << "start-up frame " << i;
  EXPECT_FALSE(map(seq++, 1'000'000)) << "this frame shows the start-up ones were mapped 1.6 periods late";
  for (int i = 1; i < settle; ++i) EXPECT_FALSE(map(seq++, 1'000'000)) << "settling, frame " << i;
  EXPECT_TRUE(map(seq++, 1'000'000)) << "settled after kSettleFrames prompt frames";
  // Delay jitter below a quarter period keeps the map settled.
  EXPECT_TRUE(map(seq++, 1'000'000 + kP / 5));
  EXPECT_TRUE(map(seq++, 1'000'000));
  // A jump of the device clock (a camera reset) starts over.
  jump = 10'000'000'000;
  EXPECT_FALSE(map(seq++, 1'000'000)) << "a jump starts the map over";
  for (int i = 1; i < settle; ++i) EXPECT_FALSE(map(seq++, 1'000'000));
  EXPECT_TRUE(map(seq++, 1'000'000));
  // So does a reset (a stream restart).
  p.reset(kP, 2'000'000);
  EXPECT_FALSE(p.last_mapping_estimated()) << "a reset forgets the offset";
  for (int i = 0; i < settle; ++i) EXPECT_FALSE(map(seq++, 1'000'000));
  EXPECT_TRUE(map(seq++, 1'000'000));
  const std::uint64_t before = p.frames_without_edge();
  p.skip_frame();
  EXPECT_EQ(p.frames_without_edge(), before + 1) << "a skipped frame is counted";
}

// The in-process fake GigE camera beside stress-ng (docs/reliability.md, stress2 run): 10 Hz
// software triggers, frames stamped by the camera and mapped by the pairer's clock map,
// every delivery of the settle phase 20 ms late (so the map keeps a 19 ms excess after it
// settles), a camera thread that sometimes takes a frame late, and a capture thread that
// sometimes falls behind and sends two triggers back to back. Each frame the pairer places
// must carry the edge it was taken for; the ones it cannot place are counted gaps.
TEST(EdgeFramePairer, StampedFramesAreNeverGivenAnotherTriggersNumberAfterTheMapSettles) {
  constexpr std::int64_t kP10 = 100'000'000;
  constexpr std::int64_t kT0 = 1'000'000'000;
  const std::int64_t device_base = 7'000'000'000'000;  // the camera's clock
  EdgeFramePairer p(kP10, 4'600'000);                   // the Aravis backend's estimate
  std::uint64_t not_placed = 0;
  // The frame taken at `taken` (host time) and delivered `delay` later; the edge number it
  // was given, or -1 (not placed: settling, or a gap).
  const auto frame = [&](std::int64_t taken, std::int64_t delay) -> long {
    const std::int64_t mapped = p.map_device_time(device_base + (taken - kT0), taken + delay);
    ClockEdge got;
    if (!p.last_mapping_estimated()) {
      p.skip_frame();
      ++not_placed;
      return -1;
    }
    if (!p.pair(mapped, got, EdgeFramePairer::FrameTime::kTaken)) {
      ++not_placed;
      return -1;
    }
    return long(got.seq);
  };
  const auto edge_at = [&](std::uint64_t seq, std::int64_t t) {
    p.on_edge({EdgeKind::kFalling, t, seq});
    return t;
  };
  const auto nominal = [](std::uint64_t seq) { return kT0 + std::int64_t(seq) * kP10; };
  // Start-up: 40 ms late, then 20 ms late (a loaded machine) through the settling.
  std::uint64_t s = 0;
  for (; s < 10; ++s) {
    const std::int64_t t = edge_at(s, nominal(s));
    const long got = frame(t + 1'000'000, s < 2 ? 40'000'000 : 20'000'000);
    if (got >= 0) {
      EXPECT_EQ(got, long(s));
    }
  }
  ASSERT_TRUE(p.last_mapping_estimated()) << "settled after the start-up frames";
  // Edge 10's frame is taken 85 ms late (the camera's thread starved), before edge 11 went
  // out; the map's 19 ms excess puts it after edge 11. It was not taken for edge 11.
  edge_at(10, nominal(10));
  edge_at(11, nominal(11));
  EXPECT_NE(frame(nominal(10) + 85'000'000, 20'000'000), 11) << "taken before edge 11 existed";
  EXPECT_EQ(frame(nominal(11) + 1'000'000, 20'000'000), 11) << "edge 11's own frame";
  // The capture thread falls behind: triggers 12 and 13 go out 3 ms apart, and the camera
  // takes one frame, 2 ms after the second. It answered one of them; which is a guess.
  edge_at(12, nominal(13) - 3'000'000);
  edge_at(13, nominal(13));
  EXPECT_EQ(frame(nominal(13) + 2'000'000, 20'000'000), -1) << "one frame for two triggers";
  // Edge 14's frame is taken 55 ms late: past half-way to edge 15, where the transmitters
  // show the next bit. Under edge 14's number it would be a wrong bit.
  edge_at(14, nominal(14));
  EXPECT_EQ(frame(nominal(14) + 55'000'000, 20'000'000), -1) << "taken in the next bit's half period";
  // A fast delivery lowers the map's offset by 19 ms (under a quarter period: it stays
  // settled); the latency moves with it. The frames after it pair as before.
  for (s = 15; s < 40; ++s) {
    const std::int64_t t = edge_at(s, nominal(s));
    const std::int64_t delay = s == 15 ? 1'000'000 : 1'000'000 + std::int64_t(s % 5) * 4'000'000;
    EXPECT_EQ(frame(t + 1'000'000, delay), long(s)) << "frame " << s;
  }
  EXPECT_EQ(p.frames_without_edge(), not_placed) << "every frame not placed is counted";
}

// Software triggers are paired by when their command went out, but the transmitters switch
// half-way between clock edges: a command that leaves late exposes a frame late, however
// promptly the camera answers it. Beside stress-ng the daemon's capture thread sent
// triggers 17-20 ms (and once 400 ms) after their 30 Hz edges; the camera answered each in
// 2 ms, the frames were placed under their edges' numbers, and their wrong bits decoded as a
// false ID. Such a frame is a gap; a command a little late, with a prompt frame, keeps its edge.
TEST(EdgeFramePairer, AFrameExposedLateBecauseItsTriggerWentOutLateIsAGap) {
  constexpr std::int64_t kP30 = 33'333'333;
  const auto at = [](std::uint64_t seq) { return periodic_edge(kP30, seq); };
  for (const auto kind : {EdgeFramePairer::FrameTime::kTaken, EdgeFramePairer::FrameTime::kArrival}) {
    SCOPED_TRACE(kind == EdgeFramePairer::FrameTime::kTaken ? "stamped frames" : "arrival times");
    EdgeFramePairer p(kP30, 2'000'000);
    ClockEdge got;
    std::uint64_t s = 0;
    // The frame of edge `seq` whose command left `late` after the edge, taken 2 ms after it.
    const auto frame = [&](std::uint64_t seq, std::int64_t late) {
      const std::int64_t sent = at(seq).t_mono_ns + late;
      p.on_trigger_sent(at(seq), sent);
      return p.pair(sent + 2'000'000, got, kind) ? long(got.seq) : -1L;
    };
    for (; s < 10; ++s) ASSERT_EQ(frame(s, 50'000), long(s));
    EXPECT_EQ(frame(s, 5'000'000), long(s)) << "5 ms late: exposed well before half-way to the next edge";
    ++s;
    EXPECT_EQ(frame(s, 17'000'000), -1) << "exposed 19 ms after its edge: past half-way, the next bit";
    ++s;
    EXPECT_EQ(frame(s, 20'000'000), -1);
    ++s;
    EXPECT_EQ(frame(s, 50'000), long(s)) << "the next prompt trigger pairs again";
    ++s;
    // A capture thread stalled for 400 ms sends the pending edges' commands 6 ms apart, each
    // answered before the next leaves (one edge in each frame's window).
    const std::int64_t stalled_until = at(s).t_mono_ns + 400'000'000;
    for (std::uint64_t k = 0; k < 3; ++k, ++s)
      EXPECT_EQ(frame(s, stalled_until + std::int64_t(k) * 6'000'000 - at(s).t_mono_ns), -1) << "edge " << s;
    s += 10;  // the edges the stall skipped (no command sent: not the pairer's business)
    for (std::uint64_t k = 0; k < 5; ++k, ++s) EXPECT_EQ(frame(s, 50'000), long(s)) << s;
    EXPECT_EQ(p.frames_without_edge(), 5u) << "the late-exposed frames are counted gaps";
    EXPECT_EQ(p.edges_without_frame(), 0u) << "their edges were answered, by useless frames";
  }
}

// A stamped frame the camera took a little late, after a trigger that also left a little
// late: neither alone crosses the line, their sum does (the exposure is what shows the bit).
TEST(EdgeFramePairer, ATriggerSentLateAndAFrameTakenLateAddUp) {
  constexpr std::int64_t kP30 = 33'333'333;
  const auto at = [](std::uint64_t seq) { return periodic_edge(kP30, seq); };
  EdgeFramePairer p(kP30, 2'000'000);
  ClockEdge got;
  const auto frame = [&](std::uint64_t seq, std::int64_t sent_late, std::int64_t taken_late) {
    const std::int64_t sent = at(seq).t_mono_ns + sent_late;
    p.on_trigger_sent(at(seq), sent);
    return p.pair(sent + 2'000'000 + taken_late, got, EdgeFramePairer::FrameTime::kTaken) ? long(got.seq) : -1L;
  };
  std::uint64_t s = 0;
  for (; s < 10; ++s) ASSERT_EQ(frame(s, 50'000, 0), long(s));
  EXPECT_EQ(frame(s, 8'000'000, 0), long(s)) << "sent 8 ms late, taken promptly";
  ++s;
  EXPECT_EQ(frame(s, 0, 8'000'000), long(s)) << "sent on time, taken 8 ms late";
  ++s;
  EXPECT_EQ(frame(s, 8'000'000, 8'000'000), -1) << "16 ms late in all: 2 ms past 3/8 period";
  ++s;
  EXPECT_EQ(frame(s, 50'000, 0), long(s));
}

// The first frame placed after a (re)start teaches the latency alone: when it came late
// (more than a quarter period beyond the usual delay), every prompt frame after it fell
// outside its own edge's window and into the previous edge's, and the least delay of those
// (a period too long) kept the whole run numbered one edge late. Seen in 2 of 60 runs of
// `AravisDaemon` beside stress-ng (docs/reliability.md). The prompt frame that finds no
// edge in its window, with its own edge pending, proves the latency too long: delays only
// add to the least one.
TEST(EdgeFramePairer, ALateFirstFrameDoesNotNumberTheRunOneEdgeLate) {
  constexpr std::int64_t kP10 = 100'000'000;
  const auto at = [](std::uint64_t seq) { return periodic_edge(kP10, seq); };
  for (const auto kind : {EdgeFramePairer::FrameTime::kTaken, EdgeFramePairer::FrameTime::kArrival}) {
    SCOPED_TRACE(kind == EdgeFramePairer::FrameTime::kTaken ? "stamped frames" : "arrival times");
    EdgeFramePairer p(kP10, 4'600'000);  // the Aravis backend's estimate; the real delay is 5 ms
    ClockEdge got;
    const auto frame = [&](std::uint64_t seq, std::int64_t delay) {
      p.on_edge(at(seq));
      return p.pair(at(seq).t_mono_ns + delay, got, kind) ? long(got.seq) : -1L;
    };
    // 45 ms late: within the window (0.75 period); a stamped frame that late is a gap.
    EXPECT_EQ(frame(0, 45'000'000), kind == EdgeFramePairer::FrameTime::kTaken ? -1L : 0L);
    int placed = 0;
    for (std::uint64_t s = 1; s < 40; ++s) {
      const long n = frame(s, 5'000'000 + std::int64_t(s % 3) * 1'000'000);
      EXPECT_TRUE(n == long(s) || n == -1) << "frame " << s << " numbered " << n;
      placed += n == long(s);
    }
    EXPECT_GE(placed, 38) << "at most the first prompt frame is a gap";
    EXPECT_LT(p.latency_ns(), 6'000'000) << "the least delay of the prompt frames";
  }
}

// A frame the prompt-frame rule above must not mistake for proof: with a latency longer than
// a period, a stray frame (the camera answered one trigger twice) has a pending edge close
// before it, the next one. The configured estimate fixes the whole periods: the latency is
// never learned from a delay more than a quarter period below it.
TEST(EdgeFramePairer, AStrayFrameDoesNotShortenALatencyLongerThanAPeriod) {
  EdgeFramePairer p(kP, 24'000'000);
  p.on_edge(edge(0));
  p.on_edge(edge(1));
  ClockEdge got;
  for (std::uint64_t s = 0; s < 50; ++s) {
    p.on_edge(edge(s + 2));
    ASSERT_TRUE(p.pair(edge(s).t_mono_ns + 25'000'000, got)) << s;
    EXPECT_EQ(got.seq, s);
    if (s == 20) {
      EXPECT_FALSE(p.pair(edge(s).t_mono_ns + 26'000'000, got)) << "the same trigger's second frame";
    }
  }
  EXPECT_GE(p.latency_ns(), 24'000'000);
}
