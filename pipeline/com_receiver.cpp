#include "pipeline/com_receiver.hpp"

#include <algorithm>
#include <cmath>

namespace uvdar::pipeline {

MessageReceiver::MessageReceiver(int code_length, ComParams params) : L_(code_length), params_(params) {
  if (!(params_.uvdar_frames_per_bit > 0.5)) params_.uvdar_frames_per_bit = 3.0;
}

void MessageReceiver::emit(FrameMessages& out, const DecodedMessage& m) {
  if (out.count >= kMaxMessagesPerFrame) {
    ++out.dropped;
    return;
  }
  out.items[out.count++] = m;
}

// A track's sample `age` frames back (0 = the newest): the tracker's own bit (in local mode
// decided from its probe against the track's own OFF and ON light, the decision its IDs are
// decoded from). A sample whose light was between the levels (the exposure straddled a bit
// edge) weighs less.
MessageReceiver::Sample MessageReceiver::sample(const Track& t, unsigned age) {
  const std::uint64_t bit = std::uint64_t(1) << age;
  Sample s;
  s.known = (t.history.known & bit) != 0;
  if (!s.known) return s;
  s.level = (t.history.value & bit) ? 1.0f : 0.0f;
  s.unsure = (t.history.unsure & bit) != 0;
  s.weight = s.unsure ? 0.25f : 1.0f;
  return s;
}

void MessageReceiver::update(std::uint64_t seq, Tracker& tracker, FrameMessages& out) {
  out.count = 0;
  out.dropped = 0;
  if (!params_.enabled) return;
  const auto tracks = tracker.tracks();
  for (std::size_t i = 0; i < tracks.size(); ++i) samples_[i] = sample(tracks[i], 0);
  run_uvdar(seq, tracker, out);
  if (L_ >= 4 && L_ <= kMaxL) run_ours(seq, tracker, out);
}

// ---- UVDAR's framing -------------------------------------------------------------------

void MessageReceiver::run_uvdar(std::uint64_t seq, Tracker& tracker, FrameMessages& out) {
  const auto tracks = tracker.tracks();
  const std::size_t n = tracks.size();
  // Single-linkage clusters of the tracks without an ID (union-find in cluster_).
  // Every track but those known to interleave our data periods: a talking UVDAR drone's
  // LEDs blink no code, yet their bits now and then fit one (a false ID must not split the
  // drone).
  for (std::size_t i = 0; i < n; ++i)
    cluster_[i] = tracks[i].interleave_until >= seq ? std::int16_t(-1) : std::int16_t(i);
  auto root = [&](std::int16_t i) {
    while (cluster_[std::size_t(i)] != i) i = cluster_[std::size_t(i)] = cluster_[std::size_t(cluster_[std::size_t(i)])];
    return i;
  };
  const float r2 = params_.group_radius_px * params_.group_radius_px;
  for (std::size_t i = 0; i < n; ++i) {
    if (cluster_[i] < 0) continue;
    for (std::size_t j = i + 1; j < n; ++j) {
      if (cluster_[j] < 0) continue;
      const float dx = tracks[i].x - tracks[j].x, dy = tracks[i].y - tracks[j].y;
      if (dx * dx + dy * dy > r2) continue;
      const std::int16_t a = root(std::int16_t(i)), b = root(std::int16_t(j));
      if (a != b) cluster_[std::size_t(std::max(a, b))] = std::min(a, b);
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (cluster_[i] != std::int16_t(i)) continue;  // each cluster once, at its oldest track
    std::size_t nc = 0;
    float x = 0, y = 0;
    for (std::size_t j = i; j < n; ++j) {
      if (cluster_[j] < 0 || root(std::int16_t(j)) != std::int16_t(i)) continue;
      in_cluster_[nc++] = std::uint8_t(j);
      x += tracks[j].x;
      y += tracks[j].y;
    }
    x /= float(nc);
    y /= float(nc);
    // Its group: the one (not yet updated in this frame) that holds most of its tracks, and
    // of those the one with fewest tracks elsewhere; else a free one. The oldest track alone
    // is not enough: a light that joins a drone's cluster for a while (a glint, another
    // drone passing) would take the drone's group with it, and the drone's frames with it.
    UvdarGroup* g = nullptr;
    int best = 0, best_elsewhere = 0;
    for (UvdarGroup& cand : groups_) {
      if (!cand.used || cand.last_seq == seq) continue;
      int shared = 0;
      for (std::size_t c = 0; c < nc; ++c) shared += cand.members.has(tracks[in_cluster_[c]].id) ? 1 : 0;
      const int elsewhere = int(cand.members.n) - shared;
      if (shared > best || (shared == best && shared > 0 && elsewhere < best_elsewhere)) {
        g = &cand;
        best = shared;
        best_elsewhere = elsewhere;
      }
    }
    if (!g) {
      for (UvdarGroup& cand : groups_)
        if (!cand.used) {
          cand = UvdarGroup{};
          cand.used = true;
          g = &cand;
          break;
        }
      if (!g) continue;  // more drones than groups: this one waits for a free group
    }
    Members m;
    for (std::size_t c = 0; c < nc; ++c) m.add(tracks[in_cluster_[c]].id);
    g->members = m;
    // Frames since this group was last updated in which the receiver saw its tracks but not
    // as this group (another cluster took them for a while): their samples are in the
    // tracks' histories, read them in order. A frame no track has a sample for (a lost
    // camera frame: the tracker's histories advance past it) is an erasure for uvdar_sample.
    const std::uint64_t from = g->last_seq != 0 && seq - g->last_seq < 64 ? g->last_seq + 1 : seq;
    g->last_seq = seq;
    for (std::uint64_t f = from; f <= seq; ++f) {
      float sum = 0, weight = 0;
      for (std::size_t c = 0; c < nc; ++c) {
        const Sample smp = sample(tracks[in_cluster_[c]], unsigned(seq - f));
        if (!smp.known) continue;
        sum += smp.weight * smp.level;
        weight += smp.weight;
      }
      if (weight > 0)
        uvdar_sample(*g, sum / weight >= 0.5f ? 1 : 0, f, tracks[i], x, y, int(nc), out);
    }
  }
  for (UvdarGroup& g : groups_)
    if (g.used && g.last_seq + 30 < seq) g.used = false;
}

// One frame's sample of the group (frames without one before it are erasures).
// The framing has only a parity bit, so a run whose length is a guess must not decode (lost
// camera frames under load turned into wrong messages, DaemonMessages beside stress-ng).
// Fewer than half a bit's frames hide no whole bit, so at most one edge: with the level the
// same on both sides they continue the run; at a level change the edge is somewhere in them,
// and each of the two runs may or may not own them (uvdar_run_done decodes a run only if
// every such length gives the same bits). A longer gap breaks the runs it touches, and a
// broken run abandons the frame in progress.
void MessageReceiver::uvdar_sample(UvdarGroup& g, int hard, std::uint64_t seq, const Track& any, float x, float y,
                                   int leds, FrameMessages& out) {
  const std::uint32_t missed =
      g.last_sample_seq != 0 && seq > g.last_sample_seq + 1 ? std::uint32_t(seq - g.last_sample_seq - 1) : 0;
  g.last_sample_seq = seq;
  const bool short_gap = 2.0 * double(missed) < params_.uvdar_frames_per_bit;
  if (g.level == hard) {
    g.run_frames += 1 + missed;
    if (!short_gap) g.run_gap = true;
    return;
  }
  if (g.level >= 0)
    uvdar_run_done(g, g.level, g.run_frames, g.run_frames + g.run_extra + missed, g.run_gap || !short_gap, seq, any,
                   x, y, leds, -1, out);
  g.level = hard;
  g.run_frames = 1;
  g.run_extra = missed;
  g.run_gap = !short_gap;
}

void MessageReceiver::uvdar_run_done(UvdarGroup& g, int level, std::uint32_t frames_lo, std::uint32_t frames_hi,
                                     bool gap, std::uint64_t seq, const Track& any, float x, float y, int leds,
                                     std::int16_t target, FrameMessages& out) {
  auto bits_of = [&](std::uint32_t frames) {
    return std::max(1, int(std::lround(double(frames) / params_.uvdar_frames_per_bit)));
  };
  const int k = bits_of(frames_lo), k_hi = bits_of(frames_hi);
  // Its length is unknown (a long gap), or the frames of a short gap at its edge could
  // change its bit count: neither a bit count nor a sure separator. Wait for the next
  // separator seen whole. (A separator's or a steady light's exact count does not matter.)
  const bool sure_kind = level == 1 && k >= 4 && (k_hi <= 7 || k > 7);
  if (gap || (k != k_hi && !sure_kind)) {
    g.started = false;
    g.nbits = 0;
    return;
  }
  if (level == 1 && k >= 4) {
    // A separator (5 ones; stuffing keeps every other run at 3 or less). The bits before it,
    // from a start '0' through the stop '0', are one frame.
    if (g.started && k <= 7 && g.nbits >= 4 && g.bits[std::size_t(g.nbits - 1)] == 0) {
      ++counters_.uvdar_candidates;
      com::UvdarMessage msg;
      if (com::uvdar_decode({g.bits.data(), std::size_t(g.nbits - 1)}, msg)) {
        ++counters_.uvdar_accepted;
        DecodedMessage d;
        d.framing = Framing::kUvdar;
        d.target = target;
        d.sender = msg.uav_id;
        d.uvdar = msg;
        d.seq = seq;
        d.track_id = any.id;
        d.leds = std::uint8_t(std::min(leds, 255));
        d.x = x;
        d.y = y;
        emit(out, d);
      }
    }
    g.started = k <= 7;  // a longer ON run is a steady light, not a separator
    g.nbits = 0;
    return;
  }
  if (!g.started) return;
  if ((level == 0 && k > 3) || g.nbits + k > com::kUvdarMaxAirBits + 1) {
    g.started = false;  // no UVDAR frame has this run: wait for the next separator
    g.nbits = 0;
    return;
  }
  for (int i = 0; i < k; ++i) g.bits[std::size_t(g.nbits++)] = std::uint8_t(level);
}

// ---- Our framing -----------------------------------------------------------------------

void MessageReceiver::run_ours(std::uint64_t seq, Tracker& tracker, FrameMessages& out) {
  const auto tracks = tracker.tracks();
  const std::size_t n = tracks.size();
  const int ipt = std::max(1, params_.ids_per_target);
  auto target_of = [&](const Track& t) {
    const int s = t.signal >= 0 ? t.signal : t.decision.signal;
    return s >= 0 ? s / ipt : -1;
  };
  auto index_of = [&](std::uint32_t id) -> long {  // tracks are kept in order of their ids
    std::size_t lo = 0, hi = n;
    while (lo < hi) {
      const std::size_t mid = (lo + hi) / 2;
      if (tracks[mid].id < id) lo = mid + 1;
      else hi = mid;
    }
    return lo < n && tracks[lo].id == id ? long(lo) : -1;
  };
  // A target's LEDs: tracks with a confirmed ID of it (a single decode may be noise that
  // happens to fit a code, a UVDAR drone's bits for one).
  const std::uint64_t L = std::uint64_t(L_), P2 = 2 * L;
  for (std::size_t i = 0; i < n; ++i) {
    const Track& t = tracks[i];
    const int T = t.signal >= 0 ? t.signal / ipt : -1;
    if (T >= 0 && std::size_t(T) < kMaxTargets) targets_[std::size_t(T)].members.add(t.id);
    // Before its first frame a talking LED's ID is rarely confirmed (it decodes only where a
    // whole code period ends): two such ends 2L apart (or a multiple, up to 6L) make it one
    // of that target's LEDs too.
    if (t.decision.signal < 0 || t.decision.shift != L_ - 1 || t.interleave_until >= seq) continue;
    const int D = t.decision.signal / ipt;
    if (std::size_t(D) >= kMaxTargets) continue;
    OursTarget& s = targets_[std::size_t(D)];
    std::size_t slot = kMaxMembers;
    for (std::size_t c = 0; c < kMaxMembers; ++c)
      if (s.candidate_ids[c] == t.id) slot = c;
    if (slot < kMaxMembers) {
      const std::uint64_t gap = seq - s.candidate_seq[slot];
      if (gap > 0 && gap % P2 == 0 && gap <= 3 * P2) s.members.add(t.id);
    } else {
      slot = s.candidate_next++ % kMaxMembers;
      s.candidate_ids[slot] = t.id;
    }
    s.candidate_seq[slot] = seq;
  }
  for (std::size_t T = 0; T < kMaxTargets; ++T) {
    OursTarget& s = targets_[T];
    if (s.members.n == 0) continue;
    // Keep the tracks that still exist and show no other target (a talking LED's ID may be
    // unknown in its data periods until the first frame marks it).
    Members kept;
    bool event = false;
    float sum = 0, weight = 0;
    int known = 0, sure = 0;
    for (std::uint8_t k = 0; k < s.members.n; ++k) {
      const long i = index_of(s.members.ids[k]);
      if (i < 0) continue;
      const Track& t = tracks[std::size_t(i)];
      const int tt = t.signal >= 0 ? t.signal / ipt : -1;
      if (tt >= 0 && std::size_t(tt) != T) continue;
      kept.add(t.id);
      if (samples_[std::size_t(i)].known) {
        sum += samples_[std::size_t(i)].weight * samples_[std::size_t(i)].level;
        weight += samples_[std::size_t(i)].weight;
        ++known;
        if (!samples_[std::size_t(i)].unsure) ++sure;
      }
      // This frame's sample was the last of a code period (a LED already marked follows the
      // receiver's boundary instead).
      const bool marked = t.interleave_anchor != 0 && seq <= t.interleave_until && seq >= t.interleave_anchor;
      if (!marked && target_of(t) == int(T) && t.decision.shift == L_ - 1) event = true;
    }
    s.members = kept;
    if (kept.n == 0) {  // its LEDs are gone: start over (keeping the candidates)
      const auto ids = s.candidate_ids;
      const auto at = s.candidate_seq;
      const std::size_t next = s.candidate_next;
      s = OursTarget{};
      s.candidate_ids = ids;
      s.candidate_seq = at;
      s.candidate_next = next;
      continue;
    }
    const std::uint64_t old_anchor = s.anchor;
    const bool locked = s.locked_until >= seq && s.anchor != 0;
    if (!locked && event && (s.anchor == 0 || seq - s.anchor >= L + 2)) {
      s.anchor = seq;  // a code period ended here: a data period follows
    } else if (s.anchor != 0 && seq - s.anchor >= P2) {
      s.anchor += (seq - s.anchor) / P2 * P2;  // the schedule goes on (slips: the pilots move it)
    }
    if (s.anchor != old_anchor) s.erased = ~0ull;  // a new data period starts: nothing sampled yet
    // A target that passed a frame: its LEDs that joined since are marked too, and all of
    // them on the receiver's boundary (one clock drives every LED of a drone).
    if (locked) {
      // A LED whose code ended a period of this target once (and not yet twice) is taken in
      // too: the target speaks ours, so its data periods must not hide that LED's ID.
      for (std::size_t c = 0; c < kMaxMembers; ++c)
        if (s.candidate_ids[c] != 0 && seq - s.candidate_seq[c] <= 3 * P2 && index_of(s.candidate_ids[c]) >= 0)
          s.members.add(s.candidate_ids[c]);
    }
    if (locked)
      for (std::uint8_t k = 0; k < s.members.n; ++k) {
        const long i = index_of(s.members.ids[k]);
        if (i < 0) continue;
        const Track& t = tracks[std::size_t(i)];
        const bool same = t.interleave_anchor != 0 && (std::max(t.interleave_anchor, s.anchor) -
                                                       std::min(t.interleave_anchor, s.anchor)) % P2 == 0;
        if (t.interleave_until < s.locked_until || !same)
          tracker.set_interleaved(s.members.ids[k], s.anchor, s.locked_until);
      }
    if (s.anchor == 0 || seq < s.anchor) continue;
    // Samples from the last code bit (phase 0) through the first of the next code period
    // (L + 1): the data period may sit one frame either way after a clock slip.
    const std::uint64_t phase = seq - s.anchor;
    if (phase > L + 1) continue;
    const std::size_t pos = std::size_t(phase);
    if (known > 0) {
      const float level = sum / weight;
      s.samples[pos] = level;
      s.erased &= ~(1ull << pos);
      // Unsure: every LED's light was between its levels, or the LEDs disagree.
      if (sure < known || (level > 0.0f && level < 1.0f)) s.unsure |= 1ull << pos;
      else s.unsure &= ~(1ull << pos);
    } else {
      s.erased |= 1ull << pos;
    }
    // (Not again one frame after a period that moved the boundary a frame later: that is
    // the same data period, and a second record of it would break the frame it is in.)
    if (phase == L + 1 && (s.last_period_seq == 0 || seq > s.last_period_seq + L)) {
      s.last_period_seq = seq;
      ours_period_done(s, int(T), seq, tracker, out);
    }
  }
}

void MessageReceiver::ours_period_done(OursTarget& s, int target, std::uint64_t seq, Tracker& tracker,
                                       FrameMessages& out) {
  ++counters_.ours_periods;
  const std::uint64_t anchor = s.anchor;  // what this period's phases were counted from
  // Where the pilots are: at the boundary (offset 0), or one frame either way (the
  // transmitter's clock slipped a bit against the trigger). Two periods in a row one frame
  // off move the boundary, here and on the tracker.
  const auto pilots_at = [&](int o) {
    const int p0 = 1 + o, p1 = 1 + L_ / 2 + o;
    return !((s.erased >> p0) & 1u) && !((s.erased >> p1) & 1u) && s.samples[std::size_t(p0)] >= 0.5f &&
           s.samples[std::size_t(p1)] >= 0.5f;
  };
  int offset = 0;
  bool ok = pilots_at(0);
  if (ok) {
    s.slip_vote = 0;
  } else {
    const bool early = pilots_at(-1), late = pilots_at(1);
    if (early != late) {
      offset = early ? -1 : 1;
      ok = true;
      if (s.slip_vote == offset) {
        s.anchor = std::uint64_t(std::int64_t(s.anchor) + offset);
        s.slip_vote = 0;
        if (s.locked_until >= seq)
          for (std::uint8_t k = 0; k < s.members.n; ++k) tracker.set_interleaved(s.members.ids[k], s.anchor, s.locked_until);
      } else {
        s.slip_vote = offset;
      }
    }
  }
  // The data bits (and none of them erased).
  for (int d = 0; d < L_ && ok; ++d)
    if (!com::ours_is_pilot(d, L_) && ((s.erased >> (1 + d + offset)) & 1u)) ok = false;
  const std::size_t slot = std::size_t(s.period_count % kPeriodRing);
  for (int ph = 0; ph <= L_ + 1; ++ph) s.raw[slot][std::size_t(ph)] = s.samples[std::size_t(ph)] >= 0.5f ? 1 : 0;
  s.raw_erased[slot] = s.erased;
  s.raw_unsure[slot] = s.unsure & ~s.erased;
  s.period_anchor[slot] = anchor;
  s.period_offset[slot] = std::int8_t(offset);
  s.period_ok[slot] = ok;
  ++s.period_count;
  s.erased = ~0ull;
  if (!ok) {
    ++counters_.ours_periods_bad;
  } else if (s.locked_until >= seq) {
    // The pilots came: a target that passed a frame is still sending data periods (a frame a
    // clock slip broke must not cost its LEDs their IDs).
    s.locked_until = std::max(s.locked_until, seq + std::uint64_t(params_.interleave_hold_frames));
  }
  if (ours_try_frames(s, target, 0, seq, tracker, out)) return;
  // This period sits a frame off the one before: the slip may have come in that one after
  // its second pilot, where its own pilots could not show it. Its frames are tried again.
  if (ok && s.period_count >= 2) {
    const std::size_t prev = std::size_t((s.period_count - 2) % kPeriodRing);
    const std::int64_t step = period_start(s, s.period_count - 1) - period_start(s, s.period_count - 2);
    if (s.period_ok[prev] && step != 2 * L_) ours_try_frames(s, target, 1, seq, tracker, out);
  }
}

// Where period i's data began by its own pilots: the frame of its anchor plus their offset.
std::int64_t MessageReceiver::period_start(const OursTarget& s, std::uint64_t i) {
  const std::size_t slot = std::size_t(i % kPeriodRing);
  return std::int64_t(s.period_anchor[slot]) + s.period_offset[slot];
}

bool MessageReceiver::ours_read_period(const OursTarget& s, std::size_t slot, int q, int oa, int ob,
                                       std::uint8_t skipped, std::uint8_t* bits, std::uint16_t first_bit,
                                       UnsureBits& unsure) const {
  int nb = 0;
  for (int d = 0; d < L_; ++d) {
    std::uint8_t v = skipped;
    bool doubt = false;
    if (!(ob == oa - 1 && d == q)) {  // a fast clock's skipped bit has no sample of its own
      const int phase = 1 + d + (d < q ? oa : ob);
      if (phase < 0 || phase > L_ + 1 || ((s.raw_erased[slot] >> phase) & 1u)) return false;
      v = s.raw[slot][std::size_t(phase)];
      doubt = (s.raw_unsure[slot] >> phase) & 1u;
    }
    if (com::ours_is_pilot(d, L_)) {
      if (v != 1) return false;
    } else {
      if (doubt) {
        if (std::size_t(unsure.n) < unsure.at.size()) unsure.at[std::size_t(unsure.n)] = std::uint16_t(first_bit + nb);
        ++unsure.n;
      }
      bits[nb++] = v;
    }
  }
  return true;
}

// A frame is the last P data periods, whose bits pass com::ours_decode with the length P
// says. Data periods start 2L frames apart, so a frame is read along one path: its first
// period's start (within a frame of that period's anchor), then every 2L. A transmitter clock
// that drifts against the trigger slips a bit every 1/drift frames (3000 ppm: every 333; a
// frame of 7 periods takes 168), and a slip inside a frame used to cost it: the bits after
// the slip sit one frame off those before. So when no frame reads along a straight path, it
// may be read along a path with one slip, at any data position of any of its periods:
// before it the bits are read at one offset, from it on at the next. A fast clock's slip
// skips a bit (no frame saw it: both values are tried), a slow one's shows a bit twice. The
// pilots prune the paths (two per period, lit wherever the path puts them); every reading
// that passes the CRC must give the same message, or none is accepted. Each reading passes
// the sync byte and the CRC-16 by chance once in 2^24, so paths with a slip are searched
// only in a frame that shows one: a period whose pilots did not fit one offset, or two
// periods whose pilots sit other than 2L apart. A slip after the last period's second
// pilot shows only in the period after it (back = 1: that period's pilots must fit too).
bool MessageReceiver::ours_try_frames(OursTarget& s, int target, std::uint64_t back, std::uint64_t seq,
                                      Tracker& tracker, FrameMessages& out) {
  if (s.period_count <= back) return false;
  const std::uint64_t newest = s.period_count - 1 - back;  // the frame's last period
  const auto slot_of = [](std::uint64_t i) { return std::size_t(i % kPeriodRing); };
  const auto lit = [&](std::size_t sl, int phase) {
    return phase >= 0 && phase <= L_ + 1 && !((s.raw_erased[sl] >> phase) & 1u) && s.raw[sl][std::size_t(phase)] == 1;
  };
  const int per = com::ours_data_bits_per_period(L_);
  const std::int64_t P2 = 2 * std::int64_t(L_);
  std::array<std::uint8_t, kPeriodRing * kMaxL> bits{};
  std::array<UnsureBits, kPeriodRing> doubt{};  // by period of the frame
  for (int len = 0; len <= com::kOursMaxPayload; ++len) {
    const int P = com::ours_frame_periods(len, L_);
    if (std::uint64_t(P) > newest + 1 || std::uint64_t(P) + back > kPeriodRing) continue;
    const std::uint64_t first = newest + 1 - std::uint64_t(P);
    if (first < s.accepted_through) continue;  // it overlaps a frame already accepted
    // The periods read (the frame's) and checked (and the one after it, when back = 1).
    const std::uint64_t last_checked = newest + back;
    bool shows_slip = back > 0;
    for (std::uint64_t i = first; i <= last_checked && !shows_slip; ++i) {
      const std::size_t sl = slot_of(i);
      shows_slip = !s.period_ok[sl] ||
                   (i > first && s.period_ok[slot_of(i - 1)] && period_start(s, i) - period_start(s, i - 1) != P2);
    }
    bool found = false, ambiguous = false, slipped = false, flipped = false;
    com::OursMessage msg;
    // Period i's offset on the path starting at B with a slip of `delta` in period j (none:
    // delta 0), before (oa) and from (ob) the slip's data position.
    const auto offsets = [&](std::int64_t B, int delta, std::uint64_t j, std::uint64_t i, int& oa, int& ob) {
      const std::int64_t at = B + std::int64_t(i - first) * P2 - std::int64_t(s.period_anchor[slot_of(i)]);
      oa = int(std::clamp<std::int64_t>(at + (delta != 0 && i > j ? delta : 0), -3, 3));
      ob = i == j ? oa + delta : oa;
    };
    // Period i's bits along that path into its place in `bits`; false if a pilot is dark or
    // a bit missing there.
    const auto read = [&](std::int64_t B, int delta, std::uint64_t j, std::uint64_t i, int q, std::uint8_t skipped) {
      int oa = 0, ob = 0;
      offsets(B, delta, j, i, oa, ob);
      const std::size_t k = std::size_t(i - first);
      doubt[k] = UnsureBits{};
      return ours_read_period(s, slot_of(i), i == j ? q : L_, oa, ob, skipped, &bits[k * std::size_t(per)],
                              std::uint16_t(k * std::size_t(per)), doubt[k]);
    };
    // The reading as it is, failing that with some of its unsure bits (exposures that
    // straddled a bit boundary) read the other way, for a reading with at most kMaxFlipped
    // of them. A frame read as it is wins over one read with flips (the likelier reading);
    // two different frames of one kind are ambiguous.
    bool found_flipped = false, ambiguous_flipped = false, slipped_flipped = false;
    com::OursMessage msg_flipped;
    const auto keep = [](const com::OursMessage& m, bool slip, bool& f, bool& amb, com::OursMessage& kept,
                         bool& kept_slip) {
      if (!f) {
        f = true;
        kept = m;
        kept_slip = slip;
      } else if (!(m == kept)) {
        amb = true;
      }
    };
    const auto judge = [&](bool slip) {
      const std::span<const std::uint8_t> frame{bits.data(), std::size_t(P * per)};
      com::OursMessage m;
      ++counters_.ours_readings;
      if (com::ours_decode(frame, m) && m.length == len) {
        keep(m, slip, found, ambiguous, msg, slipped);
        return;
      }
      std::array<std::uint16_t, kMaxFlipped> at{};
      std::size_t n = 0;
      for (std::size_t k = 0; k < std::size_t(P); ++k) n += std::size_t(doubt[k].n);
      if (n == 0 || n > kMaxFlipped) return;
      n = 0;
      for (std::size_t k = 0; k < std::size_t(P); ++k)
        for (int u = 0; u < doubt[k].n; ++u) at[n++] = doubt[k].at[std::size_t(u)];
      counters_.ours_readings += (1u << n) - 1;
      std::array<std::uint32_t, 4> masks{};  // more than one passing way is ambiguous anyway
      const int passing = com::ours_flips_passing(frame, len, {at.data(), n}, masks);
      for (int w = 0; w < passing; ++w) {
        for (std::size_t i = 0; i < n; ++i)
          if ((masks[std::size_t(w)] >> i) & 1u) bits[at[i]] ^= 1u;
        if (com::ours_decode(frame, m) && m.length == len)
          keep(m, slip, found_flipped, ambiguous_flipped, msg_flipped, slipped_flipped);
        for (std::size_t i = 0; i < n; ++i)
          if ((masks[std::size_t(w)] >> i) & 1u) bits[at[i]] ^= 1u;
      }
    };
    const std::uint64_t none = ~std::uint64_t(0);
    const std::int64_t base = std::int64_t(s.period_anchor[slot_of(first)]);
    if (back == 0)
      for (std::int64_t B = base - 1; B <= base + 1; ++B) {
        bool all = true;
        for (std::uint64_t i = first; i <= newest && all; ++i) all = read(B, 0, none, i, L_, 0);
        if (all) judge(false);
      }
    for (std::int64_t B = base - 1; B <= base + 1 && !found && shows_slip; ++B)
      for (const int delta : {-1, 1})
        for (std::uint64_t j = first; j <= newest; ++j) {
          if (back > 0) {  // the period after the frame: its pilots where the path puts them
            int oa = 0, ob = 0;
            offsets(B, delta, j, newest + 1, oa, ob);
            if (!lit(slot_of(newest + 1), 1 + oa) || !lit(slot_of(newest + 1), 1 + L_ / 2 + oa)) continue;
          }
          // The other periods once (their pilots end most paths), then the slipped one at
          // each position. The sync byte is in the first period: a path not starting with
          // it is not a frame.
          bool fits = true;
          for (std::uint64_t i = first; i <= newest && fits; ++i) fits = i == j || read(B, delta, j, i, L_, 0);
          if (!fits) continue;
          const auto has_sync = [&] {  // unsure bits may read either way
            unsigned v = 0, doubtful = 0;
            for (int k = 0; k < 8; ++k) v = (v << 1) | bits[std::size_t(k)];
            for (int u = 0; u < doubt[0].n && std::size_t(u) < doubt[0].at.size(); ++u)
              if (doubt[0].at[std::size_t(u)] < 8) doubtful |= 0x80u >> doubt[0].at[std::size_t(u)];
            return ((v ^ com::kOursSync) & ~doubtful) == 0;
          };
          if (j != first && !has_sync()) continue;
          for (int q = 0; q < L_; ++q)
            for (std::uint8_t v = 0; v <= (delta < 0 ? 1 : 0); ++v)
              if (read(B, delta, j, j, q, v) && (j != first || has_sync())) judge(true);
        }
    if (!found && found_flipped) {
      found = true;
      ambiguous = ambiguous_flipped;
      msg = msg_flipped;
      slipped = slipped_flipped;
      flipped = true;
    }
    if (!found || ambiguous) continue;
    ++counters_.ours_accepted;
    if (slipped) ++counters_.ours_accepted_slipped;
    if (flipped) ++counters_.ours_accepted_flipped;
    s.accepted_through = newest + 1;
    DecodedMessage d;
    d.framing = Framing::kOurs;
    d.target = std::int16_t(target);
    d.sender = msg.sender;
    d.ours = msg;
    d.seq = seq;
    d.track_id = s.members.n ? s.members.ids[0] : 0;
    d.leds = s.members.n;
    const auto tracks = tracker.tracks();
    float x = 0, y = 0;
    int found_tracks = 0;
    for (const Track& t : tracks)
      if (s.members.has(t.id)) {
        x += t.x;
        y += t.y;
        ++found_tracks;
      }
    if (found_tracks) {
      d.x = x / float(found_tracks);
      d.y = y / float(found_tracks);
    }
    emit(out, d);
    // The ID period before this data period ended at the boundary: mark the LEDs so their
    // data periods are erasures for the ID decoder from now on.
    s.locked_until = seq + std::uint64_t(params_.interleave_hold_frames);
    for (std::uint8_t k = 0; k < s.members.n; ++k) tracker.set_interleaved(s.members.ids[k], s.anchor, s.locked_until);
    return true;
  }
  return false;
}

}  // namespace uvdar::pipeline
