#include "bench/com_scoring.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

namespace uvdar::bench {

double ComRow::implied_ber() const {
  if (!sent || air_bits_per_frame <= 0) return 0.0;
  const double ok = 1.0 - fer();
  if (ok <= 0) return 0.5;
  return 1.0 - std::pow(ok, 1.0 / air_bits_per_frame);
}

namespace {
int target_of(const fakes::Transmitter& tx, int ids_per_target) {
  for (int s : tx.arm_signals)
    if (s >= 0) return s / ids_per_target;
  return -1;
}
double uvdar_payload_bits(const pipeline::com::UvdarMessage& m) {
  switch (m.kind) {
    case pipeline::com::UvdarKind::kStatus: return 5;       // E and H
    case pipeline::com::UvdarKind::kOnePayload: return 6;   // T and P
    case pipeline::com::UvdarKind::kTwoPayloads: return 10; // the 2 type bits (0) and A, V
  }
  return 0;
}
}  // namespace

ComScorer::ComScorer(const fakes::Scenario& scenario, const fakes::SceneModel& scene, bool short_run, std::string mode,
                     int ids_per_target)
    : scenario_(scenario), scene_(scene), short_run_(short_run), mode_(std::move(mode)),
      ids_per_target_(std::max(1, ids_per_target)) {
  const auto& txs = scene_.scene().transmitters;
  for (std::size_t i = 0; i < txs.size(); ++i)
    if (txs[i].messages.framing != fakes::MessageFraming::kNone && !txs[i].messages.stream.empty()) talkers_.push_back(i);
}

int ComScorer::match_uvdar(const pipeline::DecodedMessage& m, const std::vector<fakes::LedTruth>& truth) const {
  const auto& txs = scene_.scene().transmitters;
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (const fakes::LedTruth& led : truth) {
    if (!led.in_image || led.transmitter < 0) continue;
    if (txs[std::size_t(led.transmitter)].messages.framing != fakes::MessageFraming::kUvdar) continue;
    const double d = std::hypot(led.pixel.x() - m.x, led.pixel.y() - m.y);
    if (d < best_d) {
      best_d = d;
      best = led.transmitter;
    }
  }
  return best;
}

void ComScorer::add(std::uint64_t seq, const std::vector<fakes::LedTruth>& truth, const pipeline::FrameResult& result) {
  const int step = scenario_.step_of(seq, short_run_);
  const auto& txs = scene_.scene().transmitters;
  for (std::uint32_t k = 0; k < result.messages.count; ++k) {
    const pipeline::DecodedMessage& m = result.messages.items[k];
    int tx = -1;
    bool correct = false;
    double bits = 0;
    if (m.framing == pipeline::Framing::kOurs) {
      for (std::size_t i : talkers_)
        if (txs[i].messages.framing == fakes::MessageFraming::kOurs && target_of(txs[i], ids_per_target_) == m.target) tx = int(i);
      if (tx < 0)  // a target nobody talks as: still an accepted wrong frame, charged to any ours talker
        for (std::size_t i : talkers_)
          if (txs[i].messages.framing == fakes::MessageFraming::kOurs) tx = int(i);
      if (tx >= 0)
        for (const auto& o : txs[std::size_t(tx)].messages.ours)
          if (o == m.ours) correct = true;
      bits = 8.0 * m.ours.length;
    } else {
      tx = match_uvdar(m, truth);
      if (tx < 0)
        for (std::size_t i : talkers_)
          if (txs[i].messages.framing == fakes::MessageFraming::kUvdar) tx = int(i);
      if (tx >= 0)
        for (const auto& u : txs[std::size_t(tx)].messages.uvdar)
          if (u == m.uvdar) correct = true;
      bits = uvdar_payload_bits(m.uvdar);
    }
    if (tx < 0) {  // no transmitter of that framing in the scene
      ++(m.framing == pipeline::Framing::kOurs ? phantom_ours_ : phantom_uvdar_);
      continue;
    }
    Count& c = counts_[{step, std::size_t(tx)}];
    if (correct) {
      ++c.correct;
      c.payload_bits += bits;
    } else {
      ++c.corrupted;
    }
  }
}

std::vector<ComRow> ComScorer::rows() const {
  std::vector<ComRow> out;
  const auto& txs = scene_.scene().transmitters;
  const int per = scenario_.steps_m.empty() ? scenario_.total_frames(short_run_)
                                            : (short_run_ ? scenario_.short_frames_per_step : scenario_.frames_per_step);
  const double fps = scene_.scene().timing.frame_rate_hz;
  for (int step = 0; step < scenario_.step_count(); ++step)
    for (std::size_t i : talkers_) {
      const fakes::Transmitter& tx = txs[i];
      const fakes::TxMessages& msgs = tx.messages;
      ComRow r;
      r.scenario = scenario_.name;
      r.mode = mode_;
      r.step = step;
      r.transmitter = int(i);
      r.distance_m = scenario_.nominal_distance(i, step);
      r.framing = msgs.framing == fakes::MessageFraming::kOurs ? "ours" : "uvdar";
      r.clock_ppm = tx.clock_ppm;
      const double t0 = double(step) * per / fps, t1 = double(step + 1) * per / fps;
      r.seconds = t1 - t0;
      const double d0 = scene_.message_bit_position(tx, t0), d1 = scene_.message_bit_position(tx, t1);
      const double len = double(msgs.stream.size());
      double air = 0;
      for (long long c = (long long)std::floor(d0 / len) - 1; c <= (long long)std::floor(d1 / len) + 1; ++c)
        for (std::size_t f = 0; f < msgs.frames(); ++f) {
          const double start = double(c) * len + msgs.frame_start[f];
          const double end = double(c) * len + (f + 1 < msgs.frames() ? msgs.frame_start[f + 1] : len);
          if (start >= d0 && end <= d1) {
            ++r.sent;
            air += end - start;
          }
        }
      r.air_bits_per_frame = r.sent ? air / double(r.sent) : 0;
      if (const auto it = counts_.find({step, i}); it != counts_.end()) {
        r.correct = it->second.correct;
        r.corrupted = it->second.corrupted;
        r.payload_bits = it->second.payload_bits;
      }
      out.push_back(r);
    }
  return out;
}

std::vector<ComSummary> summarize_com(const std::vector<std::vector<ComRow>>& per_variant) {
  std::vector<ComSummary> out;
  std::map<std::tuple<std::string, int, int>, std::size_t> index;
  for (const auto& rows : per_variant)
    for (const ComRow& r : rows) {
      const auto key = std::make_tuple(r.mode, r.step, r.transmitter);
      auto it = index.find(key);
      if (it == index.end()) {
        it = index.emplace(key, out.size()).first;
        ComSummary s;
        s.pooled = r;
        s.pooled.sent = s.pooled.correct = s.pooled.corrupted = 0;
        s.pooled.payload_bits = s.pooled.seconds = 0;
        s.pooled.air_bits_per_frame = 0;
        out.push_back(s);
      }
      ComSummary& s = out[it->second];
      const double air_total = s.pooled.air_bits_per_frame * double(s.pooled.sent) + r.air_bits_per_frame * double(r.sent);
      s.pooled.sent += r.sent;
      s.pooled.correct += std::min(r.correct, r.sent);
      s.pooled.corrupted += r.corrupted;
      s.pooled.payload_bits += r.payload_bits;
      s.pooled.seconds += r.seconds;
      s.pooled.air_bits_per_frame = s.pooled.sent ? air_total / double(s.pooled.sent) : 0;
      s.worst_fer = std::max(s.worst_fer, r.fer());
      s.worst_corrupted = std::max(s.worst_corrupted, r.corrupted);
      ++s.variants;
    }
  return out;
}

}  // namespace uvdar::bench
