#pragma once
// The bench's per-scenario CSV (uvdar-bench --out DIR: DIR/<scenario>.csv), read by
// tools/bench_tables.py: one line per row and statistic ("worst", "median" over the
// variants). Columns are only ever appended, so that readers by position keep working.
#include <iosfwd>
#include <vector>

#include "bench/variant_summary.hpp"

namespace uvdar::bench {

void write_score_csv(std::ostream& out, const std::vector<VariantSummary>& summary);

}  // namespace uvdar::bench
