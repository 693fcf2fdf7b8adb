#include "bench/scoring.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace uvdar::bench {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double angle_deg(const std::array<float, 3>& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d v(a[0], a[1], a[2]);
  return std::acos(std::clamp(v.normalized().dot(b), -1.0, 1.0)) * 180.0 / M_PI;
}

double percentile(std::vector<float> v, double p) {
  if (v.empty()) return kNaN;
  const std::size_t k = std::min(v.size() - 1, std::size_t(p * double(v.size())));
  std::nth_element(v.begin(), v.begin() + long(k), v.end());
  return v[k];
}
}  // namespace

Scorer::Scorer(const fakes::Scenario& scenario, bool short_run, std::string mode, int linger_frames,
               double match_radius_px)
    : scenario_(scenario),
      short_run_(short_run),
      mode_(std::move(mode)),
      linger_frames_(linger_frames),
      radius2_(match_radius_px * match_radius_px) {}

Scorer::Bucket& Scorer::bucket(int step, int tx) { return buckets_[{step, tx}]; }

void Scorer::count_visibility(int step, std::uint64_t seq, const std::vector<fakes::LedTruth>& truth,
                              const pipeline::FrameResult* result) {
  for (std::size_t tx = 0; tx < scenario_.transmitters.size(); ++tx) ++bucket(step, int(tx)).frames;
  for (const fakes::LedTruth& led : truth) {
    if (!led.visible()) continue;
    SignalStats& s = bucket(step, led.transmitter).signals[led.signal];
    ++s.visible;
    if (s.first_visible < 0) s.first_visible = std::int64_t(seq);
    bool present = false;
    if (result)
      for (std::uint32_t i = 0; i < result->count && !present; ++i) {
        const pipeline::TrackReport& t = result->tracks[i];
        const double dx = t.x - led.pixel.x(), dy = t.y - led.pixel.y();
        present = t.signal == led.signal && dx * dx + dy * dy <= radius2_;
      }
    if (present) {
      ++s.present;
      if (s.first_id < 0) s.first_id = std::int64_t(seq);
    }
  }
}

void Scorer::add_missing(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth) {
  const int step = scenario_.step_of(seq, short_run_);
  ++steps_[step].frames;
  count_visibility(step, seq, truth, nullptr);
}

void Scorer::add(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth, const pipeline::FrameResult& r) {
  const int step = scenario_.step_of(seq, short_run_);
  Step& st = steps_[step];
  ++st.frames;
  st.points += r.points;
  count_visibility(step, seq, truth, &r);
  for (std::uint32_t i = 0; i < r.count; ++i) {
    const pipeline::TrackReport& t = r.tracks[i];
    if (t.signal < 0) continue;
    // The LED at that place: the nearest in the image (visible or not).
    const fakes::LedTruth* nearest = nullptr;
    double best = 1e18;
    for (const fakes::LedTruth& led : truth) {
      if (!led.in_image) continue;
      const double dx = t.x - led.pixel.x(), dy = t.y - led.pixel.y(), d2 = dx * dx + dy * dy;
      if (d2 < best) {
        best = d2;
        nearest = &led;
      }
    }
    const int tx = nearest ? nearest->transmitter : 0;
    Bucket& b = bucket(step, tx);
    ++b.entries;
    if (!nearest || best > radius2_) {
      ++b.errors;
      const auto right = last_right_.find(t.track_id);
      const bool lingering = right != last_right_.end() && right->second.signal == t.signal &&
                             seq - right->second.seq <= std::uint64_t(linger_frames_);
      ++(lingering ? st.lingering_ids : st.false_ids);
    } else if (nearest->signal != t.signal) {
      ++b.errors;
    } else {
      b.bearing_error_deg.push_back(float(angle_deg(t.bearing_camera, nearest->bearing)));
      last_right_[t.track_id] = {seq, t.signal};
    }
  }
}

std::vector<ScoreRow> Scorer::rows() const {
  std::vector<ScoreRow> out;
  const double fps = scenario_.scene.timing.frame_rate_hz;
  for (const auto& [key, b] : buckets_) {
    ScoreRow row;
    row.scenario = scenario_.name;
    row.mode = mode_;
    row.step = key.first;
    row.transmitter = key.second;
    row.distance_m = scenario_.nominal_distance(std::size_t(key.second), key.first);
    row.frames = b.frames;
    row.entries = b.entries;
    row.errors = b.errors;
    row.error_rate = b.entries ? double(b.errors) / double(b.entries) : kNaN;
    double sum = 0, first_sum = 0;
    for (const auto& [signal, s] : b.signals) {
      if (s.visible == 0) continue;
      row.presence[signal] = double(s.present) / double(s.visible);
      sum += row.presence[signal];
      ++row.signals_visible;
      if (s.first_id >= 0) {
        ++row.signals_decoded;
        first_sum += double(s.first_id - s.first_visible);
      }
    }
    row.presence_mean = row.signals_visible ? sum / row.signals_visible : kNaN;
    row.first_id_frames = row.signals_decoded ? first_sum / row.signals_decoded : kNaN;
    row.bearing_median_deg = percentile(b.bearing_error_deg, 0.5);
    row.bearing_p95_deg = percentile(b.bearing_error_deg, 0.95);
    if (const auto it = steps_.find(key.first); it != steps_.end() && it->second.frames) {
      row.points_per_frame = double(it->second.points) / double(it->second.frames);
      row.false_ids_per_s = double(it->second.false_ids) / (double(it->second.frames) / fps);
      row.lingering_ids_per_s = double(it->second.lingering_ids) / (double(it->second.frames) / fps);
    }
    if (row.signals_visible == 0 && row.entries == 0) continue;  // transmitter out of view
    out.push_back(row);
  }
  return out;
}

}  // namespace uvdar::bench
