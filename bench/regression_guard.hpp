#pragma once
// The bench's regression guard: compares a run's score rows with recorded ones
// (bench/expected_short.csv) and lists every way the run is worse. Used by
// `uvdar-bench --check` (the CTest Bench.ShortScenariosNoWorseThanRecorded) and tested on
// its own in tests/bench_guard_test.cpp.
//
// A run fails the guard when, for any recorded row (scenario, mode, step, transmitter):
// - the run has no such row (fewer modes or scenarios than recorded), or has a row that is
//   not recorded (a new scenario or mode must be recorded to be guarded);
// - nothing was decoded (no error rate) where the recorded run decoded something, or the
//   error rate rose by more than the tolerance (a recorded "-" counts as 0 then: wrong IDs
//   where there were none);
// - the mean presence fell by more than the tolerance;
// - false IDs per second, the bearing error (median or 95th percentile) or the frames to the
//   first right ID rose by more than their tolerances, or are missing (no right ID) where
//   the recorded run had them;
// - the recorded presence is at most the presence tolerance (so the row cannot fail on
//   presence) and its note does not say why the row is kept.
#include <iosfwd>
#include <string>
#include <vector>

#include "bench/scoring.hpp"

namespace uvdar::bench {

// The run is deterministic (seeded scenes, lossless pipeline: the same figures on every
// run, loaded machine or not), so the tolerances are not there for run-to-run noise; they
// say how much worse a figure may get before it is called a regression.
struct GuardTolerances {
  // Shares: 0.05 of a short step's 120 frames is 6 frames of a signal lost or misread.
  double error_rate = 0.05;
  double presence = 0.05;
  // A short step is 2 s: 0.5 per second is one false ID more (a single marginal frame)
  // that passes; two more fail. The glint regression this guards against was 2.9-5.8/s.
  double false_ids_per_s = 0.5;
  // Degrees. The built-in fisheye resolves about 0.22 deg per pixel, so the median may
  // move 0.14 px and the 95th percentile (the worst of a few entries on a sparse row)
  // 0.45 px; a 0.8 px position bias (0.18 deg) fails both.
  double bearing_median_deg = 0.03;
  double bearing_p95_deg = 0.10;
  // Frames (mean over the row's decoded signals). One more confirmation before an ID is
  // reported costs every signal a frame (+1.0) and fails; one of two or three signals a
  // frame later (+0.33 to +0.5) passes.
  double first_id_frames = 0.5;
};

struct ExpectedRow {
  std::string scenario, mode;
  int step = 0, transmitter = 0;
  double distance_m = 0;
  // NaN where the recorded row had none ("-": nothing decoded, no right ID).
  double error_rate = 0, presence_mean = 0, false_ids_per_s = 0;
  double bearing_median_deg = 0, bearing_p95_deg = 0, first_id_frames = 0;
  std::string note;  // why the row is kept when it cannot fail on presence
  int line = 0;      // in the file, for messages
};

struct ExpectedFile {
  std::vector<ExpectedRow> rows;
  // How the figures were made ("uvdar-bench --short --variants 4 --variants-set tuning"),
  // from the file's first comment; empty when it does not say.
  std::string recorded_by;
  std::vector<std::string> errors;  // "file:line: ..."; non-empty = unusable
  [[nodiscard]] bool ok() const { return errors.empty(); }
};

// The CSV column header the guard reads and writes (note last: it may hold commas).
extern const char* const kExpectedHeader;

ExpectedFile parse_expected(std::istream& in, const std::string& source);
ExpectedFile read_expected(const std::string& path);

// Writes `rows` as recorded figures; each row keeps the note of the same row in `previous`.
void write_expected(std::ostream& out, const std::vector<ScoreRow>& rows, const std::vector<ExpectedRow>& previous,
                    const std::string& how_recorded);

struct GuardResult {
  int compared = 0;                   // recorded rows found in the run
  std::vector<std::string> failures;  // one line each, saying what got worse and by how much
  [[nodiscard]] bool ok() const { return failures.empty(); }
};

GuardResult check_against_expected(const std::vector<ScoreRow>& run, const std::vector<ExpectedRow>& expected,
                                   const GuardTolerances& tol = {});

}  // namespace uvdar::bench
