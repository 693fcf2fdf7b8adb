#pragma once
// Sums up a scenario's score rows over its variants (uvdar-bench --variants N): for every row
// (mode, step, transmitter) the worst and the median of each figure over the variants that
// have the row. The regression guard and the targets apply to the worst.
#include <cstdint>
#include <vector>

#include "bench/scoring.hpp"

namespace uvdar::bench {

struct VariantSummary {
  // Worst: lowest presence (per signal and mean), highest error rate, false IDs, points per
  // frame, bearing error and frames to the first ID; entries and errors of the variant with
  // the highest error rate. Median: each figure's median. NaN figures ("none") are left out;
  // a figure is NaN only when it is in every variant. Positions: the highest distance and
  // heading errors (median and 95th percentile each) and the fewest frames.
  // The LEDs' SNR (snr_median, snr_min, snr_max) is the same in both: over every LED of the
  // row in every variant.
  ScoreRow worst, median;
  std::uint64_t worst_seed = 0;  // the variant with the lowest mean presence (first of equals)
  int variants = 0;              // how many variants have this row
};

// runs[k] are the rows of variant seeds[k], all of one scenario. Rows come out in the order
// of their first appearance.
std::vector<VariantSummary> summarize_variants(const std::vector<std::vector<ScoreRow>>& runs,
                                               const std::vector<std::uint64_t>& seeds);

}  // namespace uvdar::bench
