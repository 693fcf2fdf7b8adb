#include "bench/score_csv.hpp"

#include <cmath>
#include <cstdio>
#include <ostream>
#include <string>

namespace uvdar::bench {

namespace {
std::string fmt(double v, const char* f) {
  if (std::isnan(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
}  // namespace

// The columns earlier readers know come first and in their order; a new one goes before the
// SNR ones, which stay last (tests/pose_scoring_test.cpp, tests/scoring_test.cpp).
void write_score_csv(std::ostream& o, const std::vector<VariantSummary>& summary) {
  o << "scenario,mode,step,transmitter,distance_m,frames,entries,errors,error_rate,presence_mean,presence_per_signal,"
       "points_per_frame,false_ids_per_s,bearing_median_deg,bearing_p95_deg,first_id_frames,signals_decoded,"
       "signals_visible,stat,variants,worst_seed,pose_frames,pose_reported,distance_error_median_pct,"
       "distance_error_p95_pct,heading_frames,heading_error_median_deg,heading_error_p95_deg,single_led_frames,"
       "single_led_distance_error_median_pct,single_led_distance_error_p95_pct,lingering_ids_per_s,snr_median,snr_min,snr_max\n";
  std::vector<std::pair<const ScoreRow*, const VariantSummary*>> rows;
  for (const auto& s : summary) rows.emplace_back(&s.worst, &s);
  for (const auto& s : summary) rows.emplace_back(&s.median, &s);
  for (const auto& [rp, sp] : rows) {
    const ScoreRow& r = *rp;
    std::string per;
    for (const auto& [sig, p] : r.presence) per += (per.empty() ? "" : ";") + std::to_string(sig) + ":" + fmt(p, "%.4f");
    o << r.scenario << ',' << r.mode << ',' << r.step << ',' << r.transmitter << ',' << r.distance_m << ',' << r.frames
      << ',' << r.entries << ',' << r.errors << ',' << fmt(r.error_rate, "%.4f") << ',' << fmt(r.presence_mean, "%.4f")
      << ',' << per << ',' << fmt(r.points_per_frame, "%.3f") << ',' << fmt(r.false_ids_per_s, "%.4f") << ','
      << fmt(r.bearing_median_deg, "%.4f") << ',' << fmt(r.bearing_p95_deg, "%.4f") << ','
      << fmt(r.first_id_frames, "%.1f") << ',' << r.signals_decoded << ',' << r.signals_visible << ','
      << (rp == &sp->worst ? "worst" : "median") << ',' << sp->variants << ',' << sp->worst_seed << ','
      << r.pose_frames << ',' << r.pose_reported << ',' << fmt(r.distance_error_median_pct, "%.2f") << ','
      << fmt(r.distance_error_p95_pct, "%.2f") << ',' << r.heading_frames << ',' << fmt(r.heading_error_median_deg, "%.2f")
      << ',' << fmt(r.heading_error_p95_deg, "%.2f") << ',' << r.single_led_frames << ','
      << fmt(r.single_led_distance_error_median_pct, "%.2f") << ',' << fmt(r.single_led_distance_error_p95_pct, "%.2f")
      << ',' << fmt(r.lingering_ids_per_s, "%.4f") << ',' << fmt(r.snr_median, "%.2f") << ',' << fmt(r.snr_min, "%.2f") << ',' << fmt(r.snr_max, "%.2f") << '\n';
  }
}


}  // namespace uvdar::bench
