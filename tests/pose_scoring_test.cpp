// The bench's position scores (bench/pose_scoring.hpp): the error measures against a known
// truth, the layout the bench derives from the scene against what the scene renders, which
// transmitters are scored, the scorer end to end on frame results made from the truth, the
// variant summary and the CSV columns.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <set>
#include <sstream>

#include "bench/pose_scoring.hpp"
#include "bench/score_csv.hpp"
#include "bench/variant_summary.hpp"
#include "fakes/scenario.hpp"

using namespace uvdar;

namespace {

std::shared_ptr<const pipeline::CameraModel> fisheye() {
  return pipeline::make_ocam(pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "builtin").calib);
}

// The daemon's forward mount (optical z -> body x, x -> -y, y -> -z).
pipeline::CameraMount forward_mount() {
  pipeline::CameraMount m;
  m.body_from_camera << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return m;
}

fakes::Scenario scenario(const std::string& text) {
  auto r = fakes::parse_scenario(text, "s.toml");
  EXPECT_TRUE(r.ok()) << (r.errors.empty() ? "" : r.errors.front());
  return r.scenario;
}

// One transmitter stepping 15 m then 20 m, LEDs unclipped (peak about 100 at 15 m).
const char* kTwoSteps =
    "steps_m = [15, 20]\nframes_per_step = 40\n[[transmitter]]\nstepped = true\nlateral_m = 0.3\nheight_m = -0.2\n"
    "heading_deg = 45\nsignals = [0, 1, 3, -1]\n";

// A frame result with a decoded, detected track at every visible LED of the truth (exact
// pixel and bearing, the peak the scene renders on its sky), `max_leds` of them at most.
pipeline::FrameResult result_from_truth(const std::vector<fakes::LedTruth>& truth, double sky, int ids_per_target,
                                        int max_leds = 4) {
  pipeline::FrameResult r;
  for (const fakes::LedTruth& led : truth) {
    if (!led.visible() || int(r.count) >= max_leds) continue;
    pipeline::TrackReport& t = r.tracks[r.count++];
    t.track_id = r.count;
    t.signal = std::int16_t(led.signal);
    t.target = std::int16_t(led.signal / ids_per_target);
    t.x = float(led.pixel.x());
    t.y = float(led.pixel.y());
    t.bearing_camera = {float(led.bearing.x()), float(led.bearing.y()), float(led.bearing.z())};
    t.peak = std::uint16_t(std::min(255.0, std::round(led.peak + sky)));
  }
  r.points = r.count;
  return r;
}

pipeline::NeighbourPositionsConfig shipped_like() {
  pipeline::NeighbourPositionsConfig c;
  c.estimator.ids_per_target = 4;
  c.max_targets = 4;
  c.type_of_target.assign(4, -1);
  return c;
}

}  // namespace

TEST(PoseScoring, RelativeDistanceErrorIsTheRangeErrorOverTheTrueRange) {
  EXPECT_NEAR(bench::relative_distance_error({0, 0, 10.5}, {0, 0, 10}), 0.05, 1e-12);
  EXPECT_NEAR(bench::relative_distance_error({0, 0, 9}, {0, 0, 10}), 0.10, 1e-12);
  EXPECT_NEAR(bench::relative_distance_error({6, 0, 8}, {0, 0, 10}), 0.0, 1e-12) << "a range error, not a position error";
  EXPECT_TRUE(std::isnan(bench::relative_distance_error({1, 0, 0}, {0, 0, 0})));
}

TEST(PoseScoring, HeadingErrorWrapsToHalfATurn) {
  const double d = M_PI / 180;
  EXPECT_NEAR(bench::heading_error_deg(350 * d, 10 * d), 20, 1e-9);
  EXPECT_NEAR(bench::heading_error_deg(-179 * d, 179 * d), 2, 1e-9);
  EXPECT_NEAR(bench::heading_error_deg(30 * d, -60 * d), 90, 1e-9);
  EXPECT_NEAR(bench::heading_error_deg(0, M_PI), 180, 1e-9);
}

TEST(PoseScoring, TruthHeadingIsTheFakesHeadingPlusHalfATurnOnTheForwardMount) {
  const Eigen::Matrix3d m = forward_mount().body_from_camera;
  for (double h : {0.0, 30.0, -70.0, 150.0, 45.0})
    EXPECT_NEAR(bench::heading_error_deg(bench::truth_heading_rad(h, m), (h + 180) * M_PI / 180), 0, 1e-9) << h;
  // A camera looking left (yawed +90 deg about up): a nose at the camera points right of ours.
  const Eigen::Matrix3d left = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix() * m;
  EXPECT_NEAR(bench::heading_error_deg(bench::truth_heading_rad(0, left), -M_PI / 2), 0, 1e-9);
}

TEST(PoseScoring, LayoutDerivedFromTheSceneIsWhatTheSceneRenders) {
  fakes::Scene scene;
  fakes::Transmitter tx;
  tx.path = {fakes::Pose{0, {0.5, -0.2, 9}, 35}};
  tx.arm_signals = {4, 5, 7, -1};
  tx.arm_half_span_m = 0.21;  // a variant's frame size
  scene.transmitters = {tx};
  fakes::SceneModel model(scene, pipeline::CodeBook::builtin_l12(), fisheye());
  const pipeline::TargetGeometry g = fakes::led_geometry(model.scene().transmitters[0], 4);
  ASSERT_EQ(g.leds.size(), 6u) << "two LEDs on each arm with a signal";
  EXPECT_EQ(pipeline::validate_geometry(g, 4), "");
  std::vector<fakes::LedTruth> truth;
  model.leds(0, truth);
  ASSERT_EQ(truth.size(), 3u);
  // The target's body axes in the optical frame, as docs/pose.md states them.
  const double yaw = 35 * M_PI / 180;
  const Eigen::Vector3d bx(std::sin(yaw), 0, -std::cos(yaw)), bz(0, -1, 0), by = bz.cross(bx);
  Eigen::Matrix3d cam_from_target;
  cam_from_target << bx, by, bz;
  for (const fakes::LedTruth& led : truth) {
    double facing = 0;
    int found = 0;
    for (const pipeline::LedSpec& l : g.leds) {
      if (l.local_id != led.signal % 4) continue;
      ++found;
      EXPECT_LT((tx.path[0].position + cam_from_target * l.position - led.position).norm(), 1e-9) << led.signal;
      facing += std::max(0.0, (cam_from_target * pipeline::emission_axis(l)).dot(-led.bearing));
    }
    EXPECT_EQ(found, 2) << led.signal;
    EXPECT_NEAR(facing, led.facing, 1e-9) << "the layout's LED axes are the rendered ones, signal " << led.signal;
  }
}

TEST(PoseScoring, OnlyTransmittersWithATargetOfTheirOwnAreScored) {
  fakes::Scene scene;
  fakes::Transmitter a, b, c, d, e;
  a.arm_signals = {5, 5, 5, 5};     // one local id on four arm ends: no layout
  b.arm_signals = {8, 9, 11, -1};   // target 2, alone
  c.arm_signals = {3, 4, -1, -1};   // targets 0 and 1
  d.arm_signals = {0, 1, -1, -1};   // target 0, shared with c
  e.arm_signals = {-1, -1, -1, -1};
  scene.transmitters = {a, b, c, d, e};
  const bench::PoseTargets t = bench::pose_targets(scene, shipped_like());
  ASSERT_EQ(t.target_of_transmitter.size(), 5u);
  EXPECT_EQ(t.target_of_transmitter[0], -1);
  EXPECT_EQ(t.target_of_transmitter[1], 2);
  EXPECT_EQ(t.target_of_transmitter[2], -1);
  EXPECT_EQ(t.target_of_transmitter[3], -1);
  EXPECT_EQ(t.target_of_transmitter[4], -1);
  EXPECT_EQ(t.notes.size(), 4u);
  // Target 2 uses the scene's layout, every other target the shipped default.
  ASSERT_EQ(t.config.types.size(), 2u);
  EXPECT_EQ(t.config.type_of_target[2], 1);
  EXPECT_EQ(t.config.types[1].leds.size(), 6u);
  EXPECT_EQ(t.config.type_of_target[0], -1);
}

// swarm's four drones of two signals each (0 1, 3 4, 6 7, 9 10): grouped by four, the second
// spans targets 0 and 1, which the first and third also use, so only the last is scored; its scenario says ids_per_target = 3, and then
// every drone is a target of its own with the two LEDs it draws.
TEST(PoseScoring, AScenarioThatGroupsItsSignalsByThreeHasEveryDroneScored) {
  const fakes::Scenario sc = scenario(
      "ids_per_target = 3\nframes = 10\n"
      "[[transmitter]]\nsignals = [0, 1, -1, -1]\n[[transmitter]]\nsignals = [3, 4, -1, -1]\n"
      "[[transmitter]]\nsignals = [6, 7, -1, -1]\n[[transmitter]]\nsignals = [9, 10, -1, -1]\n");
  ASSERT_EQ(sc.ids_per_target, 3);
  const fakes::Scene scene = sc.build(true);
  EXPECT_EQ(bench::pose_targets(scene, shipped_like()).target_of_transmitter, (std::vector<int>{-1, -1, -1, 2}))
      << "grouped by four, only the last drone has a target of its own";
  const pipeline::NeighbourPositionsConfig base = bench::regrouped(shipped_like(), sc.ids_per_target, 12);
  EXPECT_EQ(base.estimator.ids_per_target, 3);
  EXPECT_EQ(base.max_targets, 4) << "12 codes, 3 per drone";
  const bench::PoseTargets t = bench::pose_targets(scene, base);
  EXPECT_TRUE(t.notes.empty()) << t.notes.front();
  EXPECT_EQ(t.target_of_transmitter, (std::vector<int>{0, 1, 2, 3}));
  for (int target = 0; target < 4; ++target) {
    const int type = t.config.type_of_target.at(std::size_t(target));
    ASSERT_GE(type, 1) << "target " << target << " uses the layout its transmitter draws";
    std::set<int> ids;
    for (const auto& led : t.config.types[std::size_t(type)].leds) ids.insert(led.local_id);
    EXPECT_EQ(ids, (std::set<int>{0, 1})) << "target " << target << ": local ids are signal % 3";
  }
  // 0 keeps the config's grouping.
  EXPECT_EQ(bench::regrouped(shipped_like(), 0, 12).estimator.ids_per_target, 4);
}

TEST(PoseScoring, AScenariosGroupingIsCheckedWhereItIsRead) {
  const auto r = fakes::parse_scenario("ids_per_target = 0\nframes = 10\n[[transmitter]]\nsignals = [0, 1, -1, -1]\n", "g.toml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.errors.front().find("g.toml:1"), std::string::npos) << r.errors.front();
  EXPECT_NE(r.errors.front().find("'ids_per_target' = 0 is out of range"), std::string::npos) << r.errors.front();
}

TEST(PoseScoring, ScorerMeasuresTheReportedPositionsAgainstTheTruth) {
  const fakes::Scenario sc = scenario(kTwoSteps);
  const fakes::Scene scene = sc.build(false);
  const fakes::SceneModel model(scene, pipeline::CodeBook::builtin_l12(), fisheye());
  // The same scene with the transmitter 10 % farther: frames made from the first, scored
  // against the second, must show 10 % error.
  fakes::Scene farther = scene;
  for (auto& p : farther.transmitters[0].path) p.position *= 1.1;
  const fakes::SceneModel far_model(farther, pipeline::CodeBook::builtin_l12(), fisheye());

  const bench::PoseTargets targets = bench::pose_targets(model.scene(), shipped_like());
  ASSERT_EQ(targets.target_of_transmitter[0], 0);
  bench::PoseScorer right(sc, false, model, targets, bench::scene_camera(model, forward_mount()));
  bench::PoseScorer wrong(sc, false, far_model, targets, bench::scene_camera(far_model, forward_mount()));
  std::vector<fakes::LedTruth> truth;
  const int frames = sc.total_frames(false);
  for (int seq = 0; seq < frames; ++seq) {
    model.leds(std::uint64_t(seq), truth);
    // In the first step every fourth frame has one LED only (in the second none: a one-LED
    // estimate passes the filter's gate after the jump and so keeps the stale filter from
    // restarting, docs/bench.md); some frames also have a predicted track of another LED of the
    // target (no measurement: a one-LED frame stays one).
    const bool one = seq % 4 == 3 && seq < sc.frames_per_step;
    pipeline::FrameResult r = result_from_truth(truth, scene.background.level, 4, one ? 1 : 4);
    if ((seq % 10 == 0 || seq % 8 == 7) && r.count > 0) {  // some with one LED seen
      r.tracks[r.count] = r.tracks[0];
      r.tracks[r.count].signal = std::int16_t(r.tracks[0].signal == 3 ? 1 : 3);
      r.tracks[r.count].x += 30;
      r.tracks[r.count].predicted = true;
      ++r.count;
    }
    right.add(std::uint64_t(seq), r);
    wrong.add(std::uint64_t(seq), r);
  }
  std::vector<bench::ScoreRow> rows(2), far_rows;
  for (int s = 0; s < 2; ++s) {
    rows[std::size_t(s)].scenario = sc.name;
    rows[std::size_t(s)].step = s;
  }
  far_rows = rows;
  right.fill(rows);
  wrong.fill(far_rows);
  EXPECT_EQ(rows[0].pose_frames, 30u) << "40 frames, every fourth with one LED";
  EXPECT_EQ(rows[0].single_led_frames, 10u) << "a predicted track is no LED decoded in this frame";
  EXPECT_EQ(rows[0].pose_reported, 30u);
  EXPECT_EQ(rows[1].pose_frames, 40u);
  EXPECT_EQ(rows[1].single_led_frames, 0u);
  for (const bench::ScoreRow& row : rows) {
    EXPECT_LT(row.distance_error_median_pct, 3.0) << "step " << row.step;
    EXPECT_LT(row.heading_error_median_deg, 5.0) << "step " << row.step;
    EXPECT_GT(row.heading_frames, 15u) << "step " << row.step;
    EXPECT_LE(row.distance_error_median_pct, row.distance_error_p95_pct);
  }
  EXPECT_FALSE(std::isnan(rows[0].single_led_distance_error_median_pct));
  EXPECT_TRUE(std::isnan(rows[1].single_led_distance_error_median_pct));
  // 20 m after 15 m: the filter refuses the first far estimates, then restarts.
  EXPECT_GT(rows[1].distance_error_p95_pct, 20.0) << "the stale frames after the jump count";
  for (const bench::ScoreRow& row : far_rows) {
    // |d - 1.1 d| / 1.1 d = 9.1 %, give or take the estimate's own error.
    EXPECT_GT(row.distance_error_median_pct, 6.0) << "step " << row.step;
    EXPECT_LT(row.distance_error_median_pct, 12.5) << "step " << row.step;
  }
}

TEST(PoseScoring, VariantSummaryTakesTheHighestErrorsAndTheFewestFrames) {
  auto row = [](double dist_med, double head_p95, std::uint64_t frames) {
    bench::ScoreRow r;
    r.scenario = "s";
    r.mode = "static";
    r.presence_mean = 1;
    r.distance_error_median_pct = dist_med;
    r.distance_error_p95_pct = 2 * dist_med;
    r.heading_error_median_deg = head_p95 / 2;
    r.heading_error_p95_deg = head_p95;
    r.pose_frames = frames;
    return r;
  };
  const auto s = bench::summarize_variants({{row(1.0, 4, 30)}, {row(3.0, 2, 10)}, {row(2.0, std::nan(""), 20)}}, {0, 1, 2});
  ASSERT_EQ(s.size(), 1u);
  EXPECT_DOUBLE_EQ(s[0].worst.distance_error_median_pct, 3.0);
  EXPECT_DOUBLE_EQ(s[0].median.distance_error_median_pct, 2.0);
  EXPECT_DOUBLE_EQ(s[0].worst.distance_error_p95_pct, 6.0);
  EXPECT_DOUBLE_EQ(s[0].worst.heading_error_p95_deg, 4.0) << "a variant without a heading is left out";
  EXPECT_DOUBLE_EQ(s[0].median.heading_error_p95_deg, 3.0);
  EXPECT_EQ(s[0].worst.pose_frames, 10u);
  EXPECT_EQ(s[0].median.pose_frames, 20u);
  EXPECT_TRUE(std::isnan(s[0].worst.single_led_distance_error_median_pct)) << "none in any variant: none";
}

TEST(PoseScoring, CsvKeepsItsColumnsAndAppendsThePoseOnes) {
  bench::VariantSummary v;
  v.worst.scenario = v.median.scenario = "range";
  v.worst.mode = v.median.mode = "static";
  v.worst.pose_frames = 42;
  v.worst.distance_error_median_pct = 1.25;
  v.worst.heading_error_p95_deg = 7.5;
  v.variants = 1;
  std::ostringstream o;
  bench::write_score_csv(o, {v});
  std::istringstream in(o.str());
  std::string header, worst, median;
  std::getline(in, header);
  std::getline(in, worst);
  std::getline(in, median);
  // The columns tools/bench_tables.py and earlier readers know, first and in their order.
  const std::string old =
      "scenario,mode,step,transmitter,distance_m,frames,entries,errors,error_rate,presence_mean,presence_per_signal,"
      "points_per_frame,false_ids_per_s,bearing_median_deg,bearing_p95_deg,first_id_frames,signals_decoded,"
      "signals_visible,stat,variants,worst_seed,";
  ASSERT_EQ(header.rfind(old, 0), 0u) << header;
  auto split = [](const std::string& line) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    return f;
  };
  const auto names = split(header), w = split(worst), m = split(median);
  ASSERT_EQ(names.size(), w.size());
  auto at = [&](const std::vector<std::string>& f, const std::string& name) {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return f[i];
    ADD_FAILURE() << "no column " << name;
    return std::string();
  };
  EXPECT_EQ(at(w, "stat"), "worst");
  EXPECT_EQ(at(w, "pose_frames"), "42");
  EXPECT_EQ(at(w, "distance_error_median_pct"), "1.25");
  EXPECT_EQ(at(w, "heading_error_p95_deg"), "7.50");
  EXPECT_EQ(at(w, "heading_error_median_deg"), "-") << "none: '-' as the other figures";
  for (const char* c : {"pose_reported", "distance_error_p95_pct", "heading_frames", "single_led_frames",
                        "single_led_distance_error_median_pct", "single_led_distance_error_p95_pct"})
    (void)at(w, c);
  EXPECT_EQ(at(m, "stat"), "median");
  EXPECT_EQ(at(m, "distance_error_median_pct"), "-");
}
