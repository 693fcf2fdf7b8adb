#include "pipeline/tracker.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace uvdar::pipeline {

Tracker::Tracker(const CodeBook& book, TrackerParams params, DecoderParams decoder)
    : params_(params), decoder_(book, decoder), solver_(kMaxTracks, kMaxPointsPerFrame + kMaxTracks) {
  if (params_.hold_frames < 0) params_.hold_frames = book.length();
  confirm_samples_ = std::clamp(
      int(std::ceil(std::log2(double(decoder_.distinct_patterns()) / double(params_.id_false_alarm)))), 1, 64);
  const int L = book.length(), period = 2 * L;
  if (period <= int(data_masks_.size()))
    for (int r = 0; r < period; ++r)
      for (int i = 0; i < 64; ++i)
        if ((((r - i - 1) % period) + period) % period < L) data_masks_[std::size_t(r)] |= 1ull << i;
}

void Tracker::set_interleaved(std::uint32_t track_id, std::uint64_t anchor_seq, std::uint64_t until_seq) {
  if (2 * decoder_.length() > int(data_masks_.size()) || anchor_seq == 0) return;
  for (std::size_t r = 0; r < count_; ++r)
    if (tracks_[r].id == track_id) {
      tracks_[r].interleave_anchor = anchor_seq;
      tracks_[r].interleave_until = until_seq;
    }
}

BitHistory Tracker::masked(const Track& t, std::uint64_t seq, std::uint64_t anchor) const {
  const std::uint64_t period = 2 * std::uint64_t(decoder_.length());
  const std::uint64_t r = seq >= anchor ? (seq - anchor) % period : (period - (anchor - seq) % period) % period;
  const std::uint64_t m = data_masks_[std::size_t(r)];
  return {t.history.known & ~m, t.history.value & ~m, t.history.unsure & ~m};
}

void Tracker::update(std::uint64_t seq, std::span<const DetectedPoint> points, std::span<const Probe> probes) {
  static_assert(kMaxProbes >= kMaxTracks);
  const std::uint64_t step = started_ ? (seq > last_seq_ ? seq - last_seq_ : 1) : 1;
  started_ = true;
  last_seq_ = seq;
  const std::size_t n_points = std::min(points.size(), kMaxPointsPerFrame);
  std::fill(point_used_.begin(), point_used_.begin() + long(n_points), false);

  // Soft bits: each track's probe (same order as the tracks) against its own levels.
  std::size_t next_probe = 0;
  for (std::size_t r = 0; r < count_; ++r) {
    probe_bit_[r] = -1;
    probe_fix_[r] = false;
    probe_unsure_[r] = false;
    tracks_[r].probe_amplitude = tracks_[r].probe_noise = 0;
    if (!params_.soft_bits) continue;
    while (next_probe < probes.size() && probes[next_probe].track_id != tracks_[r].id &&
           probes[next_probe].track_id < tracks_[r].id)
      ++next_probe;
    if (next_probe >= probes.size() || probes[next_probe].track_id != tracks_[r].id) continue;
    const Probe& pr = probes[next_probe++];
    const Track& t = tracks_[r];
    float thr = params_.soft_snr * pr.noise;
    // Above the OFF floor (a neighbour's light reaching this probe) by a share of its own
    // ON level: a lower share than half, since a prediction a pixel off reads dimmer.
    if (t.amp_known) thr = std::max(thr, t.off_amp + params_.min_level_ratio * (t.on_amp - t.off_amp));
    probe_bit_[r] = pr.amplitude > thr ? 1 : 0;
    if (t.amp_known && t.on_amp > t.off_amp) {
      const float share = (pr.amplitude - t.off_amp) / (t.on_amp - t.off_amp);
      probe_unsure_[r] = share > params_.unsure_low && share < params_.unsure_high;
    }
    probe_fix_[r] = probe_bit_[r] && pr.amplitude > 8 * pr.noise;
    probe_x_[r] = pr.x;
    probe_y_[r] = pr.y;
    const float a = pr.amplitude;
    Track& w = tracks_[r];
    w.probe_amplitude = pr.amplitude;
    w.probe_noise = pr.noise;
    if (probe_bit_[r]) {
      w.on_amp = w.amp_known ? w.on_amp + 0.2f * (a - w.on_amp) : a;
      w.amp_known = true;
    } else {
      w.off_amp = w.off_known ? w.off_amp + 0.2f * (a - w.off_amp) : a;
      w.off_known = true;
    }
    w.noise_level = w.noise_level > 0 ? w.noise_level + 0.2f * (pr.noise - w.noise_level) : pr.noise;
  }

  // Cost matrix: tracks x (points + one "unmatched" column per track). A pair costs its
  // squared distance in units of the track's own gate (0 at the prediction, 1 at the gate's
  // edge); outside the gate it is forbidden (a huge cost the solver never picks, since
  // leaving a track unmatched costs 1, the gate's edge). Normalised so that every track pays the same to go
  // unmatched: with raw pixels a coasting track (its gate grown) paid more to stay unmatched
  // than a fresh one, and took a point off the LED right under a fresh track's prediction
  // (a far drone's dim side LED jumped onto its bright middle one, 3 px away, and was lost).
  // Soft bits only: there a match steers the position and the probe gives the bit. In the
  // hard-bit modes the match is the bit, every OFF frame grows the gate, and measured over
  // the tuning variants the normalised cost only delayed their first IDs by 1-2 frames.
  constexpr float kForbidden = 1e12f;
  constexpr float kSameSpotPx2 = 1.0f;  // squared: predictions this close are one spot to the probes
  if (count_ > 0) {
    solver_.resize(count_, n_points + count_);
    for (std::size_t r = 0; r < count_; ++r) {
      const Track& t = tracks_[r];
      const float px = t.predict_x(seq), py = t.predict_y(seq);
      const float gate = params_.gate_px + params_.gate_growth_px * float(t.missed);
      const float gate2 = gate * gate;
      const float unit2 = params_.soft_bits ? gate2 : 1.0f;  // what a squared distance is measured in
      const float min_peak = params_.min_level_ratio * t.on_level;
      // Its probe says this LED is dark: a point in its gate is a neighbour's, not its own.
      const bool dark = probe_bit_[r] == 0;
      for (std::size_t c = 0; c < n_points; ++c) {
        const float dx = points[c].x - px, dy = points[c].y - py;
        const float d2 = dx * dx + dy * dy;
        const bool dim = float(points[c].peak) < min_peak;
        solver_.cost(r, c) = d2 <= gate2 && !dim && !dark ? d2 / unit2 : kForbidden;
        // A point in this track's gate that is too dim for it: not a new LED either (a
        // reflection, a bright LED's flank). Unless the probe reads its LED dark: then the
        // bright LED is not there to cast it (it moved or vanished), and the dimmer point is
        // a LED of its own, which must not wait for this track to die before it is tracked.
        if (d2 <= gate2 && dim && !dark) point_used_[c] = true;
        // Nor a point on a dark track's prediction itself (closer than a pixel, where the
        // probes read two predictions as one spot): no other LED can sit there. It is a
        // steady spot near the track's own threshold (texture, a hot pixel), and each such
        // frame would start one more track on it, whose joint fit then went singular and
        // whose random bits sooner or later fitted a code (false IDs in the desert).
        if (dark && d2 < kSameSpotPx2) point_used_[c] = true;
      }
      for (std::size_t k = 0; k < count_; ++k) solver_.cost(r, n_points + k) = k == r ? gate2 / unit2 : kForbidden;
    }
    solver_.solve();
  }

  // Update matched and unmatched tracks.
  for (std::size_t r = 0; r < count_; ++r) {
    Track& t = tracks_[r];
    const int c = solver_.row_to_col(r);
    const bool matched = c >= 0 && std::size_t(c) < n_points;
    const bool on = probe_bit_[r] >= 0 ? probe_bit_[r] == 1 : matched;
    t.history.advance(step, true, on, probe_unsure_[r]);
    t.detected = matched;
    if (matched || probe_fix_[r]) {
      // The measurement: the probe's fitted position when it has one (a centroid is pulled
      // by a close neighbour's light), else the detected point.
      const DetectedPoint& p = matched ? points[std::size_t(c)] : DetectedPoint{probe_x_[r], probe_y_[r], t.peak, 0};
      if (matched) point_used_[std::size_t(c)] = true;
      const float mx = probe_fix_[r] ? probe_x_[r] : p.x, my = probe_fix_[r] ? probe_y_[r] : p.y;
      const float dt = float(seq - t.last_seen_seq);
      const float px = t.predict_x(seq), py = t.predict_y(seq);
      const float rx = mx - px, ry = my - py;
      t.x = px + params_.position_gain * rx;
      t.y = py + params_.position_gain * ry;
      t.vx += params_.velocity_gain * rx / dt;
      t.vy += params_.velocity_gain * ry / dt;
      t.mx = mx;
      t.my = my;
      t.peak = p.peak;
      t.on_level += 0.2f * (float(p.peak) - t.on_level);
      t.last_seen_seq = seq;
      t.missed = 0;
    } else if (on) {
      t.missed = 0;  // lit where predicted, too dim or too close to another to be a point
    } else {
      ++t.missed;
    }
    decode(t, seq);
  }

  merge_duplicates(seq);

  // Drop dead tracks (order kept: older tracks first).
  std::size_t kept = 0;
  for (std::size_t r = 0; r < count_; ++r)
    if (tracks_[r].missed <= std::uint32_t(params_.max_missed)) tracks_[kept++] = tracks_[r];
    else remember_if_noisy(tracks_[r], seq);
  count_ = kept;

  // Unmatched points start tracks; their past is unknown (erasures), not dark. (A point on a
  // dark track's prediction was marked used above: it is not a new LED.)
  for (std::size_t c = 0; c < n_points; ++c) {
    if (point_used_[c]) continue;
    if (count_ == kMaxTracks) { ++refused_; continue; }
    const DetectedPoint& p = points[c];
    Track& t = tracks_[count_++];
    t = Track{};
    t.id = next_id_++;
    t.x = t.mx = p.x;
    t.y = t.my = p.y;
    t.peak = p.peak;
    t.on_level = float(p.peak);
    t.born_seq = t.last_seen_seq = seq;
    t.unexplained = noisy_place(t.x, t.y, seq) ? params_.noisy_frames + 1 : 0;
    t.detected = true;
    t.history.advance(64, true, true);
    decode(t, seq);
  }
}

// Two tracks on one LED (a coasting track whose gate grew onto a LED that a new track had
// already taken) would share its detections between them and neither would decode. The
// older track absorbs the younger: their histories are merged, an ON seen by either is ON.
// Soft bits: two tracks whose probes disagreed in two or more of the last 16 frames both
// had are watching two different LEDs, however close (the far drone's LEDs are 2 px apart).
bool Tracker::distinct_leds(const Track& a, const Track& b) {
  const std::uint64_t both = a.history.known & b.history.known & 0xffffu;
  return std::popcount((a.history.value ^ b.history.value) & both) >= 2;
}

// The handover's target must be the brightest of the lights without an ID within the held
// track's reach that continue its code (by their ON levels: in a dark frame every probe
// reads the same). A LED two tracks share (their joint probe fit holds them two pixels
// apart, so they never merge) can go to the other track; the held one then reads its place
// dark, and a young track on the LED's halo, five pixels off, continues the code as well as
// the LED does (heading, 5 m: the ID rode on the halo for 9 frames). A brighter light whose
// samples break the code is another LED (a neighbour that jumped with it at the bench's
// step change) and takes nothing away.
bool Tracker::brightest_continuing_near(const Track& a, const Track& b, std::uint64_t seq, float reach) const {
  const float ax = a.predict_x(seq), ay = a.predict_y(seq);
  const BitHistory held = a.history.sure();
  for (std::size_t k = 0; k < count_; ++k) {
    const Track& c = tracks_[k];
    if (&c == &a || &c == &b || c.signal >= 0 || !c.amp_known || (b.amp_known && c.on_amp <= b.on_amp)) continue;
    const float dx = c.predict_x(seq) - ax, dy = c.predict_y(seq) - ay;
    if (dx * dx + dy * dy > reach * reach) continue;
    const std::uint64_t n = std::min<std::uint64_t>(seq - c.born_seq + 1, std::uint64_t(decoder_.length()));
    const BitHistory samples = c.history.sure();
    const std::uint64_t recent = n >= 64 ? ~0ull : (1ull << n) - 1;
    if (std::popcount(samples.known & recent) >= 3 && decoder_.mismatches_continuing(held, samples, a.signal, int(n)) == 0)
      return false;
  }
  return true;
}

bool Tracker::same_bits(const Track& a, const Track& b) {
  const std::uint64_t both = a.history.known & b.history.known & 0xffffu;
  const std::uint64_t on = a.history.value & both;
  return std::popcount(both) >= 10 && ((a.history.value ^ b.history.value) & both) == 0 && on != 0 && on != both;
}

void Tracker::merge_duplicates(std::uint64_t seq) {
  const float m2 = params_.merge_px * params_.merge_px;
  for (std::size_t i = 0; i < count_; ++i) {
    Track& a = tracks_[i];
    for (std::size_t j = i + 1; j < count_;) {
      Track& b = tracks_[j];
      const float dx = a.predict_x(seq) - b.predict_x(seq), dy = a.predict_y(seq) - b.predict_y(seq);
      const float d2 = dx * dx + dy * dy;
      // Soft bits: only once they share a few samples, so two new tracks of two LEDs two
      // pixels apart are told apart by their bits before they could be merged.
      const bool judged = !params_.soft_bits || std::popcount(a.history.known & b.history.known & 0xffffu) >= 4;
      const bool close = d2 <= m2 && judged && !(params_.soft_bits && distinct_leds(a, b));
      // Soft bits: a track on the flank of a big bright spot reads that LED's bits: the same
      // bits frame for frame, a few pixels away and at a third of the light or less, is an
      // echo of that LED.
      // (A LED of the same code that close is as bright as its neighbour or nearly; an echo
      // on a flank reads a small share of it.)
      // The same decoded ID is as good as the same bits (it takes the young echo's first
      // samples, read before its levels were known, 16 frames to age out of same_bits's
      // window, and the echo would report the ID meanwhile): one drone has one LED per ID.
      const bool same_code = same_bits(a, b) || (a.signal >= 0 && a.signal == b.signal);
      const bool echo = params_.soft_bits && d2 <= params_.echo_px * params_.echo_px && a.amp_known && b.amp_known &&
                        std::max(a.on_amp, b.on_amp) >= 3 * std::min(a.on_amp, b.on_amp) && same_code;
      // Soft bits: a held ID whose LED has gone missing from its place (dark_where_lit) and
      // a young track without an ID born within its grown gate: the LED has moved further
      // than the gate in one go (a jump, a reappearance after an occlusion). The old track
      // takes the young one's place and samples, and keeps its ID only if those still fit
      // its code (the hold test in decode()).
      const float reach = params_.gate_px + params_.gate_growth_px * float(a.missed + 1);
      // Its samples must continue the code, not just fit the hold's tolerance: three or
      // more sure ones, both levels among them, none wrong (two LEDs of a far drone are a few
      // pixels apart, and a neighbour's young track is as close as the moved LED's).
      const std::uint64_t young_n = seq - b.born_seq + 1;
      const BitHistory young = b.history.sure();
      const std::uint64_t young_mask = young_n >= 64 ? ~0ull : (1ull << young_n) - 1;
      const bool both_levels = (young.value & young.known & young_mask) != 0 &&
                               (~young.value & young.known & young_mask) != 0;
      const bool handover = params_.soft_bits && !close && !echo && a.dark_where_lit && a.signal >= 0 && b.signal < 0 &&
                            young_n < std::uint64_t(decoder_.length()) && d2 <= reach * reach &&
                            std::popcount(young.known & young_mask) >= 3 && both_levels &&
                            decoder_.mismatches_continuing(a.history.sure(), young, a.signal, int(young_n)) == 0 &&
                            brightest_continuing_near(a, b, seq, reach);
      if (handover) {
        const std::uint64_t newest = young_mask;
        a.history.known = (a.history.known & ~newest) | (b.history.known & newest);
        a.history.value = (a.history.value & ~newest) | (b.history.value & newest);
        a.history.unsure = (a.history.unsure & ~newest) | (b.history.unsure & newest);
        a.x = b.x;
        a.y = b.y;
        a.vx = b.vx;
        a.vy = b.vy;
        a.mx = b.mx;
        a.my = b.my;
        a.peak = b.peak;
        a.last_seen_seq = b.last_seen_seq;
        a.missed = b.missed;
        a.detected = b.detected;
        if (b.amp_known) { a.on_amp = b.on_amp; a.amp_known = true; }
        if (b.off_known) { a.off_amp = b.off_amp; a.off_known = true; }
        decode(a, seq);
        for (std::size_t k = j; k + 1 < count_; ++k) tracks_[k] = tracks_[k + 1];
        --count_;
        continue;
      }
      if (!close && !echo) {
        ++j;
        continue;
      }
      if (echo && b.amp_known && b.on_amp > a.on_amp) {  // keep the brighter one's place
        a.x = b.x;
        a.y = b.y;
        a.vx = b.vx;
        a.vy = b.vy;
        a.on_amp = b.on_amp;
        a.last_seen_seq = b.last_seen_seq;
      }
      if (!params_.soft_bits) {  // binary bits: an ON seen by either was this LED's
        a.history.known |= b.history.known;
        a.history.value |= b.history.value;
      }
      if (b.detected && (!a.detected || b.last_seen_seq > a.last_seen_seq)) {
        a.x = b.x;
        a.y = b.y;
        a.mx = b.mx;
        a.my = b.my;
        a.peak = b.peak;
        a.last_seen_seq = b.last_seen_seq;
        a.missed = b.missed;
        a.detected = true;
      }
      decode(a, seq);
      for (std::size_t k = j; k + 1 < count_; ++k) tracks_[k] = tracks_[k + 1];
      --count_;
    }
  }
}

void Tracker::decode(Track& t, std::uint64_t seq) {
  // A LED that interleaves data periods (our framing): the ID decoder reads its code periods
  // only. When the masked window does not decode, the transmitter's clock may have slipped
  // a bit against the trigger: the period boundary one frame either way is tried too.
  const bool interleaved = t.interleave_anchor != 0 && seq <= t.interleave_until;
  BitHistory h = interleaved ? masked(t, seq, t.interleave_anchor) : t.history;
  t.decision = decoder_.decode(h);
  t.dark_where_lit = false;
  // While the boundary crosses the exposure, samples are unsure (light between the levels):
  // the sure ones are tried alone as well. The boundary itself moves only when the message
  // receiver sees the data period's pilots move (set_interleaved).
  if (interleaved && t.decision.signal < 0) {
    bool found = false;
    for (const std::uint64_t a : {t.interleave_anchor, t.interleave_anchor + 1, t.interleave_anchor - 1}) {
      for (const bool sure_only : {false, true}) {
        if (a == t.interleave_anchor && !sure_only) continue;  // tried above
        const BitHistory full = masked(t, seq, a);
        const Decision d = decoder_.decode(sure_only ? full.sure() : full);
        if (d.signal >= 0) {
          t.decision = d;
          h = full;
          found = true;
          break;
        }
      }
      if (found) break;
    }
  }
  if (t.decision.signal >= 0) {
    // Consistency before a new ID is reported: the same code, its phase advancing with the
    // trigger sequence, decode after decode, over confirm_samples() sampled frames (see
    // id_false_alarm). A glint's or the noise's random bits match one of the book's windows
    // far too often (108 of 4096 for L12); a longer consistent run almost never.
    const int L = decoder_.length();
    const bool continues =
        t.decision.signal == t.candidate_signal &&
        decoder_.same_phase(t.decision.signal, t.decision.shift,
                            int((std::uint64_t(t.candidate_shift) + (seq - t.candidate_seq)) % std::uint64_t(L)));
    if (seq != t.candidate_seq) {
      t.candidate_count = continues ? t.candidate_count + 1 : 1;
      if (!continues) t.candidate_since = seq;
      t.candidate_signal = t.decision.signal;
      t.candidate_shift = t.decision.shift;
      t.candidate_seq = seq;
    } else if (!continues && t.decision.signal != t.candidate_signal) {
      t.candidate_count = 1;  // a merge changed this frame's history
      t.candidate_since = seq;
      t.candidate_signal = t.decision.signal;
      t.candidate_shift = t.decision.shift;
    }
    // The run's samples: the first decode's window and every frame since.
    const int span = int(std::min<std::uint64_t>(64, seq - t.candidate_since + std::uint64_t(L)));
    const int consistent = decoder_.consistent_samples(h, t.decision.signal, t.decision.shift, span);
    // A track that has blinked for a while without fitting any code (a flickering glint)
    // needs a much longer consistent run: its random bits match one of the L x codes
    // patterns of a short window far too often.
    const bool confirmed = t.unexplained > params_.noisy_frames ? t.candidate_count >= params_.confirm_frames_noisy
                                                                : consistent >= confirm_samples_;
    // Soft bits: no new ID before the track has shown two levels (see min_contrast_snr).
    // (This frame's probe too: at the frame's edge there is none, and bits from detections
    // alone cannot show the levels.)
    const bool two_levels = !params_.soft_bits || (t.amp_known && t.off_known && t.probe_noise > 0 &&
                                                   t.on_amp - t.off_amp >= params_.min_contrast_snr * t.noise_level);
    if (t.signal != t.decision.signal && (!confirmed || (t.signal < 0 && !two_levels))) {
      if (t.signal >= 0) {  // a different code not yet confirmed: keep holding the old one
        t.confidence *= 0.9f;
      }
      return;
    }
    t.signal = t.decision.signal;
    t.unexplained = 0;
    t.confidence = t.decision.confidence;
    t.signal_seen_seq = seq;
    if (t.first_id_seq == 0) t.first_id_seq = seq;
    return;
  }
  // Hold the previous ID through a short undecidable stretch (erasures, one noisy bit)
  // while the history still fits that code within the tolerance.
  // A confirmed ID tolerates a little more than a new one: a transmitter clock that drifts
  // against the trigger slips or doubles a bit now and then (one or two wrong bits in the
  // window until it has passed).
  // Soft bits: a track that has read its place dark, with nothing detected, in a frame where
  // its code was lit may have lost its LED (occluded, gone, or it jumped). Such frames say
  // the LED is missing, not what it sent: they are erasures for the hold, and the ID is not
  // reported until the LED shows again (a place it has left holds no ID). The hold still
  // ends hold_frames after the last decode, and the track dies after max_missed.
  const std::uint64_t missing =
      params_.soft_bits && t.signal >= 0 && t.missed >= 1 ? decoder_.lit_in_newest(h.sure(), t.signal, int(t.missed)) : 0;
  t.dark_where_lit = missing != 0;
  if (t.signal >= 0 && seq - t.signal_seen_seq <= std::uint64_t(params_.hold_frames)) {
    // The sure samples only: while a drifting transmitter's bit boundary crosses the
    // exposure, samples flip between the old and the new phase, and those are the unsure
    // ones (light between the levels). A LED that clips reads such samples ON, and sure:
    // soft bits match them as straddled (ON where either phase is), for a track whose
    // detected peak clips (Mono8: about 255) and only there, where the physics holds. (For
    // every soft track, tracks held wrong IDs longer at the edge of range: range-1000us
    // 30 m error rate 0.06 -> 0.09 over tuning variants 0-3.) Hard bits do not: there a
    // missed detection reads OFF like a straddle's, and over the tuning variants the
    // straddled match held glints' and noise's IDs (static 0.3 -> 1.3 false IDs a second).
    BitHistory held = h;
    held.known &= ~missing;
    const BitHistory sure = held.sure();
    constexpr float kClippedPeak = 250.f;  // running mean of the detected peaks, of 255
    const int straddled = params_.soft_bits && t.on_level >= kClippedPeak ? decoder_.length() : 0;
    const bool slipped_fit =
        decoder_.mismatches_with_slip(sure, t.signal, straddled) <= decoder_.params().max_mismatches;
    if (slipped_fit || decoder_.mismatches(held, t.signal) <= decoder_.params().max_mismatches + params_.hold_mismatches) {
      t.confidence *= 0.9f;
      // A full window of sure samples that fits the code across one slip is as good as a
      // decode: the hold goes on until the window holds only the new phase (L frames after
      // the crossing began, which can take longer than hold_frames).
      const std::uint64_t window = decoder_.length() >= 64 ? ~0ull : (1ull << decoder_.length()) - 1;
      if (slipped_fit && std::popcount(sure.known & window) >= decoder_.length() - 2) t.signal_seen_seq = seq;
      return;
    }
  }
  t.signal = -1;
  t.dark_where_lit = false;
  t.confidence = 0;
  // (Reset while the track has an ID: a LED held through a slip is not noisy; a LED lost
  // for longer than noisy_frames re-earns its ID over the longer run.)
  if (t.decision.known >= decoder_.length() && h.value != 0) ++t.unexplained;
}

// Where a track died after blinking without ever fitting a code: a new track there starts
// as noisy (a glint that flickers dark for a while and comes back).
void Tracker::remember_if_noisy(const Track& t, std::uint64_t seq) {
  if (t.unexplained <= params_.noisy_frames) return;
  noisy_[noisy_next_] = {t.x, t.y, seq};
  noisy_next_ = (noisy_next_ + 1) % noisy_.size();
}

bool Tracker::noisy_place(float x, float y, std::uint64_t seq) const {
  for (const NoisyPlace& n : noisy_) {
    if (n.seq == 0 || seq - n.seq > std::uint64_t(params_.noisy_memory_frames)) continue;
    const float dx = x - n.x, dy = y - n.y;
    if (dx * dx + dy * dy <= 9.0f) return true;
  }
  return false;
}

void Tracker::predict(std::uint64_t seq, Predictions& out) const {
  out.for_seq = seq;
  out.count = std::uint32_t(count_);
  for (std::size_t i = 0; i < count_; ++i) {
    const Track& t = tracks_[i];
    out.points[i] = {t.predict_x(seq), t.predict_y(seq), std::int16_t(t.signal), t.id, t.vx, t.vy};
  }
}

}  // namespace uvdar::pipeline
