// uvdar-bench: runs the thesis' experiments (bench/scenarios/*.toml) on the fake camera
// through the daemon's own pipeline code, several detector modes side by side, and scores
// them against the ground truth per distance step (bench/scoring.hpp).
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench/bench_modes.hpp"
#include "bench/com_scoring.hpp"
#include "bench/reacquire_scoring.hpp"
#include "bench/plot.hpp"
#include "bench/pose_scoring.hpp"
#include "bench/regression_guard.hpp"
#include "bench/score_csv.hpp"
#include "bench/scoring.hpp"
#include "bench/shipped_config.hpp"
#include "bench/snr_scoring.hpp"
#include "bench/variant_summary.hpp"
#include "drivers/recording.hpp"
#include "fakes/frame_renderer.hpp"
#include "fakes/led_snr.hpp"
#include "fakes/scenario.hpp"
#include "fakes/variant.hpp"
#include "pipeline/frame_pool.hpp"

using namespace uvdar;
namespace fs = std::filesystem;

namespace {

constexpr const char* kUsage = R"(usage: uvdar-bench [options] [SCENARIO ...]

Runs scenarios on the fake camera through the daemon's pipeline and scores each detector
mode against the ground truth, per distance step. Every mode runs the daemon's shipped
settings (the first camera of the config file) with its own detector mode. SCENARIO is a
name from the scenario directory or a .toml path; none given = all of them.

options:
  --config FILE            the daemon config whose settings the modes run (default: the
                           source tree's config/uvdar-rx.toml, which must equal the config
                           loader's defaults; another file is run as it is)
  --scenarios DIR          where scenario names are looked up (default: the source tree's)
  --modes A,B              modes to run side by side (default: all; --list shows them)
  --short                  the short version of every scenario (what CI runs)
  --variants N             score every scenario over N seeded variants of the fake camera
                           (PSF, noise, background, LED boards, clocks, exposure; docs/bench.md)
                           and report the worst and the median over them (default 1: the
                           nominal renderer alone)
  --variants-set SET       tuning (default): seeds 0..N-1, seed 0 = the nominal renderer;
                           validation: the held-out seeds (at most 8), never to tune on
  --variant SEED,...       run exactly these variant seeds instead
  --jobs J                 scenario variants run J at a time (default: the number of cores)
  --out DIR                write DIR/<scenario>.csv and DIR/<scenario>.png
  --check FILE             compare with recorded figures: exit 1 if a recorded row is
                           missing or any figure got worse (bench/regression_guard.hpp)
  --write-expected FILE    record this run's figures for --check (keeps FILE's notes)
  --tolerance-error X      allowed rise of an error rate (default 0.05)
  --tolerance-presence X   allowed fall of a presence (default 0.05)
  --tolerance-false-ids X  allowed rise of false IDs per second (default 0.5)
  --tolerance-bearing X,Y  allowed rise of the bearing error's median, 95th percentile,
                           degrees (default 0.03,0.10)
  --tolerance-first-id X   allowed rise of the frames to the first ID (default 0.5)
  --record DIR             also write the (first) scenario as a recording with truth.csv
  --stats                  print ON/OFF pixel statistics at each LED per step (the
                           calibration against the thesis' Tables A.1-A.5)
  --trace STEP             print every frame of distance step STEP (0 = first) for the
                           first mode: each visible LED (signal, pixel, on, peak) and each
                           track (id, position, ID, detected/predicted, probe amplitude/noise)
  --list                   list scenarios and modes (with --variants: what each seed draws)
  --quiet                  no tables, no progress
)";

struct Options {
  std::string scenario_dir = UVDAR_SCENARIO_DIR;
  std::string config = UVDAR_SHIPPED_CONFIG;
  bool config_given = false;
  std::vector<std::string> scenarios;
  std::set<std::string> modes;
  bool short_run = false, quiet = false, list = false, stats = false;
  std::string out, check, write_expected, record;
  bench::GuardTolerances tol;
  int trace_step = -1;
  int variants = 1;
  std::string variants_set = "tuning";
  std::vector<std::uint64_t> variant_seeds;  // --variant
  int jobs = 0;
};

// Held-out variant seeds (docs/bench.md "Validation set"): never run while tuning a detector
// or tracker, only to check a tuned build on what it has not seen. Arbitrary large primes,
// far from the tuning seeds 0, 1, 2, ...
constexpr std::uint64_t kValidationSeeds[] = {1000003, 1000033, 1000037, 1000039,
                                              1000081, 1000099, 1000117, 1000121};
constexpr int kMaxTuningVariants = 1000000;

std::vector<std::uint64_t> variant_seeds(const Options& opt) {
  if (!opt.variant_seeds.empty()) return opt.variant_seeds;
  std::vector<std::uint64_t> seeds;
  for (int k = 0; k < opt.variants; ++k)
    seeds.push_back(opt.variants_set == "validation" ? kValidationSeeds[k] : std::uint64_t(k));
  return seeds;
}

// How the figures were made, as the expected file records it (--check insists on the same).
std::string how_run(const Options& opt) {
  std::string s = std::string("uvdar-bench") + (opt.short_run ? " --short" : "");
  if (!opt.variant_seeds.empty()) {
    s += " --variant ";
    for (std::size_t i = 0; i < opt.variant_seeds.size(); ++i) s += (i ? "," : "") + std::to_string(opt.variant_seeds[i]);
  } else if (opt.variants > 1 || opt.variants_set != "tuning") {
    s += " --variants " + std::to_string(opt.variants) + " --variants-set " + opt.variants_set;
  }
  return s;
}

std::string fmt(double v, const char* f = "%.3f") {
  if (std::isnan(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string presence_text(const bench::ScoreRow& r) {
  std::string s;
  for (const auto& [sig, p] : r.presence) s += (s.empty() ? "" : " ") + std::to_string(sig) + ":" + fmt(p, "%.2f");
  return s;
}

// `label` says what the figures are (empty: one run); `worst_seeds`, when given, the variant
// with the lowest presence of each row.
void print_table(const fakes::Scenario& sc, const std::vector<bench::ScoreRow>& rows, const std::string& label = {},
                 const std::vector<std::uint64_t>& worst_seeds = {}) {
  std::printf("\n%s: %s%s%s%s\n", sc.name.c_str(), sc.title.c_str(), sc.reference.empty() ? "" : " (",
              sc.reference.empty() ? "" : (sc.reference + ")").c_str(), label.empty() ? "" : ("; " + label).c_str());
  std::printf("%-8s %6s %3s %5s %8s %7s %8s %-26s %7s %9s %8s %15s %7s%s\n", "mode", "dist m", "tx", "SNR", "entries",
              "errors", "err rate", "presence per signal", "pts/fr", "falseID/s", "linger/s", "bearing med/p95", "1st ID",
              worst_seeds.empty() ? "" : "  worst seed");
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    std::printf("%-8s %6.1f %3d %5s %8llu %7llu %8s %-26s %7.2f %9.3f %8.3f %7s/%-7s %7s", r.mode.c_str(), r.distance_m,
                r.transmitter, fmt(r.snr_median, "%.1f").c_str(), (unsigned long long)r.entries, (unsigned long long)r.errors, fmt(r.error_rate).c_str(),
                presence_text(r).c_str(), r.points_per_frame, r.false_ids_per_s, r.lingering_ids_per_s, fmt(r.bearing_median_deg, "%.3f").c_str(),
                fmt(r.bearing_p95_deg, "%.3f").c_str(), fmt(r.first_id_frames, "%.1f").c_str());
    if (i < worst_seeds.size()) std::printf("  %llu", (unsigned long long)worst_seeds[i]);
    std::printf("\n");
  }
  std::fflush(stdout);
}

std::string pose_text(double v) { return fmt(v, "%.1f"); }

// Positions (bench/pose_scoring.hpp), for the rows of transmitters that are scored.
void print_pose_table(const fakes::Scenario& sc, const std::vector<bench::ScoreRow>& rows, const std::string& label) {
  bool any = false;
  for (const auto& r : rows) any = any || r.pose_frames + r.single_led_frames > 0;
  if (!any) return;
  std::printf("\n%s: positions%s (frames with 2+ LEDs decoded: distance error %%, heading error deg; 1 LED apart)\n",
              sc.name.c_str(), label.empty() ? "" : ("; " + label).c_str());
  std::printf("%-8s %6s %3s %7s %8s %13s %7s %13s %7s %13s\n", "mode", "dist m", "tx", "2+ LEDs", "reported",
              "dist med/p95", "heading", "head med/p95", "1 LED", "dist med/p95");
  for (const auto& r : rows) {
    if (r.pose_frames + r.single_led_frames == 0) continue;
    std::printf("%-8s %6.1f %3d %7llu %8llu %6s/%-6s %7llu %6s/%-6s %7llu %6s/%-6s\n", r.mode.c_str(), r.distance_m,
                r.transmitter, (unsigned long long)r.pose_frames, (unsigned long long)r.pose_reported,
                pose_text(r.distance_error_median_pct).c_str(), pose_text(r.distance_error_p95_pct).c_str(),
                (unsigned long long)r.heading_frames, pose_text(r.heading_error_median_deg).c_str(),
                pose_text(r.heading_error_p95_deg).c_str(), (unsigned long long)r.single_led_frames,
                pose_text(r.single_led_distance_error_median_pct).c_str(),
                pose_text(r.single_led_distance_error_p95_pct).c_str());
  }
  std::fflush(stdout);
}

// A scenario whose transmitters are set to an SNR (the sensitivity scenario) is plotted
// against it; the others against distance.
bool against_snr(const fakes::Scenario& sc) {
  for (const auto& t : sc.transmitters)
    if (t.tx.target_snr > 0) return true;
  return false;
}

void write_csv(const std::string& path, const std::vector<bench::VariantSummary>& summary) {
  std::ofstream o(path);
  bench::write_score_csv(o, summary);
}

// Messages (docs/com.md): counts pooled over the variants, the worst variant's frame error
// rate and corrupted frames beside them.
void print_com_table(const fakes::Scenario& sc, const std::vector<bench::ComSummary>& rows, const std::string& label) {
  std::printf("\n%s: messages%s\n", sc.name.c_str(), label.empty() ? "" : ("; pooled over " + label).c_str());
  std::printf("%-8s %6s %3s %-6s %6s %5s %7s %9s %7s %9s %8s %9s\n", "mode", "dist m", "tx", "frame", "ppm", "sent",
              "correct", "corrupted", "FER", "FER worst", "BER", "payload/s");
  for (const auto& s : rows) {
    const bench::ComRow& r = s.pooled;
    std::printf("%-8s %6.1f %3d %-6s %6.0f %5llu %7llu %9llu %7.3f %9.3f %8.5f %9.2f\n", r.mode.c_str(), r.distance_m,
                r.transmitter, r.framing.c_str(), r.clock_ppm, (unsigned long long)r.sent, (unsigned long long)r.correct,
                (unsigned long long)r.corrupted, r.fer(), s.worst_fer, r.implied_ber(), r.goodput_bps());
  }
  std::fflush(stdout);
}

void write_com_csv(const std::string& path, const std::vector<bench::ComSummary>& rows) {
  std::ofstream o(path);
  o << "scenario,mode,step,transmitter,distance_m,framing,clock_ppm,sent,correct,corrupted,fer,fer_worst,"
       "corrupted_worst,air_bits_per_frame,implied_ber,payload_bits_per_s,variants\n";
  for (const auto& s : rows) {
    const bench::ComRow& r = s.pooled;
    o << r.scenario << ',' << r.mode << ',' << r.step << ',' << r.transmitter << ',' << r.distance_m << ',' << r.framing
      << ',' << r.clock_ppm << ',' << r.sent << ',' << r.correct << ',' << r.corrupted << ',' << fmt(r.fer(), "%.4f") << ','
      << fmt(s.worst_fer, "%.4f") << ',' << s.worst_corrupted << ',' << fmt(r.air_bits_per_frame, "%.1f") << ','
      << fmt(r.implied_ber(), "%.6f") << ',' << fmt(r.goodput_bps(), "%.3f") << ',' << s.variants << '\n';
  }
}

// Re-acquisition (bench/reacquire_scoring.hpp): frames from reappearance to the ID, pooled over
// the variants, the worst variant beside; "never" is an event whose ID did not come back.
void print_reacq_table(const fakes::Scenario& sc, const std::vector<bench::ReacqRow>& rows, const std::string& label,
                       int target_frames) {
  std::printf("\n%s: re-acquisition, frames from reappearance to the ID (target %d)%s\n", sc.name.c_str(), target_frames,
              label.empty() ? "" : ("; pooled over " + label).c_str());
  std::printf("%-8s %4s %6s %5s %5s %8s %10s %6s %6s %6s %10s %9s %11s\n", "mode", "tx", "events", "jumps", "never",
              "censored", "unacquired", "median", "p95", "max", "worst med", "worst p95", "stale ev/fr");
  auto f = [](double v) {
    char b[16];
    if (std::isnan(v)) return std::string("-");
    if (std::isinf(v)) return std::string("never");
    std::snprintf(b, sizeof b, "%.0f", v);
    return std::string(b);
  };
  for (const auto& r : rows)
    std::printf("%-8s %4s %6llu %5llu %5llu %8llu %10llu %6s %6s %6s %10s %9s %5llu/%-5llu\n", r.mode.c_str(),
                r.transmitter < 0 ? "all" : std::to_string(r.transmitter).c_str(), (unsigned long long)r.events,
                (unsigned long long)r.jumps, (unsigned long long)r.never, (unsigned long long)r.censored,
                (unsigned long long)r.unacquired,
                f(r.median_frames).c_str(), f(r.p95_frames).c_str(), f(r.max_frames).c_str(), f(r.worst_median_frames).c_str(),
                f(r.worst_p95_frames).c_str(), (unsigned long long)r.stale_events, (unsigned long long)r.stale_frames);
  std::fflush(stdout);
}

// A buffer releaser that only counts: the bench waits for every mode's result before it
// renders the next frame, so the single buffer is free again by then.
struct CountingReleaser final : pipeline::BufferReleaser {
  std::atomic<int> released{0};
  void release(std::uint32_t) override { released.fetch_add(1, std::memory_order_relaxed); }
};

// Frames done over every scenario and variant; updated from every job, printed by whichever
// gets the lock at most every 250 ms.
class Progress {
 public:
  Progress(std::string what, std::uint64_t total, bool enabled)
      : what_(std::move(what)), total_(total), enabled_(enabled && isatty(2)), start_(std::chrono::steady_clock::now()) {}
  void advance() {
    const std::uint64_t done = done_.fetch_add(1, std::memory_order_relaxed) + 1;
    if (!enabled_) return;
    std::unique_lock lock(mutex_, std::try_to_lock);
    if (!lock.owns_lock() && done != total_) return;
    if (!lock.owns_lock()) lock.lock();
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(250) && done != total_) return;
    last_ = now;
    const double el = std::chrono::duration<double>(now - start_).count();
    const double eta = done ? el * double(total_ - done) / double(done) : 0;
    std::fprintf(stderr, "\r%-22s frames %llu/%llu (%3.0f%%)  ETA %5.1f s ", what_.c_str(), (unsigned long long)done,
                 (unsigned long long)total_, 100.0 * double(done) / double(total_), eta);
    if (done == total_) std::fprintf(stderr, "\n");
  }

 private:
  std::string what_;
  std::uint64_t total_;
  bool enabled_;
  std::atomic<std::uint64_t> done_{0};
  std::mutex mutex_;
  std::chrono::steady_clock::time_point start_, last_{};
};

std::vector<bench::ScoreRow> run_scenario(const fakes::Scenario& sc, const Options& opt, const bench::ShippedConfig& shipped,
                                         const std::vector<bench::BenchMode>& modes, bool record, std::uint64_t variant,
                                         Progress& progress, std::vector<bench::ComRow>& com_rows,
                                         std::map<std::string, std::vector<bench::ReacqEvent>>& reacq_events) {
  fakes::Scene scene = sc.build(opt.short_run);
  const auto drawn = fakes::apply_variant(scene, variant, sc.variant_options(shipped.codes.length()));
  if (opt.trace_step >= 0 || opt.stats) {  // these print as they run (one job at a time)
    std::printf("\n== %s, variant %llu:\n", sc.name.c_str(), (unsigned long long)variant);
    for (const auto& line : drawn) std::printf("   %s\n", line.c_str());
  }
  // The scenes are set up for the built-in UVDAR fisheye (their pixel sizes), so the
  // camera stays that one whatever the config's calibration.
  std::shared_ptr<const pipeline::CameraModel> model =
      pipeline::make_ocam(pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "builtin").calib);
  const pipeline::CodeBook& codes = shipped.codes;
  fakes::calibrate_target_snr(scene, codes, model);  // after the variant: its PSF, noise and sky
  auto scene_model = std::make_shared<fakes::SceneModel>(scene, codes, model);
  fakes::FrameRenderer renderer(scene_model);
  const int w = renderer.width(), h = renderer.height();
  std::vector<std::uint8_t> frame(std::size_t(w) * h);
  CountingReleaser releaser;
  bench::SnrMeter snr_meter(sc, opt.short_run, renderer);

  std::vector<std::unique_ptr<pipeline::CameraPipeline>> pipes;
  std::vector<bench::Scorer> scorers;
  for (const auto& m : modes) {
    pipeline::CameraPipelineConfig pc = m.configure(shipped.pipeline);
    if (sc.ids_per_target > 0) pc.ids_per_target = sc.ids_per_target;  // the scene's drones (fakes/scenario.hpp)
    pc.width = w;
    pc.height = h;
    pc.lossless = true;  // every frame scored, deterministically
    pipes.push_back(std::make_unique<pipeline::CameraPipeline>(pc, codes, model));
    pipes.back()->start();
    scorers.emplace_back(sc, opt.short_run, m.name, pc.tracker.max_missed);
  }
  // Positions: every mode's results through the daemon's own NeighbourPositions, with the
  // layouts this scene renders (bench/pose_scoring.hpp). The frames carry camera id 0.
  const bench::PoseTargets pose_targets = bench::pose_targets(
      scene_model->scene(), bench::regrouped(shipped.positions, sc.ids_per_target, codes.size()));
  std::vector<std::unique_ptr<bench::PoseScorer>> pose_scorers;
  for (std::size_t m = 0; m < modes.size(); ++m)
    pose_scorers.push_back(std::make_unique<bench::PoseScorer>(sc, opt.short_run, *scene_model, pose_targets,
                                                               bench::scene_camera(*scene_model, shipped.mount, 0)));
  std::vector<bench::ComScorer> com_scorers;  // messages, where a transmitter talks (docs/com.md)
  for (const auto& m : modes)
    com_scorers.emplace_back(sc, *scene_model, opt.short_run, m.name,
                             sc.ids_per_target > 0 ? sc.ids_per_target : shipped.pipeline.ids_per_target);
  std::vector<bench::ReacqScorer> reacq_scorers;  // re-acquisition after occlusions and jumps
  for (const auto& m : modes) {
    bench::ReacqParams rp;
    rp.max_missed = m.configure(shipped.pipeline).tracker.max_missed;
    rp.min_span_frames = 4 * codes.length();
    reacq_scorers.emplace_back(rp);
  }
  drivers::RecordingWriter writer;
  std::ofstream truth_csv;
  if (record) {
    if (std::string err = writer.open(opt.record); !err.empty()) std::fprintf(stderr, "uvdar-bench: %s\n", err.c_str());
    truth_csv.open(opt.record + "/truth.csv");
    truth_csv << "seq,signal,transmitter,arm,x,y,on_fraction,visible,distance_m,bearing_x,bearing_y,bearing_z,expected_peak\n";
  }

  // --stats: 3x3 pixel values at each fully-on / fully-off LED, per (step, signal); ON
  // counts only pixels >= 50 like the thesis' tables (their minimum is 50).
  std::map<std::pair<int, int>, std::pair<std::vector<int>, std::vector<int>>> stats;
  const std::uint64_t total = std::uint64_t(sc.total_frames(opt.short_run));
  std::vector<fakes::LedTruth> truth;
  for (std::uint64_t seq = 0; seq < total; ++seq) {
    progress.advance();
    if (scene_model->trigger_missed(seq) || scene_model->frame_dropped(seq)) {
      scene_model->leds(seq, truth);
      for (auto& s : scorers) s.add_missing(seq, truth);
      for (auto& s : reacq_scorers) s.add_missing(seq, truth);
      continue;
    }
    renderer.render(seq, frame.data(), truth);
    snr_meter.add(seq, truth);
    if (opt.stats)
      for (const auto& led : truth) {
        if (!led.visible() || (led.on_fraction > 0 && led.on_fraction < 1)) continue;
        auto& [on, off] = stats[{sc.step_of(seq, opt.short_run), led.signal}];
        const int cx = int(std::lround(led.pixel.x())), cy = int(std::lround(led.pixel.y()));
        for (int y = std::max(0, cy - 1); y <= std::min(h - 1, cy + 1); ++y)
          for (int x = std::max(0, cx - 1); x <= std::min(w - 1, cx + 1); ++x) {
            const int v = frame[std::size_t(y) * w + x];
            if (led.on_fraction >= 1) {
              if (v >= 50) on.push_back(v);
            } else {
              off.push_back(v);
            }
          }
      }
    if (record) {
      const double t = scene_model->trigger_time(seq);
      (void)writer.write({frame.data(), w, h, w}, seq, std::int64_t(t * 1e9), std::uint32_t(scene.timing.exposure_us));
      for (const auto& led : truth)
        truth_csv << seq << ',' << led.signal << ',' << led.transmitter << ',' << led.arm << ',' << led.pixel.x() << ','
                  << led.pixel.y() << ',' << led.on_fraction << ',' << int(led.visible()) << ',' << led.distance << ','
                  << led.bearing.x() << ',' << led.bearing.y() << ',' << led.bearing.z() << ',' << led.peak << '\n';
    }
    pipeline::FrameHandle handle;
    handle.view = {frame.data(), w, h, w};
    handle.meta.trigger_seq = seq;
    handle.meta.exposure_us = std::uint32_t(scene.timing.exposure_us);
    handle.releaser = &releaser;
    for (auto& p : pipes)
      while (!p->submit(handle)) std::this_thread::sleep_for(std::chrono::microseconds(50));
    for (std::size_t m = 0; m < pipes.size(); ++m) {
      pipeline::FrameResult* r = nullptr;
      while (!(r = pipes[m]->results().front())) std::this_thread::yield();
      scorers[m].add(seq, truth, *r);
      com_scorers[m].add(seq, truth, *r);
      reacq_scorers[m].add(seq, truth, *r);
      pose_scorers[m]->add(seq, *r);
      if (opt.trace_step >= 0 && sc.step_of(seq, opt.short_run) == opt.trace_step && m == 0) {
        std::printf("seq %llu truth:", (unsigned long long)seq);
        for (const auto& led : truth)
          if (led.visible()) std::printf(" [s%d %.1f,%.1f on%.1f pk%.0f]", led.signal, led.pixel.x(), led.pixel.y(), led.on_fraction, led.peak);
        std::printf("\n   pts %u tracks:", r->points);
        for (std::uint32_t i = 0; i < r->count; ++i)
          std::printf(" [t%u %.1f,%.1f s%d %s a%.1f/%.1f]", r->tracks[i].track_id, r->tracks[i].x, r->tracks[i].y, r->tracks[i].signal,
                      r->tracks[i].predicted ? "p" : "d", r->tracks[i].probe_amplitude, r->tracks[i].probe_noise);
        std::printf("\n");
      }
      pipes[m]->results().pop();
    }
  }
  for (auto& p : pipes) p->stop();
  for (std::size_t m = 0; m < reacq_scorers.size(); ++m) reacq_events[modes[m].name] = reacq_scorers[m].events();
  for (std::size_t m = 0; m < com_scorers.size(); ++m) {
    const auto& c = com_scorers[m];
    for (auto& row : c.rows()) com_rows.push_back(std::move(row));
    if ((c.phantom_uvdar() || c.phantom_ours()) && !opt.quiet)
      std::printf("%s, variant %llu, %s: frames accepted with no transmitter of their framing in the scene: UVDAR's %llu, ours %llu\n",
                  sc.name.c_str(), (unsigned long long)variant, modes[m].name.c_str(), (unsigned long long)c.phantom_uvdar(),
                  (unsigned long long)c.phantom_ours());
  }
  if (opt.stats) {
    auto describe = [](std::vector<int> v) {
      if (v.empty()) return std::string("      -      -      -      0");
      double m = 0, s2 = 0;
      for (int x : v) m += x;
      m /= double(v.size());
      for (int x : v) s2 += (x - m) * (x - m);
      std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
      char b[96];
      std::snprintf(b, sizeof b, "%7.1f %6.1f %6d %6zu", m, std::sqrt(s2 / double(v.size())), v[v.size() / 2], v.size());
      return std::string(b);
    };
    std::printf("\n%s: pixel statistics at the LEDs (3x3 window; ON: pixels >= 50)\n", sc.name.c_str());
    std::printf("%6s %6s | %7s %6s %6s %6s | %7s %6s %6s %6s\n", "dist m", "signal", "ON mean", "std", "median", "n",
                "OFF mean", "std", "median", "n");
    for (const auto& [key, v] : stats) {
      double d = 0;
      for (std::size_t tx = 0; tx < sc.transmitters.size(); ++tx)
        for (int sig : sc.transmitters[tx].tx.arm_signals)
          if (sig == key.second) d = sc.nominal_distance(tx, key.first);
      std::printf("%6.1f %6d | %s | %s\n", d, key.second, describe(v.first).c_str(), describe(v.second).c_str());
    }
  }
  std::vector<bench::ScoreRow> rows;
  for (std::size_t m = 0; m < scorers.size(); ++m) {
    auto r = scorers[m].rows();
    pose_scorers[m]->fill(r);
    snr_meter.fill(r);
    rows.insert(rows.end(), r.begin(), r.end());
  }
  return rows;
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "uvdar-bench: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto number = [&]() {
      const std::string v = next();
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (end != v.c_str() + v.size() || !std::isfinite(x) || x < 0) {
        std::fprintf(stderr, "uvdar-bench: %s needs a finite number >= 0 (got '%s')\n", a.c_str(), v.c_str());
        std::exit(2);
      }
      return x;
    };
    if (a == "--scenarios") opt.scenario_dir = next();
    else if (a == "--config") {
      opt.config = next();
      opt.config_given = true;
    }
    else if (a == "--modes") {
      std::stringstream ss(next());
      for (std::string m; std::getline(ss, m, ',');) opt.modes.insert(m);
    } else if (a == "--short") opt.short_run = true;
    else if (a == "--out") opt.out = next();
    else if (a == "--check") opt.check = next();
    else if (a == "--write-expected") opt.write_expected = next();
    else if (a == "--tolerance-error") opt.tol.error_rate = number();
    else if (a == "--tolerance-presence") opt.tol.presence = number();
    else if (a == "--tolerance-false-ids") opt.tol.false_ids_per_s = number();
    else if (a == "--tolerance-bearing") {
      std::stringstream ss(next());
      std::string med, p95;
      std::getline(ss, med, ',');
      std::getline(ss, p95);
      char *e1 = nullptr, *e2 = nullptr;
      opt.tol.bearing_median_deg = std::strtod(med.c_str(), &e1);
      opt.tol.bearing_p95_deg = std::strtod(p95.c_str(), &e2);
      if (med.empty() || p95.empty() || *e1 || *e2 || !std::isfinite(opt.tol.bearing_median_deg) ||
          !std::isfinite(opt.tol.bearing_p95_deg) || opt.tol.bearing_median_deg < 0 || opt.tol.bearing_p95_deg < 0) {
        std::fprintf(stderr, "uvdar-bench: --tolerance-bearing needs MEDIAN,P95 in degrees (e.g. 0.03,0.10)\n");
        return 2;
      }
    } else if (a == "--tolerance-first-id") opt.tol.first_id_frames = number();
    else if (a == "--record") opt.record = next();
    else if (a == "--quiet") opt.quiet = true;
    else if (a == "--stats") opt.stats = true;
    else if (a == "--trace") opt.trace_step = std::stoi(next());
    else if (a == "--list") opt.list = true;
    else if (a == "--variants") {
      const double n = number();
      if (n < 1 || n != std::floor(n) || n > kMaxTuningVariants) {
        std::fprintf(stderr, "uvdar-bench: --variants needs a whole number in 1..%d\n", kMaxTuningVariants);
        return 2;
      }
      opt.variants = int(n);
    } else if (a == "--variants-set") {
      opt.variants_set = next();
      if (opt.variants_set != "tuning" && opt.variants_set != "validation") {
        std::fprintf(stderr, "uvdar-bench: --variants-set is tuning or validation (got '%s')\n", opt.variants_set.c_str());
        return 2;
      }
    } else if (a == "--variant") {
      std::stringstream ss(next());
      for (std::string v; std::getline(ss, v, ',');) {
        char* end = nullptr;
        const unsigned long long x = std::strtoull(v.c_str(), &end, 10);
        if (v.empty() || *end) {
          std::fprintf(stderr, "uvdar-bench: --variant needs seeds (whole numbers, comma-separated), got '%s'\n", v.c_str());
          return 2;
        }
        opt.variant_seeds.push_back(x);
      }
    } else if (a == "--jobs") {
      const double n = number();
      if (n < 1 || n != std::floor(n) || n > 256) {
        std::fprintf(stderr, "uvdar-bench: --jobs needs a whole number in 1..256\n");
        return 2;
      }
      opt.jobs = int(n);
    }
    else if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "uvdar-bench: unknown option '%s' (see --help)\n", a.c_str());
      return 2;
    } else opt.scenarios.push_back(a);
  }
  if (opt.variants_set == "validation" && opt.variants > int(std::size(kValidationSeeds))) {
    std::fprintf(stderr, "uvdar-bench: the validation set has %zu variants (asked for %d)\n", std::size(kValidationSeeds),
                 opt.variants);
    return 2;
  }
  const std::vector<std::uint64_t> seeds = variant_seeds(opt);
  // The source tree's config must be the loader's defaults too: then a changed default shows
  // here whether it was changed in the file or in the code.
  const bench::ShippedConfig shipped = bench::load_shipped_config(opt.config, !opt.config_given);
  for (const auto& e : shipped.errors) std::fprintf(stderr, "uvdar-bench: %s\n", e.c_str());
  if (!shipped.ok()) return 2;
  std::vector<bench::BenchMode> modes;
  for (const auto& m : bench::bench_modes())
    if (opt.modes.empty() || opt.modes.count(m.name)) modes.push_back(m);
  if (modes.empty()) {
    std::fprintf(stderr, "uvdar-bench: no such mode (see --list)\n");
    return 2;
  }
  std::vector<std::string> files;
  if (opt.scenarios.empty()) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(opt.scenario_dir, ec))
      if (e.path().extension() == ".toml") files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    if (files.empty()) {
      std::fprintf(stderr, "uvdar-bench: no scenarios in %s (use --scenarios DIR)\n", opt.scenario_dir.c_str());
      return 2;
    }
  }
  for (const auto& s : opt.scenarios)
    files.push_back(s.find('/') != std::string::npos || s.ends_with(".toml") ? s : opt.scenario_dir + "/" + s + ".toml");
  std::vector<fakes::Scenario> scenarios;
  for (const auto& f : files) {
    fakes::ScenarioResult r = fakes::load_scenario(f);
    for (const auto& w : r.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
    for (const auto& e : r.errors) std::fprintf(stderr, "error: %s\n", e.c_str());
    if (!r.ok()) return 2;
    scenarios.push_back(r.scenario);
  }
  if (opt.list) {
    std::printf("scenarios (%s):\n", opt.scenario_dir.c_str());
    for (const auto& s : scenarios)
      std::printf("  %-22s %s; %d frames (short %d)\n", s.name.c_str(), s.title.c_str(), s.total_frames(false),
                  s.total_frames(true));
    std::printf("modes:\n");
    for (const auto& m : bench::bench_modes()) std::printf("  %-8s %s\n", m.name.c_str(), m.summary.c_str());
    std::printf("settings every mode runs, but for its detector mode (%s):\n", shipped.source.c_str());
    for (const auto& line : bench::describe_settings(shipped.pipeline)) std::printf("  %s\n", line.c_str());
    if (seeds.size() > 1 || seeds.front() != 0) {
      std::printf("variants (%s), as drawn for %s:\n", how_run(opt).c_str(), scenarios.front().name.c_str());
      for (const std::uint64_t seed : seeds) {
        fakes::Scene scene = scenarios.front().build(opt.short_run);
        std::printf("  seed %llu\n", (unsigned long long)seed);
        for (const auto& line : fakes::apply_variant(scene, seed, scenarios.front().variant_options(shipped.codes.length())))
          std::printf("    %s\n", line.c_str());
      }
    }
    return 0;
  }
  if (!opt.check.empty()) {  // before the run: a run made another way is not worth making
    const bench::ExpectedFile expected = bench::read_expected(opt.check);
    if (expected.ok() && !expected.recorded_by.empty() && expected.recorded_by != how_run(opt)) {
      std::fprintf(stderr,
                   "uvdar-bench: %s was recorded by '%s', this run is '%s': run it the same way, or re-record with "
                   "--write-expected\n",
                   opt.check.c_str(), expected.recorded_by.c_str(), how_run(opt).c_str());
      return 2;
    }
  }
  if (!opt.out.empty()) fs::create_directories(opt.out);
  if (!opt.quiet)  // which transmitters' positions are not scored, and why (variants keep the signals)
    for (const auto& sc : scenarios)
      for (const auto& note :
           bench::pose_targets(sc.build(opt.short_run), bench::regrouped(shipped.positions, sc.ids_per_target, shipped.codes.size())).notes)
        std::printf("%s: %s\n", sc.name.c_str(), note.c_str());
  // Every (scenario, variant) is a job of its own; --stats and --trace print as they run, so
  // they run one job at a time.
  struct Job {
    std::size_t scenario, variant;
  };
  std::vector<Job> jobs;
  std::uint64_t total_frames = 0;
  for (std::size_t i = 0; i < scenarios.size(); ++i)
    for (std::size_t k = 0; k < seeds.size(); ++k) {
      jobs.push_back({i, k});
      total_frames += std::uint64_t(scenarios[i].total_frames(opt.short_run));
    }
  const int parallel = opt.stats || opt.trace_step >= 0
                           ? 1
                           : std::min<int>(int(jobs.size()), opt.jobs > 0 ? opt.jobs : int(std::max(1u, std::thread::hardware_concurrency())));
  char what[96];
  std::snprintf(what, sizeof what, "%zu scenario%s x %zu variant%s%s", scenarios.size(), scenarios.size() == 1 ? "" : "s",
                seeds.size(), seeds.size() == 1 ? "" : "s", opt.short_run ? " (short)" : "");
  Progress progress(what, total_frames, !opt.quiet);
  std::vector<std::vector<std::vector<bench::ScoreRow>>> results(scenarios.size(),
                                                                std::vector<std::vector<bench::ScoreRow>>(seeds.size()));
  std::vector<std::vector<std::vector<bench::ComRow>>> com_results(scenarios.size(),
                                                                  std::vector<std::vector<bench::ComRow>>(seeds.size()));
  std::vector<std::vector<std::map<std::string, std::vector<bench::ReacqEvent>>>> reacq_results(
      scenarios.size(), std::vector<std::map<std::string, std::vector<bench::ReacqEvent>>>(seeds.size()));
  std::atomic<std::size_t> next_job{0};
  auto worker = [&] {
    for (std::size_t j; (j = next_job.fetch_add(1)) < jobs.size();) {
      const Job& job = jobs[j];
      results[job.scenario][job.variant] =
          run_scenario(scenarios[job.scenario], opt, shipped, modes, job.scenario == 0 && job.variant == 0 && !opt.record.empty(),
                       seeds[job.variant], progress, com_results[job.scenario][job.variant],
                       reacq_results[job.scenario][job.variant]);
    }
  };
  const auto started = std::chrono::steady_clock::now();
  std::vector<std::thread> threads;
  for (int t = 1; t < parallel; ++t) threads.emplace_back(worker);
  worker();
  for (auto& t : threads) t.join();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  std::vector<bench::ScoreRow> all;  // the worst over the variants: what the guard compares
  const std::string label = seeds.size() == 1 ? (seeds.front() == 0 ? std::string() : "variant " + std::to_string(seeds.front()))
                                              : std::to_string(seeds.size()) + " variants (" + opt.variants_set + ")";
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    const auto summary = bench::summarize_variants(results[i], seeds);
    std::vector<bench::ScoreRow> worst, median;
    std::vector<std::uint64_t> worst_seeds;
    for (const auto& s : summary) {
      worst.push_back(s.worst);
      median.push_back(s.median);
      worst_seeds.push_back(s.worst_seed);
    }
    if (!opt.quiet) {
      if (seeds.size() == 1) {
        print_table(scenarios[i], worst, label);
        print_pose_table(scenarios[i], worst, label);
      } else {
        print_table(scenarios[i], worst, "worst over " + label, worst_seeds);
        print_table(scenarios[i], median, "median over " + label);
        print_pose_table(scenarios[i], worst, "worst over " + label);
        print_pose_table(scenarios[i], median, "median over " + label);
      }
    }
    if (!opt.out.empty()) {
      write_csv(opt.out + "/" + scenarios[i].name + ".csv", summary);
      if (std::string err = write_plot(opt.out + "/" + scenarios[i].name + ".png",
                                       scenarios[i].name + ": " + scenarios[i].title +
                                           (seeds.size() > 1 ? " (worst over " + label + ")" : std::string()),
                                       worst, against_snr(scenarios[i]));
          !err.empty())
        std::fprintf(stderr, "uvdar-bench: %s\n", err.c_str());
    }
    all.insert(all.end(), worst.begin(), worst.end());
    const auto com = bench::summarize_com(com_results[i]);
    if (!com.empty() && !opt.quiet) print_com_table(scenarios[i], com, label);
    if (!com.empty() && !opt.out.empty()) write_com_csv(opt.out + "/" + scenarios[i].name + "-com.csv", com);
    if (bench::has_reacquisition(scenarios[i].build(opt.short_run))) {
      const auto reacq = bench::summarize_reacq(scenarios[i].name, reacq_results[i], seeds);
      if (!opt.quiet) print_reacq_table(scenarios[i], reacq, label, shipped.codes.length() + 4);
      if (!opt.out.empty()) {
        std::ofstream o(opt.out + "/" + scenarios[i].name + "-reacq.csv");
        bench::write_reacq_csv(o, reacq);
      }
    }
  }
  if (!opt.quiet)
    std::fprintf(stderr, "uvdar-bench: %zu scenario runs in %.1f s, %d at a time\n", jobs.size(), seconds, parallel);
  if (!opt.write_expected.empty()) {
    std::vector<bench::ExpectedRow> previous;
    if (std::ifstream old(opt.write_expected); old) previous = bench::parse_expected(old, opt.write_expected).rows;
    std::ofstream o(opt.write_expected);
    bench::write_expected(o, all, previous, how_run(opt));
    if (!o.flush()) {
      std::fprintf(stderr, "uvdar-bench: cannot write %s\n", opt.write_expected.c_str());
      return 1;
    }
    std::fprintf(stderr, "uvdar-bench: wrote %s (%zu rows)\n", opt.write_expected.c_str(), all.size());
  }
  if (!opt.check.empty()) {
    const bench::ExpectedFile expected = bench::read_expected(opt.check);
    for (const auto& e : expected.errors) std::fprintf(stderr, "uvdar-bench: %s\n", e.c_str());
    if (!expected.ok()) return 2;
    const bench::GuardResult g = bench::check_against_expected(all, expected.rows, opt.tol);
    for (const auto& f : g.failures) std::printf("WORSE %s\n", f.c_str());
    std::printf("bench regression: %zu rows recorded, %d compared, %zu failures\n", expected.rows.size(), g.compared,
                g.failures.size());
    return g.ok() ? 0 : 1;
  }
  return 0;
}
