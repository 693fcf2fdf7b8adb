#include <gtest/gtest.h>

#include <functional>
#include <random>
#include <set>

#include "pipeline/tracker.hpp"

using namespace uvdar::pipeline;

namespace {
std::vector<DetectedPoint> frame_points(std::initializer_list<std::pair<float, float>> pts) {
  std::vector<DetectedPoint> v;
  for (auto [x, y] : pts) v.push_back({x, y, 200, 5});
  return v;
}
}  // namespace

// The bug that must be impossible: UVDAR's AMI shifted the bit train on a missed frame.
// Here a gap in the trigger sequence becomes erasures, so the ID survives the gap.
TEST(Tracker, FrameGapIsAnErasureNotAShift) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, {}, {});
  const int id = 5;
  std::uint64_t decoded_frames = 0, wrong = 0, first_id = 0, delivered_after = 0;
  for (std::uint64_t seq = 100; seq < 160; ++seq) {
    if (seq == 120 || seq == 121 || seq == 140) continue;  // missed triggers
    const bool on = book.code(id)[seq % 12];
    tracker.update(seq, on ? frame_points({{50.f, 60.f}}) : std::vector<DetectedPoint>{});
    if (seq < 101) continue;  // code 5 at this phase first lights at seq 101
    ASSERT_EQ(tracker.tracks().size(), 1u) << "seq " << seq;
    const Track& t = tracker.tracks()[0];
    if (first_id == 0 && t.signal == id) first_id = seq;
    if (first_id != 0) {
      ++delivered_after;
      decoded_frames += t.signal == id;
      wrong += t.signal >= 0 && t.signal != id;
    }
    if (seq == 122) {
      // The two missing frames are unknown samples, one and two frames back.
      EXPECT_EQ(t.history.known & 0b110u, 0u);
      EXPECT_EQ(t.history.known & 1u, 1u);
    }
  }
  EXPECT_EQ(wrong, 0u);
  // The confirmation's samples, plus the two erased ones inside it.
  EXPECT_LE(first_id, 101u + std::uint64_t(tracker.confirm_samples()) + 2u);
  EXPECT_LT(first_id, 140u) << "the ID is up before the last gap";
  EXPECT_EQ(decoded_frames, delivered_after) << "the ID holds through every gap after it came up";
}

// What a shifting tracker would see: the same samples without the gap. It must not decode
// as the right code (this proves the test above can fail).
TEST(Tracker, IgnoringTheGapWouldBreakTheId) {
  const CodeBook book = CodeBook::builtin_l12();
  BlinkDecoder dec(book, {});
  BitHistory shifted;
  for (std::uint64_t seq = 108; seq < 122; ++seq) {
    if (seq == 113 || seq == 114) continue;
    shifted.advance(1, true, book.code(5)[seq % 12]);  // gap ignored: train shifts
  }
  EXPECT_NE(dec.decode(shifted).signal, 5);
}

TEST(Tracker, KeepsTheTrackThroughOffRunsAndDecodes) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, {}, {});
  const int id = 2;  // 0,0,0,1,1,1,...: three dark frames in a row
  std::uint32_t track_id = 0;
  for (std::uint64_t seq = 0; seq < 40; ++seq) {
    const bool on = book.code(id)[seq % 12];
    tracker.update(seq, on ? frame_points({{200.f + 0.5f * float(seq), 100.f}}) : std::vector<DetectedPoint>{});
    if (seq < 3) continue;  // the code starts dark: no track until the first ON
    ASSERT_EQ(tracker.tracks().size(), 1u) << seq;
    if (track_id == 0) track_id = tracker.tracks()[0].id;
    EXPECT_EQ(tracker.tracks()[0].id, track_id) << "the same track, seq " << seq;
  }
  const Track& t = tracker.tracks()[0];
  EXPECT_EQ(t.signal, id);
  EXPECT_NEAR(t.vx, 0.5f, 0.05f) << "constant-velocity model learned the motion";
  // The track starts at seq 3: its first confirm_samples() samples are the evidence.
  EXPECT_LE(t.first_id_seq, 3u + std::uint64_t(tracker.confirm_samples()) - 1u);
}

TEST(Tracker, TwoMovingLedsKeepTheirIdentities) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, {}, {});
  // Two always-on points approach to 3 px and part again.
  std::uint32_t left = 0, right = 0;
  for (std::uint64_t seq = 0; seq < 30; ++seq) {
    const float gap = 3.f + std::abs(float(seq) - 15.f) * 0.8f;
    tracker.update(seq, frame_points({{100.f - gap / 2, 50.f}, {100.f + gap / 2, 50.f}}));
    ASSERT_EQ(tracker.tracks().size(), 2u);
    const Track* a = &tracker.tracks()[0];
    const Track* b = &tracker.tracks()[1];
    if (a->mx > b->mx) std::swap(a, b);
    if (seq == 0) {
      left = a->id;
      right = b->id;
    }
    EXPECT_EQ(a->id, left) << seq;
    EXPECT_EQ(b->id, right) << seq;
  }
}

TEST(Tracker, TrackDiesAfterMaxMissed) {
  const CodeBook book = CodeBook::builtin_l12();
  TrackerParams p;
  p.max_missed = 4;
  Tracker tracker(book, p, {});
  tracker.update(0, frame_points({{10.f, 10.f}}));
  for (std::uint64_t seq = 1; seq <= 4; ++seq) {
    tracker.update(seq, {});
    EXPECT_EQ(tracker.tracks().size(), 1u);
  }
  tracker.update(5, {});
  EXPECT_EQ(tracker.tracks().size(), 0u);
}

TEST(Tracker, PredictionsForTheNextFrame) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, {}, {});
  for (std::uint64_t seq = 0; seq < 10; ++seq) tracker.update(seq, frame_points({{float(seq), 5.f}}));
  Predictions pr;
  tracker.predict(10, pr);
  ASSERT_EQ(pr.count, 1u);
  EXPECT_EQ(pr.for_seq, 10u);
  EXPECT_NEAR(pr.points[0].x, 10.f, 0.3f);
}

// A coasting track whose gate grew onto a LED that a newer track already follows: the two
// are merged, so the LED's detections are not split between them and it decodes.
TEST(Tracker, DuplicateTracksOnOneLedAreMerged) {
  const CodeBook book = CodeBook::builtin_l12();
  TrackerParams p;
  p.gate_px = 3;
  p.gate_growth_px = 2;
  Tracker tracker(book, p, {});
  // An old track at x=100 loses its LED, which reappears at x=110 a few frames later.
  for (std::uint64_t seq = 0; seq < 20; ++seq) tracker.update(seq, frame_points({{100.f, 50.f}}));
  const int id = 6;
  int decoded_at = -1;
  for (std::uint64_t seq = 20; seq < 60; ++seq) {
    const bool on = book.code(id)[seq % 12];
    tracker.update(seq, on ? frame_points({{110.f, 50.f}}) : std::vector<DetectedPoint>{});
    int near = 0;
    for (const Track& t : tracker.tracks()) near += std::abs(t.predict_x(seq) - 110.f) < 2.f;
    EXPECT_LE(near, 1) << "one track per LED, seq " << seq;
    for (const Track& t : tracker.tracks())
      if (t.signal == id && decoded_at < 0) decoded_at = int(seq);
  }
  EXPECT_GE(decoded_at, 0) << "the LED decodes";
  EXPECT_LE(decoded_at, 20 + tracker.confirm_samples() + 1);
}

namespace {
TrackerParams soft() {
  TrackerParams p;
  p.soft_bits = true;
  return p;
}
// Probes for every track, lit as `lit(track_index)` says.
std::vector<Probe> probes_for(const Tracker& t, const std::function<bool(std::size_t)>& lit) {
  std::vector<Probe> v;
  for (std::size_t i = 0; i < t.tracks().size(); ++i) {
    const Track& tr = t.tracks()[i];
    v.push_back({tr.id, lit(i) ? 40.0f : 0.5f, 1.0f, tr.x, tr.y});
  }
  return v;
}
}  // namespace

// Soft bits: the bit comes from the probe, not from whether a point was detected, so a LED
// that the detector misses in some ON frames still decodes.
TEST(Tracker, SoftBitsDecodeALedTheDetectorOftenMisses) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, soft(), {});
  const int id = 5;
  tracker.update(0, frame_points({{300.f, 200.f}}));
  for (std::uint64_t seq = 1; seq < 40; ++seq) {
    const bool on = book.code(id)[seq % 12];
    // Detected only in every third ON frame.
    const auto pts = on && seq % 3 == 0 ? frame_points({{300.f, 200.f}}) : std::vector<DetectedPoint>{};
    tracker.update(seq, pts, probes_for(tracker, [&](std::size_t) { return on; }));
  }
  ASSERT_EQ(tracker.tracks().size(), 1u);
  EXPECT_EQ(tracker.tracks()[0].signal, id);
}

// A new ID needs confirm_samples() consistent samples (17 for the L12 book at the default
// id_false_alarm: its 108 windows / 2^17 < 1e-3): the first matching window alone is not
// reported, and a run of decodes is, as soon as it spans that many samples.
TEST(Tracker, ANewIdIsReportedAfterConsistentDecodesOnly) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, {}, {});
  const int id = 3;
  std::uint64_t first_decode = 0, first_report = 0;
  for (std::uint64_t seq = 0; seq < 30; ++seq) {
    const bool on = seq == 0 || book.code(id)[seq % 12];
    tracker.update(seq, on ? frame_points({{100.f, 100.f}}) : std::vector<DetectedPoint>{});
    if (tracker.tracks().empty()) continue;
    const Track& t = tracker.tracks()[0];
    if (!first_decode && t.decision.signal == id) first_decode = seq;
    if (!first_report && t.signal == id) first_report = seq;
  }
  ASSERT_GT(first_decode, 0u);
  EXPECT_EQ(tracker.decoder().distinct_patterns(), 108);
  EXPECT_EQ(tracker.confirm_samples(), 17);
  EXPECT_EQ(first_report, first_decode + std::uint64_t(tracker.confirm_samples() - book.length()));
  TrackerParams stricter;
  stricter.id_false_alarm = 1e-4f;  // log2(108 / 1e-4) = 20.04
  EXPECT_EQ(Tracker(book, stricter, {}).confirm_samples(), 21);
}

// A glint flickering at random must not turn into an ID: over a long run its bits match
// one of the 144 patterns of a 12-bit window many times, but never consistently for long.
TEST(Tracker, AFlickeringGlintGetsNoId) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, soft(), {});
  std::mt19937 rng(11);
  std::bernoulli_distribution flicker(0.5);
  int reported = 0, decoded = 0;
  tracker.update(0, frame_points({{400.f, 300.f}}));
  for (std::uint64_t seq = 1; seq < 6000; ++seq) {
    const bool on = flicker(rng);
    tracker.update(seq, on ? frame_points({{400.f, 300.f}}) : std::vector<DetectedPoint>{},
                   probes_for(tracker, [&](std::size_t) { return on; }));
    for (const Track& t : tracker.tracks()) {
      // Its first few dozen frames are a young track's: a chance run there may still pass.
      if (seq > 100) reported += t.signal >= 0;
      decoded += t.decision.signal >= 0;
    }
  }
  EXPECT_GT(decoded, 20) << "single windows do match codes by chance";
  EXPECT_EQ(reported, 0) << "frames with a reported ID after the track proved noisy";
}

// Two LEDs 2 px apart with different codes stay two tracks (they are not merged as
// duplicates), each with its own ID.
TEST(Tracker, SoftBitsKeepTwoCloseLedsApart) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, soft(), {});
  const int a = 1, b = 6;
  tracker.update(0, frame_points({{200.f, 100.f}, {202.f, 100.f}}));
  for (std::uint64_t seq = 1; seq < 60; ++seq) {
    const bool on_a = book.code(a)[seq % 12], on_b = book.code(b)[seq % 12];
    std::vector<DetectedPoint> pts;
    if (on_a) pts.push_back({200.f, 100.f, 200, 5});
    if (on_b) pts.push_back({202.f, 100.f, 200, 5});
    tracker.update(seq, pts, probes_for(tracker, [&](std::size_t i) {
                     return tracker.tracks()[i].x < 201.f ? on_a : on_b;
                   }));
  }
  std::set<int> ids;
  for (const Track& t : tracker.tracks()) ids.insert(t.signal);
  EXPECT_EQ(ids, (std::set<int>{a, b}));
}

// A transmitter whose clock runs 0.5 % fast against the trigger slips one bit every 200
// frames. While its bit boundary crosses the 1 ms exposure (150 us trigger jitter on top),
// frames see part of one bit and part of the next. `light` turns the share of the exposure
// the LED was on into the probe's amplitude (noise sigma 1). Returns the frames after the
// first ID, and how many of them had no ID; checks that no other ID ever shows.
struct CrossingRun {
  int frames_after_first_id = 0, frames_without_id = 0, crossings = 0;
};
CrossingRun run_through_bit_boundary_crossings(const std::function<float(double)>& light,
                                              std::uint16_t detected_peak = 200) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, soft(), {});
  const int id = 0;
  constexpr double kPeriodUs = 1e6 / 30, kExposureUs = 1000, kDrift = 0.005;
  std::mt19937 rng(5);
  std::normal_distribution<double> jitter(0, 150);
  // Share of the exposure starting at t_us during which the LED is on.
  const auto on_share = [&](double t_us) {
    int lit = 0;
    for (int i = 0; i < 20; ++i) {
      const double t = (t_us + kExposureUs * (i + 0.5) / 20) * (1 + kDrift) / kPeriodUs + 0.3;
      lit += book.code(id)[std::size_t(std::floor(t)) % 12];
    }
    return lit / 20.0;
  };
  tracker.update(0, frame_points({{300.f, 200.f}}));
  CrossingRun run;
  double last_share = 0;
  for (std::uint64_t seq = 1; seq < 1400; ++seq) {
    const double share = on_share(double(seq) * kPeriodUs + jitter(rng));
    if (share > 0.2 && share < 0.8 && !(last_share > 0.2 && last_share < 0.8)) ++run.crossings;
    last_share = share;
    const float amplitude = light(share);
    const auto pts = amplitude > 20 ? std::vector<DetectedPoint>{{300.f, 200.f, detected_peak, 5}}
                                    : std::vector<DetectedPoint>{};
    std::vector<Probe> probes;
    for (const Track& t : tracker.tracks()) probes.push_back({t.id, amplitude + 0.5f, 1.0f, t.x, t.y});
    tracker.update(seq, pts, probes);
    EXPECT_EQ(tracker.tracks().size(), 1u) << "seq " << seq;
    if (tracker.tracks().size() != 1) return run;
    const Track& t = tracker.tracks()[0];
    EXPECT_TRUE(t.signal == id || t.signal == -1) << "never another ID, seq " << seq;
    if (run.frames_after_first_id > 0 || t.signal == id) {
      ++run.frames_after_first_id;
      run.frames_without_id += t.signal != id;
    }
  }
  return run;
}

// A LED in its linear range: the crossing's light is between the levels, and the samples
// flip between the old and the new phase. The held ID must ride through every crossing
// instead of being lost for a window's length each time.
TEST(Tracker, AHeldIdRidesThroughTheBitBoundaryCrossingsOfADriftingTransmitter) {
  const CrossingRun run = run_through_bit_boundary_crossings([](double share) { return float(40 * share); });
  ASSERT_GT(run.frames_after_first_id, 1300);
  EXPECT_GE(run.crossings, 5) << "the scenario has its slips";
  // Holding through the crossings: at most a few frames without the ID in all (before, a
  // crossing cost about L frames: 70 or more here).
  EXPECT_LE(run.frames_without_id, 10);
}

// A bright LED that saturates at 30 % of the exposure (as the bench's LEDs at 5 m do; its
// detected peak clips at 255): a straddled frame reads ON, and sure, wherever either bit was
// on. The hold matches those samples as straddled. (Without that, 69 frames here were lost
// without an ID.) The same light on a track whose peak does not clip (a LED's flank) gets
// no straddled match.
TEST(Tracker, AHeldIdRidesThroughTheCrossingsOfASaturatedLed) {
  const auto clipping = [](double share) { return float(40 * std::min(1.0, share / 0.3)); };
  const CrossingRun run = run_through_bit_boundary_crossings(clipping, 255);
  ASSERT_GT(run.frames_after_first_id, 1300);
  EXPECT_GE(run.crossings, 5) << "the scenario has its slips";
  EXPECT_LE(run.frames_without_id, 10);
  const CrossingRun flank = run_through_bit_boundary_crossings(clipping, 200);
  EXPECT_GT(flank.frames_without_id, 30);
}

// A steady source whose light sits at the ON threshold (a hot pixel, a texture peak): the
// probe's noise splits it into ON and OFF at random, and those random bits match a code now
// and then for the confirmation run too. It shows one level, not two, so it never gets an
// ID. Seen failing with min_contrast_snr = 0 (an ID reported in 3,155 of 20,000 frames).
TEST(Tracker, ASteadySourceAtTheThresholdGetsNoId) {
  const CodeBook book = CodeBook::builtin_l12();
  TrackerParams p = soft();
  p.noisy_frames = 1 << 20;  // the glint rule alone does not hide it: the contrast must
  Tracker tracker(book, p, {});
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0, 1);
  int reported = 0, decoded = 0;
  tracker.update(0, frame_points({{400.f, 300.f}}));
  for (std::uint64_t seq = 1; seq < 20000; ++seq) {
    std::vector<Probe> probes;
    for (const Track& t : tracker.tracks())
      probes.push_back({t.id, p.soft_snr + noise(rng), 1.0f, t.x, t.y});  // mean at the threshold
    tracker.update(seq, frame_points({{400.f, 300.f}}), probes);
    for (const Track& t : tracker.tracks()) {
      reported += t.reported_signal() >= 0;
      decoded += t.decision.signal >= 0;
    }
  }
  EXPECT_GT(decoded, 20) << "its random bits do match codes";
  EXPECT_EQ(reported, 0);
}

// ... while a blinking LED at the same light (ON at 8 sigma, OFF at 0) decodes as before.
TEST(Tracker, ADimBlinkingLedStillGetsItsId) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, soft(), {});
  std::mt19937 rng(8);
  std::normal_distribution<float> noise(0, 1);
  const int id = 7;
  tracker.update(0, frame_points({{400.f, 300.f}}));
  std::uint64_t first = 0;
  for (std::uint64_t seq = 1; seq < 200 && !first; ++seq) {
    const bool on = book.code(id)[seq % 12];
    std::vector<Probe> probes;
    for (const Track& t : tracker.tracks()) probes.push_back({t.id, (on ? 8.f : 0.f) + noise(rng), 1.0f, t.x, t.y});
    tracker.update(seq, on ? frame_points({{400.f, 300.f}}) : std::vector<DetectedPoint>{}, probes);
    for (const Track& t : tracker.tracks())
      if (t.reported_signal() == id) first = seq;
  }
  ASSERT_GT(first, 0u);
  EXPECT_LE(first, 12u + 2 + 4) << "L + 2 frames to confirm, plus a few to learn the OFF level";
}

// A LED that vanishes (occluded, or the drone jumped out of the track's gate): its old
// place reports no ID from the first frame in which its code was lit and nothing was there,
// long before the track dies (max_missed). Seen failing without the dark-where-lit rule:
// the ID was still shown in the first lit frame and after.
TEST(Tracker, AVanishedLedsPlaceHoldsNoId) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, soft(), {});
  const int id = 2;
  tracker.update(0, frame_points({{300.f, 200.f}}));
  std::uint64_t seq = 1;
  for (; seq < 60; ++seq) {
    const bool on = book.code(id)[seq % 12];
    tracker.update(seq, on ? frame_points({{300.f, 200.f}}) : std::vector<DetectedPoint>{},
                   probes_for(tracker, [&](std::size_t) { return on; }));
  }
  ASSERT_EQ(tracker.tracks().size(), 1u);
  ASSERT_EQ(tracker.tracks()[0].reported_signal(), id);
  // Gone: from here on the place is dark. The first frame the code is lit is the last one
  // the ID may be shown in (it is shown up to the frame before).
  std::uint64_t first_lit = 0;
  for (std::uint64_t s = seq; !first_lit; ++s)
    if (book.code(id)[s % 12]) first_lit = s;
  for (; seq < 80; ++seq) {
    tracker.update(seq, {}, probes_for(tracker, [](std::size_t) { return false; }));
    const bool shown = !tracker.tracks().empty() && tracker.tracks()[0].reported_signal() == id;
    if (seq >= first_lit) {
      EXPECT_FALSE(shown) << "seq " << seq << ", first lit frame " << first_lit;
    }
  }
}

namespace {
std::vector<DetectedPoint> point_at(float x, float y, std::uint16_t peak) { return {{x, y, peak, 5}}; }
}  // namespace

// A decoded LED that jumps further than the gate (a reappearance after an occlusion, a
// drone seen again after a fast move): the young track born where it reappeared continues
// the old track's code, so the old track takes it over with its ID. Back within a few
// frames, not the L + 2 a new ID needs. Seen failing without the handover: 14 frames.
TEST(Tracker, AJumpedLedGetsItsIdBackWithinAFewFrames) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, soft(), {});
  const int id = 4;
  float x = 300.f;
  std::uint64_t seq = 0, jumped = 0, back = 0;
  for (; seq < 120 && !back; ++seq) {
    if (seq == 60) { x = 307.f; jumped = seq; }
    const bool on = seq == 0 || book.code(id)[seq % 12];
    tracker.update(seq, on ? point_at(x, 200.f, 200) : std::vector<DetectedPoint>{},
                   probes_for(tracker, [&](std::size_t i) { return on && std::abs(tracker.tracks()[i].x - x) < 1.5f; }));
    if (seq == 59) {
      ASSERT_EQ(tracker.tracks().size(), 1u);
      ASSERT_EQ(tracker.tracks()[0].reported_signal(), id);
    }
    if (jumped)
      for (const Track& t : tracker.tracks())
        if (t.reported_signal() == id && std::abs(t.x - x) < 1.f) back = seq;
  }
  ASSERT_GT(back, 0u) << "the ID never came back at the new place";
  EXPECT_LE(back - jumped, 8u) << "frames from the jump to its ID at the new place";
}

// The same jump, with the LED's halo detected beside it (a bright spot's flank, four pixels
// from the LED and within the held track's reach). Both young tracks read the code, the
// halo's at a fifth of the light, and the halo's comes first. The ID goes to the LED's
// track, the brightest light without an ID in reach. Seen failing when the first young
// track that continued the code took it: the ID rode on the halo.
TEST(Tracker, AJumpedLedsIdGoesToTheLedNotToItsHalo) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, soft(), {});
  const int id = 4;
  const float halo_x = 304.f, halo_y = 199.f;
  float x = 300.f, y = 200.f;
  std::uint64_t jumped = 0, back = 0, on_halo = 0;
  const auto near = [](const Track& t, float px, float py) { return std::abs(t.x - px) < 1.f && std::abs(t.y - py) < 1.f; };
  for (std::uint64_t seq = 0; seq < 120 && !back; ++seq) {
    if (seq == 60) { x = 303.f; y = 203.f; jumped = seq; }
    const bool on = seq == 0 || book.code(id)[seq % 12];
    std::vector<DetectedPoint> pts;
    if (on && jumped) pts.push_back({halo_x, halo_y, 60, 5});
    if (on) pts.push_back({x, y, 200, 5});
    std::vector<Probe> probes;
    for (const Track& t : tracker.tracks()) {
      const float lit = near(t, x, y) ? 40.f : jumped && near(t, halo_x, halo_y) ? 8.f : 0.f;
      probes.push_back({t.id, on ? lit + 0.5f : 0.5f, 1.0f, t.x, t.y});
    }
    tracker.update(seq, pts, probes);
    if (seq == 59) {
      ASSERT_EQ(tracker.tracks().size(), 1u);
      ASSERT_EQ(tracker.tracks()[0].reported_signal(), id);
    }
    if (!jumped) continue;
    for (const Track& t : tracker.tracks()) {
      if (t.reported_signal() != id) continue;
      if (near(t, x, y)) back = seq;
      if (near(t, halo_x, halo_y)) ++on_halo;
    }
  }
  EXPECT_EQ(on_halo, 0u) << "frames the ID was reported on the halo";
  ASSERT_GT(back, 0u) << "the ID never came back at the LED";
  EXPECT_LE(back - jumped, 8u) << "frames from the jump to its ID at the LED";
}

// A bright LED leaves, a dimmer one is right beside where it was: the old track, coasting
// with its gate grown, does not take the dim point for its own flank. The dim LED gets a
// track at once, not after the old track has died (max_missed). Seen failing when every dim
// point in a coasting track's gate was suppressed: no track for 11 frames (seq 51).
TEST(Tracker, ADimLedBesideAVanishedBrightOneIsTrackedAtOnce) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, soft(), {});
  for (std::uint64_t seq = 0; seq < 40; ++seq) {
    const bool on = seq == 0 || book.code(1)[seq % 12];
    tracker.update(seq, on ? point_at(300.f, 200.f, 240) : std::vector<DetectedPoint>{},
                   probes_for(tracker, [&](std::size_t) { return on; }));
  }
  // Gone; a steady dim LED (a fifth of its light) 2.5 px away, inside the gate.
  std::uint64_t tracked_at = 0;
  for (std::uint64_t seq = 40; seq < 60 && !tracked_at; ++seq) {
    tracker.update(seq, point_at(302.5f, 200.f, 50),
                   probes_for(tracker, [&](std::size_t i) { return std::abs(tracker.tracks()[i].x - 302.5f) < 1.f; }));
    for (const Track& t : tracker.tracks())
      if (std::abs(t.x - 302.5f) < 1.f) tracked_at = seq;
  }
  ASSERT_GT(tracked_at, 0u);
  EXPECT_LE(tracked_at, 42u);
}

// A steady spot whose probe reads it now lit, now dark (its light at the track's own
// threshold: texture, a hot pixel) is one track. A point on a dark track's prediction is not
// another LED. Seen failing before that rule: a new track on the spot in every dark frame,
// up to 5 at once, and their joint fit read +-200 grey levels (false IDs in the desert).
TEST(Tracker, ASteadySpotReadDarkByItsProbeStartsNoSecondTrack) {
  const CodeBook book = CodeBook::builtin_l12();
  const TrackerParams p = soft();
  Tracker tracker(book, p, {});
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0, 1);
  std::size_t most = 0;
  tracker.update(0, frame_points({{400.f, 300.f}}));
  for (std::uint64_t seq = 1; seq < 600; ++seq) {
    std::vector<Probe> probes;
    for (const Track& t : tracker.tracks()) probes.push_back({t.id, p.soft_snr + noise(rng), 1.0f, t.x, t.y});
    tracker.update(seq, frame_points({{400.f, 300.f}}), probes);
    most = std::max(most, tracker.tracks().size());
  }
  EXPECT_EQ(most, 1u) << "tracks on one steady spot";
}

// A coasting track (its LED undetected for a few frames, its gate grown) does not take the
// point right under a fresh track's prediction: a pair's cost is measured in its own gate,
// so staying unmatched costs every track the same. Seen failing with raw squared pixels:
// the coasting track 4 px away took the point (it paid 36 to stay unmatched, the fresh one
// 9), the fresh track went unmatched, and on the bench a far drone's dim side LED jumped
// onto its bright middle one and was lost.
TEST(Tracker, ACoastingTrackDoesNotTakeTheFreshTracksPoint) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, soft(), {});
  const auto lit = [](float amp) { return amp; };
  for (std::uint64_t seq = 0; seq < 30; ++seq) {
    const bool b_seen = seq < 27;  // B's LED goes undetected and reads dark for 3 frames
    std::vector<DetectedPoint> pts = frame_points({{300.f, 200.f}});
    if (b_seen) pts.push_back({304.f, 200.f, 200, 5});
    std::vector<Probe> probes;
    for (const Track& t : tracker.tracks())
      probes.push_back({t.id, lit(t.x < 302.f || b_seen ? 40.f : 0.5f), 1.0f, t.x, t.y});
    tracker.update(seq, pts, probes);
  }
  ASSERT_EQ(tracker.tracks().size(), 2u);
  ASSERT_GE(tracker.tracks()[1].missed, 3u) << "B coasts, its gate grown to 6 px";
  // B's LED is lit again but not detected (a dim LED beside a bright one); A's point moved a
  // little.
  std::vector<Probe> probes;
  for (const Track& t : tracker.tracks()) probes.push_back({t.id, 40.f, 1.0f, t.x, t.y});
  tracker.update(30, frame_points({{300.2f, 200.f}}), probes);
  ASSERT_EQ(tracker.tracks().size(), 2u);
  const Track& a = tracker.tracks()[0];
  const Track& b = tracker.tracks()[1];
  EXPECT_TRUE(a.detected) << "the point under A's prediction is A's";
  EXPECT_NEAR(a.x, 300.2f, 0.3f);
  EXPECT_FALSE(b.detected);
  EXPECT_NEAR(b.x, 304.f, 0.3f) << "B stays at its LED";
}

// A track on the flank of a bright LED reads that LED's code at a few per cent of its light
// (an echo). Its first samples, read before its own levels were known, differ from the LED's,
// so its bits are not the same as the LED's for 16 frames, but its ID is: it is merged as an
// echo when it decodes, never reported. Seen failing when only equal bits counted: the echo
// reported the LED's ID for 2 frames, 4.2 px from the LED (a false ID in the swarm).
TEST(Tracker, AnEchoThatDecodesItsLedsIdIsMergedNotReported) {
  const CodeBook book = CodeBook::builtin_l12();
  Tracker tracker(book, soft(), {});
  const int id = 9;
  int echo_reported = 0;
  for (std::uint64_t seq = 0; seq < 120; ++seq) {
    const bool on = seq == 0 || book.code(id)[seq % 12];
    std::vector<DetectedPoint> pts = on ? point_at(300.f, 200.f, 250) : std::vector<DetectedPoint>{};
    if (seq == 40) pts.push_back({304.2f, 200.f, 20, 3});  // the echo's one detection
    std::vector<Probe> probes;
    for (const Track& t : tracker.tracks()) {
      const bool echo = t.x > 302.f;
      // The echo's first two lit frames read under the plain SNR test (4 noise sigmas).
      const float lit = echo ? (seq < 44 ? 3.5f : 7.f) : 430.f;
      probes.push_back({t.id, on ? lit : 0.5f, 1.0f, t.x, t.y});
    }
    tracker.update(seq, pts, probes);
    for (const Track& t : tracker.tracks())
      if (t.x > 302.f && t.reported_signal() >= 0) ++echo_reported;
  }
  EXPECT_EQ(echo_reported, 0) << "frames in which the echo reported an ID";
  ASSERT_FALSE(tracker.tracks().empty());
  EXPECT_EQ(tracker.tracks()[0].reported_signal(), id);
}
