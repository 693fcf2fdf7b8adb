#pragma once
// Re-acquisition (issue 9): how soon a signal has its ID back after it reappears, and whether
// its old place keeps the ID. Events come from the ground truth alone, per signal:
//
// - a reappearance: the LED is visible again after at least one trigger period out of view
//   (occluded, out of the image, facing away), having been visible before (the first
//   appearance of a run is the main table's "first ID", bench/scoring.hpp);
// - a jump: the LED is visible in two trigger periods in a row but its true position moved
//   by more than `jump_px` (a stepped or shifted transmitter).
//
// Per event: frames from the reappearance (or the jump) to the first frame with that signal's
// ID reported within `match_radius_px` of its true position. An event whose LED goes out of
// view again, or whose run ends, before an ID is "never" when it was in view at least
// `min_span_frames`, else "censored" (too short to judge) and left out. Events of a signal
// that never had its ID before it vanished ("unacquired": e.g. a bit edge inside every
// exposure) are not re-acquisitions: counted apart, left out of the percentiles.
//
// Stale IDs: a report carrying the signal's ID within `stale_radius_px` of its old place (its
// last true position before it vanished or jumped) and farther than that from its current
// true position, more than `max_missed` frames after it vanished (the tracker's limit: by then
// the old track must be gone). Counted per event until the signal's next event.
#include <cstdint>
#include <limits>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "fakes/scene.hpp"
#include "pipeline/camera_pipeline.hpp"

namespace uvdar::bench {

struct ReacqEvent {
  int transmitter = -1, signal = -1;
  bool jump = false;                // jumped in view (else: reappeared)
  std::uint64_t vanished_seq = 0;   // first trigger period it was out of view (jump: the jump)
  std::uint64_t reappeared_seq = 0;
  std::int64_t frames_to_id = -1;   // -1: no ID (see never / censored)
  bool never = false, censored = false;
  bool had_id_before = false;       // the signal had its ID at its place before this event
  std::uint64_t stale_frames = 0;   // frames with its ID left at the old place past max_missed
};

struct ReacqParams {
  int max_missed = 10;              // the tracker's (TrackerParams::max_missed)
  int min_span_frames = 48;         // 4 L for L = 12
  double match_radius_px = 4.0;     // as bench/scoring.hpp
  double jump_px = 20.0;
  double stale_radius_px = 10.0;
};

class ReacqScorer {
 public:
  explicit ReacqScorer(ReacqParams params) : p_(params) {}
  void add(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth, const pipeline::FrameResult& result);
  // A trigger period with no frame: the truth moves on, no reports.
  void add_missing(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth);
  // Every event, those still open closed as at the end of the run.
  [[nodiscard]] std::vector<ReacqEvent> events() const;

 private:
  struct Signal {
    bool seen = false;              // visible at some point
    bool visible_prev = false;      // in the previous trigger period
    std::uint64_t last_visible_seq = 0;
    Eigen::Vector2d last_pixel{0, 0}, old_pixel{0, 0};
    int transmitter = -1;
    int current = -1;               // index in events_ of its newest event, -1: none
    bool open = false;              // that event still waits for its ID
    bool had_id = false;            // its ID was ever reported at its place
    Eigen::Vector2d pixel{0, 0};    // true position now (when visible)
    bool visible = false;
  };
  void step(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth, const pipeline::FrameResult* result);
  void close(Signal& s, std::uint64_t last_seq_in_view);

  ReacqParams p_;
  std::map<int, Signal> signals_;
  std::vector<ReacqEvent> events_;
  std::uint64_t last_seq_ = 0;
};

// One row of the re-acquisition table: a mode's events of one transmitter (-1: all of them),
// pooled over the variants; "never" counts as infinitely late in the percentiles.
struct ReacqRow {
  std::string scenario, mode;
  int transmitter = -1;
  std::uint64_t events = 0, never = 0, censored = 0, jumps = 0;
  std::uint64_t unacquired = 0;     // events of signals never decoded before (not in the percentiles)
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  static constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
  double median_frames = kNone, p95_frames = kNone, max_frames = kNone;  // pooled over variants
  double worst_median_frames = kNone, worst_p95_frames = kNone;          // the worst variant's
  std::uint64_t worst_seed = 0;     // the variant with the highest p95 (first of equals)
  std::uint64_t stale_events = 0, stale_frames = 0;
  int variants = 0;
};

// per_variant[k]: the events of variant seeds[k] for each mode (mode name -> events).
std::vector<ReacqRow> summarize_reacq(const std::string& scenario,
                                      const std::vector<std::map<std::string, std::vector<ReacqEvent>>>& per_variant,
                                      const std::vector<std::uint64_t>& seeds);
void write_reacq_csv(std::ostream& o, const std::vector<ReacqRow>& rows);
// Whether a scene is one the table is for: occlusions or jumps, a yawing receiver, ranging.
bool has_reacquisition(const fakes::Scene& scene);

}  // namespace uvdar::bench
