// The bench's regression guard (bench/regression_guard.hpp) on hand-made rows: each way a
// run can be worse than the recorded figures fails it, an equal run passes; the worst and
// median over variants it is fed (bench/variant_summary.hpp); and the bench's modes run the
// daemon's settings (bench/shipped_config.hpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "bench/bench_modes.hpp"
#include "bench/regression_guard.hpp"
#include "bench/shipped_config.hpp"
#include "bench/variant_summary.hpp"
#include "daemon/config.hpp"

using namespace uvdar;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bench::ScoreRow row(const std::string& mode, int step) {
  bench::ScoreRow r;
  r.scenario = "range-1000us";
  r.mode = mode;
  r.step = step;
  r.transmitter = 0;
  r.distance_m = 5.0 * (step + 1);
  r.entries = 300;
  r.errors = 3;
  r.error_rate = 0.01;
  r.presence = {{0, 0.9}, {1, 0.9}, {3, 0.9}};
  r.presence_mean = 0.9;
  r.false_ids_per_s = 0.5;
  r.bearing_median_deg = 0.01;
  r.bearing_p95_deg = 0.05;
  r.first_id_frames = 13;
  return r;
}

std::vector<bench::ScoreRow> recorded_run() { return {row("static", 0), row("static", 1), row("local", 0), row("local", 1)}; }

// The run as recorded, through the file format the bench writes and reads.
std::vector<bench::ExpectedRow> recorded() {
  std::stringstream file;
  bench::write_expected(file, recorded_run(), {}, "bench_guard_test");
  const bench::ExpectedFile f = bench::parse_expected(file, "recorded.csv");
  EXPECT_TRUE(f.ok()) << (f.errors.empty() ? "" : f.errors.front());
  EXPECT_EQ(f.rows.size(), 4u);
  return f.rows;
}

// Checks `run` against the recorded rows; returns the failures, joined.
std::string failures(const std::vector<bench::ScoreRow>& run, const std::vector<bench::ExpectedRow>& expected = recorded()) {
  const bench::GuardResult g = bench::check_against_expected(run, expected);
  std::string all;
  for (const auto& f : g.failures) all += f + "\n";
  return all;
}

}  // namespace

TEST(BenchGuard, AnEqualRunPasses) {
  const bench::GuardResult g = bench::check_against_expected(recorded_run(), recorded());
  EXPECT_TRUE(g.ok()) << g.failures.front();
  EXPECT_EQ(g.compared, 4);
}

TEST(BenchGuard, ChangesWithinTheTolerancesPass) {
  auto run = recorded_run();
  bench::ScoreRow& r = run[3];
  r.error_rate += 0.04;
  r.presence_mean -= 0.04;
  r.false_ids_per_s += 0.5;  // one false ID more in a 2 s short step
  r.bearing_median_deg += 0.02;
  r.bearing_p95_deg += 0.08;
  r.first_id_frames += 0.4;
  EXPECT_EQ(failures(run), "");
}

TEST(BenchGuard, AWorseErrorRateOrPresenceFails) {
  auto run = recorded_run();
  run[1].error_rate = 0.07;
  run[2].presence_mean = 0.84;
  const std::string f = failures(run);
  EXPECT_NE(f.find("range-1000us static at 10.0 m (tx 0): error rate 0.0700, recorded 0.0100"), std::string::npos) << f;
  EXPECT_NE(f.find("range-1000us local at 5.0 m (tx 0): presence 0.8400, recorded 0.9000"), std::string::npos) << f;
  EXPECT_EQ(std::count(f.begin(), f.end(), '\n'), 2) << f;
}

TEST(BenchGuard, AMissingRowFails) {
  auto run = recorded_run();
  run.pop_back();  // as if run with fewer steps, modes or scenarios
  const std::string f = failures(run);
  EXPECT_NE(f.find("local at 10.0 m (tx 0): recorded, but missing from this run"), std::string::npos) << f;
  // Only the recorded rows of one mode: every row of the other is missing.
  const std::string g = failures({row("static", 0), row("static", 1)});
  EXPECT_EQ(std::count(g.begin(), g.end(), '\n'), 2) << g;
}

TEST(BenchGuard, ARowThatIsNotRecordedFails) {
  auto run = recorded_run();
  run.push_back(row("kl", 0));
  const std::string f = failures(run);
  EXPECT_NE(f.find("kl at 5.0 m (tx 0): not recorded, so not guarded"), std::string::npos) << f;
}

TEST(BenchGuard, NothingDecodedWhereTheRecordedRowDecodedFails) {
  auto run = recorded_run();
  run[0].entries = 0;
  run[0].error_rate = kNaN;  // no entries: no error rate
  const std::string f = failures(run);
  EXPECT_NE(f.find("static at 5.0 m (tx 0): nothing decoded, no error rate (recorded error rate 0.0100)"),
            std::string::npos)
      << f;
}

TEST(BenchGuard, WrongIdsWhereTheRecordedRowDecodedNothingFail) {
  auto rec_run = recorded_run();
  rec_run[0].error_rate = kNaN;
  rec_run[0].entries = 0;
  std::stringstream file;
  bench::write_expected(file, rec_run, {}, "test");
  const auto expected = bench::parse_expected(file, "recorded.csv").rows;
  ASSERT_EQ(expected.size(), 4u);
  EXPECT_TRUE(std::isnan(expected[0].error_rate));
  EXPECT_EQ(failures(rec_run, expected), "");  // still nothing decoded: as recorded
  auto run = rec_run;
  run[0].error_rate = 0.5;
  const std::string f = failures(run, expected);
  EXPECT_NE(f.find("static at 5.0 m (tx 0): error rate 0.5000, recorded -"), std::string::npos) << f;
}

TEST(BenchGuard, MoreFalseIdsFail) {
  auto run = recorded_run();
  run[1].false_ids_per_s = 1.5;  // two more in a 2 s step
  const std::string f = failures(run);
  EXPECT_NE(f.find("static at 10.0 m (tx 0): false IDs/s 1.5000, recorded 0.5000"), std::string::npos) << f;
}

TEST(BenchGuard, AWorseBearingErrorFails) {
  auto run = recorded_run();
  run[0].bearing_median_deg = 0.01 + 0.18;  // a 0.8 px position bias on the fisheye
  run[1].bearing_p95_deg = 0.05 + 0.11;
  run[2].bearing_median_deg = run[2].bearing_p95_deg = kNaN;  // no right ID any more
  const std::string f = failures(run);
  EXPECT_NE(f.find("static at 5.0 m (tx 0): bearing error median deg 0.1900"), std::string::npos) << f;
  EXPECT_NE(f.find("static at 10.0 m (tx 0): bearing error p95 deg 0.1600"), std::string::npos) << f;
  EXPECT_NE(f.find("local at 5.0 m (tx 0): no right ID, no bearing error"), std::string::npos) << f;
}

TEST(BenchGuard, ALaterFirstIdFails) {
  auto run = recorded_run();
  run[3].first_id_frames = 14;  // one confirmation more
  run[2].first_id_frames = kNaN;  // no signal decoded any more
  const std::string f = failures(run);
  EXPECT_NE(f.find("local at 10.0 m (tx 0): frames to first ID 14.0000, recorded 13.0000"), std::string::npos) << f;
  EXPECT_NE(f.find("local at 5.0 m (tx 0): no signal decoded, no time to first ID"), std::string::npos) << f;
}

TEST(BenchGuard, ALowPresenceRowNeedsANote) {
  auto rec_run = recorded_run();
  rec_run[1].presence_mean = 0.05;  // cannot fall by the tolerance
  std::stringstream file;
  bench::write_expected(file, rec_run, {}, "test");
  auto expected = bench::parse_expected(file, "recorded.csv").rows;
  ASSERT_EQ(expected.size(), 4u);
  const std::string f = failures(rec_run, expected);
  EXPECT_NE(f.find("static at 10.0 m (tx 0): recorded presence 0.0500"), std::string::npos) << f;
  EXPECT_EQ(std::count(f.begin(), f.end(), '\n'), 1) << f;
  expected[1].note = "static's range limit, kept for its error rate";
  EXPECT_EQ(failures(rec_run, expected), "");
}

TEST(BenchGuard, ReRecordingKeepsTheNotes) {
  auto expected = recorded();
  expected[2].note = "why, with a comma, kept";
  std::stringstream file;
  bench::write_expected(file, recorded_run(), expected, "test");
  const auto again = bench::parse_expected(file, "recorded.csv");
  ASSERT_TRUE(again.ok());
  ASSERT_EQ(again.rows.size(), 4u);
  EXPECT_EQ(again.rows[2].note, "why, with a comma, kept");
  EXPECT_EQ(again.rows[0].note, "");
}

TEST(BenchGuard, MalformedRecordedFiguresAreReportedWithTheirLine) {
  const std::string header = std::string(bench::kExpectedHeader) + "\n";
  auto errors_of = [](const std::string& text) {
    std::stringstream in(text);
    const auto f = bench::parse_expected(in, "e.csv");
    return f.errors.empty() ? std::string() : f.errors.front();
  };
  EXPECT_NE(errors_of("scenario,mode,step,transmitter,distance_m,error_rate,presence_mean\n").find("e.csv:1: the header"),
            std::string::npos);
  EXPECT_NE(errors_of(header + "a,static,0,0,5,nan,0.9,0,0.01,0.02,13,\n").find("e.csv:2: malformed"), std::string::npos);
  EXPECT_NE(errors_of(header + "a,static,0,0,5,0.01,0.9,0,0.01\n").find("e.csv:2: expected 12 columns"),
            std::string::npos);
  EXPECT_NE(errors_of(header + "a,static,0,0,5,0,0.9,0,0.01,0.02,13,\na,static,0,0,5,0,0.9,0,0.01,0.02,13,\n")
                .find("e.csv:3: row a static at 5.0 m (tx 0) is recorded twice"),
            std::string::npos);
  EXPECT_NE(errors_of(header).find("no recorded rows"), std::string::npos);
  EXPECT_EQ(errors_of(header + "a,static,0,0,5,-,0.9,0,-,-,-,\n"), "");
}

TEST(BenchModes, RunTheShippedSettingsButForTheirDetectorMode) {
  const std::string text =
      "[tracker]\nid_false_alarm = 0.01\n[[camera]]\nbackend = \"fake\"\n[camera.detector]\nthreshold = 80\n";
  const bench::ShippedConfig s = bench::parse_shipped_config(text, "<test>", false);
  ASSERT_TRUE(s.ok()) << s.errors.front();
  for (const bench::BenchMode& m : bench::bench_modes()) {
    const pipeline::CameraPipelineConfig c = m.configure(s.pipeline);
    EXPECT_EQ(c.detector.threshold, 80) << m.name;
    EXPECT_EQ(c.detector.threshold_diff, 40) << m.name;  // the loader's T/2
    EXPECT_EQ(c.tracker.id_false_alarm, 0.01f) << m.name;
    EXPECT_EQ(c.detector_mode, m.detector_mode) << m.name;
  }
}

TEST(BenchModes, TheShippedConfigMustBeTheLoadersDefaults) {
  // The source tree's file as it is: equal to the loader's defaults.
  const bench::ShippedConfig shipped = bench::load_shipped_config(UVDAR_SOURCE_DIR "/config/uvdar-rx.toml", true);
  EXPECT_TRUE(shipped.ok()) << shipped.errors.front();
  // A changed default in the file only: the bench refuses to run it as the daemon's.
  const daemon::ConfigResult defaults = daemon::load_config("");
  ASSERT_TRUE(defaults.ok());
  const std::string t = std::to_string(defaults.config.cameras.front().detector.threshold);
  const std::string raised = std::to_string(defaults.config.cameras.front().detector.threshold + 30);
  const bench::ShippedConfig changed = bench::parse_shipped_config(
      "[[camera]]\nbackend = \"fake\"\n[camera.detector]\nthreshold = " + raised + "\n", "<test>", true);
  ASSERT_FALSE(changed.ok());
  EXPECT_NE(changed.errors.front().find("detector.threshold = " + raised + ", but the loader's default is detector.threshold = " + t),
            std::string::npos)
      << changed.errors.front();
}

TEST(BenchGuard, TheFileSaysHowItWasRecorded) {
  std::stringstream file;
  bench::write_expected(file, recorded_run(), {}, "uvdar-bench --short --variants 4 --variants-set tuning");
  const auto f = bench::parse_expected(file, "recorded.csv");
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f.recorded_by, "uvdar-bench --short --variants 4 --variants-set tuning");
  // The format before variants: the same sentence went on after the command.
  std::stringstream old("# Recorded by uvdar-bench --short. The regression guard (bench/regression_guard.hpp)\n" +
                        std::string(bench::kExpectedHeader) + "\na,static,0,0,5,0,0.9,0,0.01,0.02,13,\n");
  EXPECT_EQ(bench::parse_expected(old, "old.csv").recorded_by, "uvdar-bench --short");
}

// Three variants of one row: the worst is each figure's worst, wherever it came from; the
// median each figure's median; "none" (NaN) is left out unless every variant has none.
TEST(BenchVariants, WorstAndMedianAreTakenFigureByFigure) {
  bench::ScoreRow a = row("local", 0), b = a, c = a;
  a.presence = {{0, 0.95}, {1, 0.90}};
  a.presence_mean = 0.925;
  a.error_rate = 0.01;
  a.false_ids_per_s = 0.0;
  a.first_id_frames = 13;
  b.presence = {{0, 0.40}, {1, 0.99}};
  b.presence_mean = 0.695;
  b.error_rate = kNaN;  // nothing decoded in this variant
  b.false_ids_per_s = 1.5;
  b.first_id_frames = kNaN;
  c.presence = {{0, 0.80}, {1, 0.70}};
  c.presence_mean = 0.75;
  c.error_rate = 0.2;
  c.entries = 50;
  c.errors = 10;
  c.false_ids_per_s = 0.5;
  c.first_id_frames = 20;
  const auto s = bench::summarize_variants({{a}, {b}, {c}}, {0, 7, 9});
  ASSERT_EQ(s.size(), 1u);
  const bench::ScoreRow& w = s[0].worst;
  const bench::ScoreRow& m = s[0].median;
  EXPECT_EQ(s[0].variants, 3);
  EXPECT_EQ(s[0].worst_seed, 7u) << "the variant with the lowest mean presence";
  EXPECT_DOUBLE_EQ(w.presence_mean, 0.695);
  EXPECT_DOUBLE_EQ(m.presence_mean, 0.75);
  EXPECT_DOUBLE_EQ(w.presence.at(0), 0.40);
  EXPECT_DOUBLE_EQ(w.presence.at(1), 0.70) << "per signal, from another variant";
  EXPECT_DOUBLE_EQ(m.presence.at(1), 0.90);
  EXPECT_DOUBLE_EQ(w.error_rate, 0.2);
  EXPECT_DOUBLE_EQ(m.error_rate, 0.105) << "median of the two that have one";
  EXPECT_EQ(w.entries, 50u);
  EXPECT_EQ(w.errors, 10u) << "entries and errors of the variant with the worst error rate";
  EXPECT_DOUBLE_EQ(w.false_ids_per_s, 1.5);
  EXPECT_DOUBLE_EQ(m.false_ids_per_s, 0.5);
  EXPECT_DOUBLE_EQ(w.first_id_frames, 20);
  // Every variant without a figure: none.
  a.error_rate = c.error_rate = kNaN;
  EXPECT_TRUE(std::isnan(bench::summarize_variants({{a}, {b}, {c}}, {0, 1, 2})[0].worst.error_rate));
}

TEST(BenchVariants, ARowSomeVariantsLackIsSummedOverTheOthersAndTheGuardSeesTheWorst) {
  const auto s = bench::summarize_variants({recorded_run(), {row("static", 0)}}, {0, 1});
  ASSERT_EQ(s.size(), 4u);
  EXPECT_EQ(s[0].variants, 2);
  EXPECT_EQ(s[3].variants, 1);
  // A variant that is worse than recorded fails the guard through the worst.
  auto bad = recorded_run();
  bad[2].presence_mean = 0.5;
  std::vector<bench::ScoreRow> worst;
  for (const auto& v : bench::summarize_variants({recorded_run(), bad}, {0, 1})) worst.push_back(v.worst);
  const std::string f = failures(worst);
  EXPECT_NE(f.find("local at 5.0 m (tx 0): presence 0.5000, recorded 0.9000"), std::string::npos) << f;
}
