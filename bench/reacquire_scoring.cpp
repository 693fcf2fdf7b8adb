#include "bench/reacquire_scoring.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <tuple>

namespace uvdar::bench {

void ReacqScorer::add(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth, const pipeline::FrameResult& result) {
  step(seq, truth, &result);
}

void ReacqScorer::add_missing(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth) { step(seq, truth, nullptr); }

void ReacqScorer::close(Signal& s, std::uint64_t last_seq_in_view) {
  ReacqEvent& e = events_[std::size_t(s.current)];
  const std::uint64_t span = last_seq_in_view + 1 - e.reappeared_seq;
  (span >= std::uint64_t(p_.min_span_frames) ? e.never : e.censored) = true;
  s.open = false;
}

void ReacqScorer::step(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth, const pipeline::FrameResult* result) {
  last_seq_ = seq;
  for (auto& [signal, s] : signals_) s.visible = false;
  for (const auto& led : truth) {
    if (!led.visible() || led.signal < 0) continue;
    Signal& s = signals_[led.signal];
    if (s.visible) continue;  // the same signal on two transmitters: the first one
    s.visible = true;
    s.pixel = led.pixel;
    s.transmitter = led.transmitter;
  }
  for (auto& [signal, s] : signals_) {
    if (s.visible) {
      if (s.seen && !s.visible_prev && s.current >= 0) {  // back in view: the event made when it vanished
        ReacqEvent& e = events_[std::size_t(s.current)];
        e.reappeared_seq = seq;
        e.frames_to_id = -1;
        s.open = true;
      } else if (s.seen && s.visible_prev && (s.pixel - s.last_pixel).norm() > p_.jump_px) {
        if (s.open) close(s, seq - 1);
        ReacqEvent e;
        e.transmitter = s.transmitter;
        e.signal = signal;
        e.jump = true;
        e.had_id_before = s.had_id;
        e.vanished_seq = e.reappeared_seq = seq;
        s.old_pixel = s.last_pixel;
        s.current = int(events_.size());
        events_.push_back(e);
        s.open = true;
      }
      s.seen = true;
      s.last_visible_seq = seq;
      s.last_pixel = s.pixel;
    } else if (s.visible_prev) {  // out of view: its old place is watched from now on
      if (s.open) close(s, s.last_visible_seq);
      ReacqEvent e;
      e.transmitter = s.transmitter;
      e.signal = signal;
      e.vanished_seq = seq;
      e.reappeared_seq = 0;
      e.had_id_before = s.had_id;
      s.old_pixel = s.last_pixel;
      s.current = int(events_.size());
      events_.push_back(e);
    }
    s.visible_prev = s.visible;
  }
  if (!result) return;
  std::vector<bool> stale_counted;  // once per event and frame
  const std::size_t n = std::min<std::size_t>(result->count, result->tracks.size());
  for (std::size_t i = 0; i < n; ++i) {
    const pipeline::TrackReport& t = result->tracks[i];
    if (t.signal < 0) continue;
    const auto it = signals_.find(t.signal);
    if (it == signals_.end()) continue;
    Signal& s = it->second;
    const Eigen::Vector2d q(t.x, t.y);
    const bool at_place = s.visible && (q - s.pixel).norm() <= p_.match_radius_px;
    if (at_place) s.had_id = true;
    if (s.current < 0) continue;
    ReacqEvent& e = events_[std::size_t(s.current)];
    if (s.open && at_place) {
      e.frames_to_id = std::int64_t(seq - e.reappeared_seq);
      s.open = false;
    }
    const bool at_old = (q - s.old_pixel).norm() <= p_.stale_radius_px;
    const bool at_new = s.visible && (q - s.pixel).norm() <= p_.stale_radius_px;
    if (seq > e.vanished_seq + std::uint64_t(p_.max_missed) && at_old && !at_new) {
      if (stale_counted.size() <= std::size_t(s.current)) stale_counted.resize(std::size_t(s.current) + 1, false);
      if (!stale_counted[std::size_t(s.current)]) ++e.stale_frames;
      stale_counted[std::size_t(s.current)] = true;
    }
  }
}

std::vector<ReacqEvent> ReacqScorer::events() const {
  std::vector<ReacqEvent> out = events_;
  for (const auto& [signal, s] : signals_) {
    if (!s.open) continue;
    ReacqEvent& e = out[std::size_t(s.current)];
    (last_seq_ + 1 - e.reappeared_seq >= std::uint64_t(p_.min_span_frames) ? e.never : e.censored) = true;
  }
  return out;
}

namespace {

// Nearest-rank percentile; "never" is +inf and sorts last.
double percentile(std::vector<double> v, double p) {
  if (v.empty()) return ReacqRow::kNone;
  std::sort(v.begin(), v.end());
  const std::size_t k = std::size_t(std::ceil(p * double(v.size())));
  return v[std::min(v.size(), std::max<std::size_t>(k, 1)) - 1];
}

double frames(const ReacqEvent& e) { return e.never ? ReacqRow::kInf : double(e.frames_to_id); }

std::string number(double v) {
  if (std::isnan(v)) return "";
  if (std::isinf(v)) return "inf";
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

}  // namespace

std::vector<ReacqRow> summarize_reacq(const std::string& scenario,
                                      const std::vector<std::map<std::string, std::vector<ReacqEvent>>>& per_variant,
                                      const std::vector<std::uint64_t>& seeds) {
  using Key = std::tuple<std::string, int>;
  std::vector<Key> order;
  std::map<Key, ReacqRow> rows;
  std::map<Key, std::vector<double>> pooled;
  for (std::size_t k = 0; k < per_variant.size(); ++k)
    for (const auto& [mode, events] : per_variant[k]) {
      std::map<int, std::vector<double>> mine;  // this variant's, per transmitter (-1: all)
      std::vector<int> txs{-1};
      for (const auto& e : events)
        if (std::find(txs.begin(), txs.end(), e.transmitter) == txs.end()) txs.push_back(e.transmitter);
      std::sort(txs.begin(), txs.end());
      for (int tx : txs) {
        const Key key{mode, tx};
        if (!rows.count(key)) {
          order.push_back(key);
          rows[key].scenario = scenario;
          rows[key].mode = mode;
          rows[key].transmitter = tx;
        }
        ReacqRow& r = rows[key];
        ++r.variants;
        for (const auto& e : events) {
          if (tx >= 0 && e.transmitter != tx) continue;
          if (e.stale_frames) ++r.stale_events;
          r.stale_frames += e.stale_frames;
          if (e.reappeared_seq == 0) continue;  // vanished for good
          if (e.censored) {
            ++r.censored;
            continue;
          }
          if (!e.had_id_before) {
            ++r.unacquired;
            continue;
          }
          ++r.events;
          r.jumps += e.jump;
          r.never += e.never;
          mine[tx].push_back(frames(e));
          pooled[key].push_back(frames(e));
        }
        const double med = percentile(mine[tx], 0.5), p95 = percentile(mine[tx], 0.95);
        if (!std::isnan(med) && (std::isnan(r.worst_median_frames) || med > r.worst_median_frames)) r.worst_median_frames = med;
        if (!std::isnan(p95) && (std::isnan(r.worst_p95_frames) || p95 > r.worst_p95_frames)) {
          r.worst_p95_frames = p95;
          r.worst_seed = k < seeds.size() ? seeds[k] : k;
        }
      }
    }
  std::vector<ReacqRow> out;
  for (const Key& key : order) {
    ReacqRow r = rows[key];
    const auto& v = pooled[key];
    r.median_frames = percentile(v, 0.5);
    r.p95_frames = percentile(v, 0.95);
    r.max_frames = v.empty() ? ReacqRow::kNone : *std::max_element(v.begin(), v.end());
    out.push_back(r);
  }
  return out;
}

void write_reacq_csv(std::ostream& o, const std::vector<ReacqRow>& rows) {
  o << "scenario,mode,transmitter,events,jumps,never,censored,unacquired,median_frames,p95_frames,max_frames,worst_median_frames,"
       "worst_p95_frames,worst_seed,stale_events,stale_frames,variants\n";
  for (const auto& r : rows)
    o << r.scenario << ',' << r.mode << ',' << (r.transmitter < 0 ? std::string("all") : std::to_string(r.transmitter)) << ','
      << r.events << ',' << r.jumps << ',' << r.never << ',' << r.censored << ',' << r.unacquired << ',' << number(r.median_frames) << ','
      << number(r.p95_frames) << ',' << number(r.max_frames) << ',' << number(r.worst_median_frames) << ','
      << number(r.worst_p95_frames) << ',' << r.worst_seed << ',' << r.stale_events << ',' << r.stale_frames << ','
      << r.variants << '\n';
}

bool has_reacquisition(const fakes::Scene& scene) {
  if (scene.receiver_yaw_rate_deg_s != 0) return true;
  for (const auto& tx : scene.transmitters)
    if (!tx.occlusions.empty() || tx.range_rate_m_s != 0) return true;
  return false;
}

}  // namespace uvdar::bench
