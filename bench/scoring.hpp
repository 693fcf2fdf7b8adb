#pragma once
// Scores a mode's frame results against the scene's ground truth, the way the seed thesis
// scores its flights (Tables 5.1, 5.2, B.1-B.10), per distance step and transmitter:
//
// - entries: (frame, track) pairs that carry an ID; errors: entries whose ID is not the
//   LED at that place (wrong ID, or no LED within the match radius at all); error rate.
// - presence per signal: share of trigger periods (missing frames included) in which a
//   visible LED is reported with its right ID at its place.
// - detected points per frame, false IDs per second (IDs with no LED there), bearing error
//   of right IDs (median, 95th percentile), frames from a LED's appearance to its first
//   right ID.
// - lingering IDs per second: IDs with no LED there from a track that had that ID right at its
//   LED at most `linger_frames` frames before (the tracker's max_missed). A LED that moves
//   away in one frame (a scenario's step, an occlusion's jump) leaves its track coasting at
//   the old place, and while its code is dark there nothing in the image tells a LED that
//   left from one in an OFF bit. Issue #9 allows exactly that ("its old place holds no ID
//   past max_missed"); an ID held there longer is a false ID. Both are errors.
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "fakes/scenario.hpp"
#include "pipeline/camera_pipeline.hpp"

namespace uvdar::bench {

struct ScoreRow {
  std::string scenario, mode;
  int step = 0, transmitter = 0;
  double distance_m = 0;
  std::uint64_t frames = 0, entries = 0, errors = 0;
  double error_rate = 0;                   // NaN when there were no entries
  std::map<int, double> presence;          // per visible signal
  double presence_mean = 0;
  double points_per_frame = 0;             // of the step
  double false_ids_per_s = 0;              // of the step
  double lingering_ids_per_s = 0;          // of the step (see above); not in false_ids_per_s
  double bearing_median_deg = 0, bearing_p95_deg = 0;  // NaN without right IDs
  double first_id_frames = 0;              // mean over decoded signals; NaN if none
  int signals_decoded = 0, signals_visible = 0;
  // Positions (bench/pose_scoring.hpp), NaN where the transmitter is not scored or no frame
  // had a position: over the frames with two or more of its LEDs decoded (pose_frames; in
  // pose_reported of them a position was reported), the relative distance error in % and,
  // where the heading was known (heading_frames), the heading error; frames with one LED
  // decoded (single_led_frames) apart.
  static constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
  std::uint64_t pose_frames = 0, pose_reported = 0, heading_frames = 0, single_led_frames = 0;
  double distance_error_median_pct = kNone, distance_error_p95_pct = kNone;
  double heading_error_median_deg = kNone, heading_error_p95_deg = kNone;
  double single_led_distance_error_median_pct = kNone, single_led_distance_error_p95_pct = kNone;
  // Integrated matched-filter SNR of each visible signal's LED when fully lit (its median over
  // the step; bench/snr_scoring.hpp, fakes/led_snr.hpp), and the median, lowest and highest
  // over the row's LEDs (over variants: over every LED of every variant).
  std::map<int, double> snr;
  double snr_median = kNone, snr_min = kNone, snr_max = kNone;
};

class Scorer {
 public:
  // linger_frames: the tracker's max_missed (0: every ID with no LED there is a false ID).
  Scorer(const fakes::Scenario& scenario, bool short_run, std::string mode, int linger_frames = 0,
         double match_radius_px = 4.0);
  void add(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth, const pipeline::FrameResult& result);
  // A trigger period with no frame (missed trigger, dropped frame): visible LEDs are absent.
  void add_missing(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth);
  [[nodiscard]] std::vector<ScoreRow> rows() const;

 private:
  struct SignalStats {
    std::uint64_t visible = 0, present = 0;
    std::int64_t first_visible = -1, first_id = -1;
  };
  struct Bucket {
    std::uint64_t frames = 0, entries = 0, errors = 0;
    std::map<int, SignalStats> signals;
    std::vector<float> bearing_error_deg;
  };
  struct Step {
    std::uint64_t frames = 0, points = 0, false_ids = 0, lingering_ids = 0;
  };
  struct RightId {  // a track's last frame with its ID right at its LED
    std::uint64_t seq = 0;
    int signal = -1;
  };
  Bucket& bucket(int step, int tx);
  void count_visibility(int step, std::uint64_t seq, const std::vector<fakes::LedTruth>& truth,
                        const pipeline::FrameResult* result);

  const fakes::Scenario& scenario_;
  bool short_run_;
  std::string mode_;
  int linger_frames_;
  double radius2_;
  std::map<std::uint32_t, RightId> last_right_;  // by track id
  std::map<std::pair<int, int>, Bucket> buckets_;
  std::map<int, Step> steps_;
};

}  // namespace uvdar::bench
