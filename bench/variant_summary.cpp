#include "bench/variant_summary.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>

namespace uvdar::bench {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<double> present(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  return v;
}
double worst_high(const std::vector<double>& v) {
  const auto p = present(v);
  return p.empty() ? kNaN : *std::max_element(p.begin(), p.end());
}
double worst_low(const std::vector<double>& v) {
  const auto p = present(v);
  return p.empty() ? kNaN : *std::min_element(p.begin(), p.end());
}
double median(const std::vector<double>& v) {
  auto p = present(v);
  if (p.empty()) return kNaN;
  std::sort(p.begin(), p.end());
  const std::size_t n = p.size();
  return n % 2 ? p[n / 2] : 0.5 * (p[n / 2 - 1] + p[n / 2]);
}

}  // namespace

std::vector<VariantSummary> summarize_variants(const std::vector<std::vector<ScoreRow>>& runs,
                                               const std::vector<std::uint64_t>& seeds) {
  using Key = std::tuple<std::string, int, int>;
  std::vector<Key> order;
  std::map<Key, std::vector<std::pair<const ScoreRow*, std::uint64_t>>> by_key;
  for (std::size_t k = 0; k < runs.size(); ++k)
    for (const ScoreRow& r : runs[k]) {
      const Key key{r.mode, r.step, r.transmitter};
      auto& list = by_key[key];
      if (list.empty()) order.push_back(key);
      list.emplace_back(&r, k < seeds.size() ? seeds[k] : k);
    }
  std::vector<VariantSummary> out;
  for (const Key& key : order) {
    const auto& list = by_key[key];
    VariantSummary s;
    s.variants = int(list.size());
    auto figure = [&](auto get) {
      std::vector<double> v;
      for (const auto& [r, seed] : list) v.push_back(double(get(*r)));
      return v;
    };
    const auto presence = figure([](const ScoreRow& r) { return r.presence_mean; });
    const auto error_rate = figure([](const ScoreRow& r) { return r.error_rate; });
    const auto points = figure([](const ScoreRow& r) { return r.points_per_frame; });
    const auto false_ids = figure([](const ScoreRow& r) { return r.false_ids_per_s; });
    const auto lingering_ids = figure([](const ScoreRow& r) { return r.lingering_ids_per_s; });
    const auto b_med = figure([](const ScoreRow& r) { return r.bearing_median_deg; });
    const auto b_p95 = figure([](const ScoreRow& r) { return r.bearing_p95_deg; });
    const auto first = figure([](const ScoreRow& r) { return r.first_id_frames; });
    const auto frames = figure([](const ScoreRow& r) { return r.frames; });
    const auto entries = figure([](const ScoreRow& r) { return r.entries; });
    const auto errors = figure([](const ScoreRow& r) { return r.errors; });
    const auto decoded = figure([](const ScoreRow& r) { return r.signals_decoded; });
    const auto visible = figure([](const ScoreRow& r) { return r.signals_visible; });

    ScoreRow& w = s.worst;
    ScoreRow& m = s.median;
    w = m = *list.front().first;  // scenario, mode, step, transmitter, distance
    // The variant with the lowest presence (NaN counts as 0: nothing visible decoded).
    std::size_t wi = 0;
    for (std::size_t i = 0; i < list.size(); ++i) {
      const double p = std::isnan(presence[i]) ? 0 : presence[i], q = std::isnan(presence[wi]) ? 0 : presence[wi];
      if (p < q) wi = i;
    }
    s.worst_seed = list[wi].second;
    w.presence_mean = worst_low(presence);
    m.presence_mean = median(presence);
    w.error_rate = worst_high(error_rate);
    m.error_rate = median(error_rate);
    w.points_per_frame = worst_high(points);
    m.points_per_frame = median(points);
    w.false_ids_per_s = worst_high(false_ids);
    m.false_ids_per_s = median(false_ids);
    w.lingering_ids_per_s = worst_high(lingering_ids);
    m.lingering_ids_per_s = median(lingering_ids);
    w.bearing_median_deg = worst_high(b_med);
    m.bearing_median_deg = median(b_med);
    w.bearing_p95_deg = worst_high(b_p95);
    m.bearing_p95_deg = median(b_p95);
    w.first_id_frames = worst_high(first);
    m.first_id_frames = median(first);
    w.frames = m.frames = std::uint64_t(median(frames));
    std::size_t ei = 0;  // entries and errors of the variant with the highest error rate
    for (std::size_t i = 0; i < list.size(); ++i)
      if (!std::isnan(error_rate[i]) && (std::isnan(error_rate[ei]) || error_rate[i] > error_rate[ei])) ei = i;
    w.entries = std::uint64_t(entries[ei]);
    w.errors = std::uint64_t(errors[ei]);
    m.entries = std::uint64_t(std::llround(median(entries)));
    m.errors = std::uint64_t(std::llround(median(errors)));
    w.signals_decoded = int(worst_low(decoded));
    m.signals_decoded = int(std::lround(median(decoded)));
    w.signals_visible = int(worst_high(visible));
    m.signals_visible = int(std::lround(median(visible)));
    // Positions: the highest errors and the fewest frames.
    const auto pose_frames = figure([](const ScoreRow& r) { return r.pose_frames; });
    const auto pose_reported = figure([](const ScoreRow& r) { return r.pose_reported; });
    const auto heading_frames = figure([](const ScoreRow& r) { return r.heading_frames; });
    const auto single_frames = figure([](const ScoreRow& r) { return r.single_led_frames; });
    w.pose_frames = std::uint64_t(worst_low(pose_frames));
    m.pose_frames = std::uint64_t(std::llround(median(pose_frames)));
    w.pose_reported = std::uint64_t(worst_low(pose_reported));
    m.pose_reported = std::uint64_t(std::llround(median(pose_reported)));
    w.heading_frames = std::uint64_t(worst_low(heading_frames));
    m.heading_frames = std::uint64_t(std::llround(median(heading_frames)));
    w.single_led_frames = std::uint64_t(worst_low(single_frames));
    m.single_led_frames = std::uint64_t(std::llround(median(single_frames)));
    for (auto field : {&ScoreRow::distance_error_median_pct, &ScoreRow::distance_error_p95_pct,
                       &ScoreRow::heading_error_median_deg, &ScoreRow::heading_error_p95_deg,
                       &ScoreRow::single_led_distance_error_median_pct, &ScoreRow::single_led_distance_error_p95_pct}) {
      const auto v = figure([field](const ScoreRow& r) { return r.*field; });
      w.*field = worst_high(v);
      m.*field = median(v);
    }
    // Per signal: the worst and the median of each signal's presence.
    std::map<int, std::vector<double>> per_signal;
    for (const auto& [r, seed] : list)
      for (const auto& [sig, p] : r->presence) per_signal[sig].push_back(p);
    w.presence.clear();
    m.presence.clear();
    for (const auto& [sig, v] : per_signal) {
      w.presence[sig] = worst_low(v);
      m.presence[sig] = median(v);
    }
    // The LEDs' integrated SNR (bench/snr_scoring.hpp) is the input, not a score: both rows
    // carry its median and range over every LED of every variant.
    std::vector<double> snr;
    for (const auto& [r, seed] : list)
      for (const auto& [sig, v] : r->snr) snr.push_back(v);
    w.snr_median = m.snr_median = median(snr);
    w.snr_min = m.snr_min = worst_low(snr);
    w.snr_max = m.snr_max = worst_high(snr);
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace uvdar::bench
