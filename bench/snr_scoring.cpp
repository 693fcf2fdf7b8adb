#include "bench/snr_scoring.hpp"

#include <algorithm>

#include "fakes/led_snr.hpp"

namespace uvdar::bench {

namespace {
double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
}  // namespace

SnrMeter::SnrMeter(const fakes::Scenario& scenario, bool short_run, const fakes::FrameRenderer& renderer, int every)
    : scenario_(scenario), short_run_(short_run), renderer_(renderer), every_(std::max(1, every)) {}

void SnrMeter::add(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth) {
  if (seq % std::uint64_t(every_) != 0) return;
  const int step = scenario_.step_of(seq, short_run_);
  for (const fakes::LedTruth& led : truth)
    if (led.visible()) samples_[{step, led.transmitter, led.signal}].push_back(fakes::led_snr(renderer_, led));
}

void SnrMeter::fill(std::vector<ScoreRow>& rows) const {
  for (ScoreRow& r : rows) {
    r.snr.clear();
    std::vector<double> all;
    for (auto it = samples_.lower_bound({r.step, r.transmitter, -1000000});
         it != samples_.end() && std::get<0>(it->first) == r.step && std::get<1>(it->first) == r.transmitter; ++it) {
      const double m = median_of(it->second);
      r.snr[std::get<2>(it->first)] = m;
      all.push_back(m);
    }
    if (all.empty()) continue;
    r.snr_median = median_of(all);
    r.snr_min = *std::min_element(all.begin(), all.end());
    r.snr_max = *std::max_element(all.begin(), all.end());
  }
}

}  // namespace uvdar::bench
