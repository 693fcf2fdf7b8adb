#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "bench/score_csv.hpp"
#include "bench/scoring.hpp"
#include "bench/variant_summary.hpp"

using namespace uvdar;

namespace {
fakes::Scenario two_step_scenario() {
  auto r = fakes::parse_scenario("steps_m = [5, 10]\nframes_per_step = 10\n[[transmitter]]\nstepped = true\nsignals = [0, -1, -1, -1]\n",
                                 "s.toml");
  return r.scenario;
}
fakes::LedTruth led(int signal, double x, double y) {
  fakes::LedTruth t;
  t.signal = signal;
  t.transmitter = 0;
  t.pixel = {x, y};
  t.in_image = true;
  t.facing = 1;
  t.bearing = Eigen::Vector3d(0, 0, 1);
  return t;
}
pipeline::FrameResult result_with(std::initializer_list<std::tuple<int, float, float>> tracks) {
  pipeline::FrameResult r;
  for (auto [sig, x, y] : tracks) {
    pipeline::TrackReport& t = r.tracks[r.count++];
    t.signal = std::int16_t(sig);
    t.x = x;
    t.y = y;
    t.bearing_camera = {0, 0, 1};
  }
  r.points = r.count;
  return r;
}
}  // namespace

TEST(Scorer, EntriesErrorsPresenceAndFalseIds) {
  const fakes::Scenario sc = two_step_scenario();
  bench::Scorer s(sc, false, "static");
  const std::vector<fakes::LedTruth> truth{led(0, 100, 100)};
  // Step 0 (frames 0-9): frames 0-3 nothing decoded, 4-9 right ID at the LED.
  for (std::uint64_t seq = 0; seq < 10; ++seq)
    s.add(seq, truth, seq < 4 ? result_with({{-1, 100.f, 100.f}}) : result_with({{0, 100.5f, 100.f}}));
  // Step 1 (frames 10-19): a wrong ID at the LED in 5 frames, a ghost ID far away in 2,
  // and 3 frames missing altogether.
  for (std::uint64_t seq = 10; seq < 20; ++seq) {
    if (seq < 15) s.add(seq, truth, result_with({{3, 100.f, 100.f}}));
    else if (seq < 17) s.add(seq, truth, result_with({{0, 300.f, 300.f}}));
    else s.add_missing(seq, truth);
  }
  const auto rows = s.rows();
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].distance_m, 5);
  EXPECT_EQ(rows[0].entries, 6u);
  EXPECT_EQ(rows[0].errors, 0u);
  EXPECT_DOUBLE_EQ(rows[0].error_rate, 0.0);
  EXPECT_DOUBLE_EQ(rows[0].presence.at(0), 0.6);
  EXPECT_DOUBLE_EQ(rows[0].first_id_frames, 4.0);
  EXPECT_NEAR(rows[0].bearing_median_deg, 0.0, 1e-6);
  EXPECT_EQ(rows[1].distance_m, 10);
  EXPECT_EQ(rows[1].entries, 7u);
  EXPECT_EQ(rows[1].errors, 7u) << "wrong IDs and ghost IDs are both errors";
  EXPECT_DOUBLE_EQ(rows[1].presence.at(0), 0.0) << "missing frames count as absent";
  EXPECT_NEAR(rows[1].false_ids_per_s, 2.0 / (10.0 / 60.0), 1e-9);
  EXPECT_TRUE(std::isnan(rows[1].first_id_frames));
}

// A LED that jumps leaves its track coasting at the old place: that ID lingers while the
// track had it right at most linger_frames frames before, and false after; an ID nobody had
// right there is false from the first frame. Both are errors.
TEST(Scorer, AnIdLeftAtItsLedsOldPlaceLingersForMaxMissedFramesThenIsFalse) {
  const fakes::Scenario sc = two_step_scenario();
  bench::Scorer s(sc, false, "local", /*linger_frames=*/3);
  auto frame = [](std::uint32_t track, int signal, float x) {
    pipeline::FrameResult r;
    pipeline::TrackReport& t = r.tracks[r.count++];
    t.track_id = track;
    t.signal = std::int16_t(signal);
    t.x = x;
    t.y = 100;
    t.bearing_camera = {0, 0, 1};
    return r;
  };
  // Frames 0-9 (step 0): track 7 right at the LED at x = 100 up to frame 4; the LED then sits
  // at x = 200 and the track stays at 100 with its ID for frames 5-9.
  for (std::uint64_t seq = 0; seq < 10; ++seq)
    s.add(seq, {led(0, seq < 5 ? 100 : 200, 100)}, frame(7, 0, 100));
  // Frames 10-11 (step 1): track 9, never right, reports the ID at x = 300.
  for (std::uint64_t seq = 10; seq < 12; ++seq) s.add(seq, {led(0, 200, 100)}, frame(9, 0, 300));
  const auto rows = s.rows();
  ASSERT_EQ(rows.size(), 2u);
  const double s0 = 10.0 / 60.0, s1 = 2.0 / 60.0;  // the steps' durations
  EXPECT_EQ(rows[0].errors, 5u);
  EXPECT_NEAR(rows[0].lingering_ids_per_s, 3 / s0, 1e-9) << "frames 5, 6, 7: 1-3 frames after its last right one";
  EXPECT_NEAR(rows[0].false_ids_per_s, 2 / s0, 1e-9) << "frames 8, 9: past max_missed";
  EXPECT_NEAR(rows[1].lingering_ids_per_s, 0.0, 1e-9);
  EXPECT_NEAR(rows[1].false_ids_per_s, 2 / s1, 1e-9);
  // Without a linger window (the default) every one of them is false.
  bench::Scorer strict(sc, false, "local");
  for (std::uint64_t seq = 0; seq < 10; ++seq)
    strict.add(seq, {led(0, seq < 5 ? 100 : 200, 100)}, frame(7, 0, 100));
  EXPECT_NEAR(strict.rows()[0].false_ids_per_s, 5 / s0, 1e-9);
  EXPECT_NEAR(strict.rows()[0].lingering_ids_per_s, 0.0, 1e-9);
}

// The LEDs' SNR is the sensitivity curve's axis: over variants it is pooled over every LED of
// every variant (not the worst variant's), the same in the worst and the median row, and the
// CSV appends it as snr_median, snr_min, snr_max.
TEST(VariantSummary, PoolsTheLedSnrOverVariantsAndWritesItLast) {
  std::vector<std::vector<uvdar::bench::ScoreRow>> runs(3);
  const double snr[3][2] = {{4, 8}, {5, 9}, {6, 30}};
  for (int k = 0; k < 3; ++k) {
    uvdar::bench::ScoreRow r;
    r.scenario = "sensitivity";
    r.mode = "local";
    r.presence = {{0, 0.1 * k}, {1, 0.5}};
    r.presence_mean = 0.5;
    r.snr = {{0, snr[k][0]}, {1, snr[k][1]}};
    runs[std::size_t(k)].push_back(r);
  }
  const auto s = uvdar::bench::summarize_variants(runs, {0, 1, 2});
  ASSERT_EQ(s.size(), 1u);
  for (const auto* r : {&s[0].worst, &s[0].median}) {
    EXPECT_DOUBLE_EQ(r->snr_median, 7.0);  // of 4 5 6 8 9 30
    EXPECT_DOUBLE_EQ(r->snr_min, 4.0);
    EXPECT_DOUBLE_EQ(r->snr_max, 30.0);
  }
  std::ostringstream o;
  uvdar::bench::write_score_csv(o, s);
  std::istringstream in(o.str());
  std::string header, worst;
  std::getline(in, header);
  std::getline(in, worst);
  EXPECT_TRUE(header.ends_with(",snr_median,snr_min,snr_max")) << header;
  EXPECT_TRUE(worst.ends_with(",7.00,4.00,30.00")) << worst;
}
