#pragma once
// Message receiver: decodes the data frames the LEDs carry (docs/com.md), beside the IDs,
// from the same per-frame samples the tracker keeps, per target. Runs on the tracker thread
// right after Tracker::update; allocates nothing, takes no lock.
//
// - UVDAR's framing: a talking UVDAR drone stops its ID sequences, so its LEDs have no ID.
//   Tracks (but those known to interleave ours) closer than `group_radius_px` (single
//   linkage) are one drone; all
//   its LEDs carry the same stream, so their samples are combined (a weighted vote). Runs of equal samples become bits at
//   `uvdar_frames_per_bit` (UVDAR: 60 fps / 20 bit/s = 3); a run of 4-7 ones is the
//   separator; the bits between two separators are checked by com::uvdar_decode.
//   (Each LED's sample is the tracker's own bit for it; unsure ones weigh a quarter.)
// - Ours: the LEDs keep their ID codes and interleave data periods (one code period of
//   data after each code period). A target's LEDs are its confirmed IDs' tracks
//   (signal / ids_per_target), or tracks whose code ended a period twice 2L apart. The end
//   of an ID period is where such a track's code decodes at its last position; then the
//   schedule goes on every 2L frames, and the data periods' pilots move it by a frame when a
//   drifting clock slips. The data periods of all the target's LEDs are combined, and each
//   period end tries every frame length ending there (sync, length, CRC-16), read straight
//   or, where the pilots show one, across a clock slip inside a period. A sample whose
//   exposure straddled a bit boundary (the tracker marks it unsure, or the LEDs disagree)
//   may read as the wrong bit: a reading that fails is tried with its unsure bits (up to
//   kMaxFlipped) the other way, through the CRC's linearity (com::ours_flips_passing), and
//   a reading as it is wins over one with flips. After a frame
//   passes, the target's tracks are marked on the tracker (Tracker::set_interleaved): their
//   data periods become erasures for the ID decoder, so identity never stops.
#include <array>
#include <cstdint>

#include "pipeline/com_framing.hpp"
#include "pipeline/tracker.hpp"

namespace uvdar::pipeline {

struct ComParams {
  bool enabled = true;
  double uvdar_frames_per_bit = 3.0;  // camera frame rate / UVDAR's bit rate (60 / 20)
  float group_radius_px = 20;         // UVDAR framing: LEDs without an ID this close are one drone
  int ids_per_target = 4;             // ours: target = signal / ids_per_target
  int interleave_hold_frames = 600;   // ours: a valid frame marks the target's tracks this long
};

enum class Framing : std::uint8_t { kUvdar = 0, kOurs = 1 };

// One message decoded in this frame: the hook for a protocol block (docs/com.md).
struct DecodedMessage {
  Framing framing = Framing::kUvdar;
  std::int16_t target = -1;      // from the LEDs' IDs (signal / ids_per_target); -1 unknown
  std::uint16_t sender = 0;      // UVDAR: uav_id mod 4 (2 bits on air); ours: the 16-bit id
  com::UvdarMessage uvdar;       // framing == kUvdar
  com::OursMessage ours;         // framing == kOurs
  std::uint64_t seq = 0;         // the frame whose sample completed it
  std::uint32_t track_id = 0;    // one track (LED) that carried it
  std::uint8_t leds = 0;         // how many tracks' samples were combined
  float x = 0, y = 0;            // mean image position of those tracks
};

inline constexpr std::size_t kMaxMessagesPerFrame = 16;
struct FrameMessages {
  std::uint32_t count = 0;
  std::uint64_t dropped = 0;     // decoded this frame beyond kMaxMessagesPerFrame
  std::array<DecodedMessage, kMaxMessagesPerFrame> items{};
};

// Counters for the bench and the status (monotonic, this receiver's thread only).
struct ComCounters {
  std::uint64_t uvdar_candidates = 0, uvdar_accepted = 0;  // bit runs between separators, checks passed
  std::uint64_t ours_periods = 0, ours_periods_bad = 0;    // data periods seen, pilots wrong or erased
  std::uint64_t ours_accepted = 0;
  std::uint64_t ours_accepted_slipped = 0;  // of them, read across one clock slip inside a data period
  std::uint64_t ours_accepted_flipped = 0;  // of them, with an unsure bit read the other way
  // Readings of ours that reached the sync and CRC check: each passes by chance once in 2^24,
  // so readings / 2^24 bounds the false frames to expect.
  std::uint64_t ours_readings = 0;
};

class MessageReceiver {
 public:
  MessageReceiver(int code_length, ComParams params);
  // Reads frame `seq`'s samples from the tracker (after its update), writes the messages
  // completed in this frame to `out` (count reset first).
  void update(std::uint64_t seq, Tracker& tracker, FrameMessages& out);
  [[nodiscard]] const ComCounters& counters() const { return counters_; }
  [[nodiscard]] const ComParams& params() const { return params_; }

 private:
  static constexpr std::size_t kMaxMembers = 8;
  static constexpr std::size_t kMaxUvdarGroups = 32;
  static constexpr std::size_t kMaxTargets = 64;
  static constexpr std::size_t kMaxRuns = 40;
  static constexpr std::size_t kPeriodRing = 16;
  static constexpr int kMaxL = 60;  // phases 0 .. L + 1 fit the 64-bit erasure mask
  // Unsure bits a frame reading tries both ways: 2^6 readings, each passing the sync byte and
  // the CRC by chance once in 2^24.
  static constexpr std::size_t kMaxFlipped = 6;

  struct Members {
    std::array<std::uint32_t, kMaxMembers> ids{};
    std::uint8_t n = 0;
    bool has(std::uint32_t id) const {
      for (std::uint8_t i = 0; i < n; ++i)
        if (ids[i] == id) return true;
      return false;
    }
    void add(std::uint32_t id) {
      if (!has(id) && n < kMaxMembers) ids[n++] = id;
    }
  };
  struct UvdarGroup {
    bool used = false;
    Members members;
    std::uint64_t last_seq = 0;         // the last frame it was updated in
    std::uint64_t last_sample_seq = 0;  // the last frame it had a sample for
    int level = -1;                  // current run's level (-1: none yet)
    std::uint32_t run_frames = 0;
    std::uint32_t run_extra = 0;     // frames of a short gap before the run: its or the last run's
    bool run_gap = false;            // a longer gap in or at the edge of the current run
    bool started = false;            // a separator has been seen: bits are being collected
    std::array<std::uint8_t, 64> bits{};
    int nbits = 0;
  };
  struct OursTarget {
    Members members;
    std::uint64_t anchor = 0;        // last sample of the newest ID period (0 = none)
    std::uint64_t locked_until = 0;  // a frame passed recently: anchor from the tracker's marks
    std::uint64_t last_seq = 0;
    std::array<float, kMaxL + 2> samples{};  // by phase: 0 = last code bit .. L + 1
    std::uint64_t erased = 0;        // bit i: the sample of phase i missing
    std::uint64_t unsure = 0;        // bit i: the sample of phase i was between OFF and ON
    std::array<std::uint32_t, kMaxMembers> candidate_ids{};  // LEDs whose code ended a period once
    std::array<std::uint64_t, kMaxMembers> candidate_seq{};
    std::size_t candidate_next = 0;
    int slip_vote = 0;               // the previous period's pilots sat one frame off this way
    // Recent data periods (ring): each one's samples by phase (hard bits), which of them
    // are missing, the anchor it was read against and the offset its pilots gave (valid
    // when ok: both pilots there, no data bit missing).
    std::array<std::array<std::uint8_t, kMaxL + 2>, kPeriodRing> raw{};
    std::array<std::uint64_t, kPeriodRing> raw_erased{};
    std::array<std::uint64_t, kPeriodRing> raw_unsure{};
    std::array<std::uint64_t, kPeriodRing> period_anchor{};
    std::array<std::int8_t, kPeriodRing> period_offset{};
    std::array<bool, kPeriodRing> period_ok{};
    std::uint64_t period_count = 0;
    std::uint64_t last_period_seq = 0;   // the frame the last data period ended in
    std::uint64_t accepted_through = 0;  // period_count after the last accepted frame's last period
  };
  struct Sample {
    bool known = false;
    float level = 0;   // 0 (OFF) or 1 (ON)
    float weight = 1;  // how much it counts when a target's LEDs are combined
    bool unsure = false;  // its light was between the track's OFF and ON levels
  };

  static Sample sample(const Track& t, unsigned age);
  void run_uvdar(std::uint64_t seq, Tracker& tracker, FrameMessages& out);
  void run_ours(std::uint64_t seq, Tracker& tracker, FrameMessages& out);
  void uvdar_sample(UvdarGroup& g, int hard, std::uint64_t seq, const Track& any, float x, float y, int leds,
                    FrameMessages& out);
  // A run of `level` has ended, of frames_lo .. frames_hi frames (a short gap at its edges).
  void uvdar_run_done(UvdarGroup& g, int level, std::uint32_t frames_lo, std::uint32_t frames_hi, bool gap,
                      std::uint64_t seq, const Track& any, float x, float y, int leds, std::int16_t target,
                      FrameMessages& out);
  void ours_period_done(OursTarget& s, int target, std::uint64_t seq, Tracker& tracker, FrameMessages& out);
  // Tries the frames of every length whose last data period is `back` periods before the
  // newest, straight or across one clock slip; true if one was accepted (and emitted).
  bool ours_try_frames(OursTarget& s, int target, std::uint64_t back, std::uint64_t seq, Tracker& tracker,
                       FrameMessages& out);
  static std::int64_t period_start(const OursTarget& s, std::uint64_t i);  // ring period i
  // The data bits of one period read from unsure samples: their indices in the frame's bits.
  struct UnsureBits {
    std::array<std::uint16_t, kMaxFlipped> at{};
    int n = 0;  // may exceed at.size(): then the frame's bits are only read as they are
  };
  // Ring slot `slot`'s data bits into `bits` (L - 2 of them, the first being the frame's bit
  // `first_bit`), read at offset `oa` before data position q and `ob` from q on (q = L: one
  // offset; ob = oa - 1: position q was skipped and reads `skipped`); false if a bit is
  // missing or a pilot is not lit. The bits read from unsure samples go to `unsure`.
  bool ours_read_period(const OursTarget& s, std::size_t slot, int q, int oa, int ob, std::uint8_t skipped,
                        std::uint8_t* bits, std::uint16_t first_bit, UnsureBits& unsure) const;
  static void emit(FrameMessages& out, const DecodedMessage& m);

  int L_;
  ComParams params_;
  ComCounters counters_;
  std::array<UvdarGroup, kMaxUvdarGroups> groups_{};
  std::array<OursTarget, kMaxTargets> targets_{};
  // Per-frame scratch, by track index.
  std::array<std::int16_t, kMaxTracks> cluster_{};
  std::array<Sample, kMaxTracks> samples_{};
  std::array<std::uint8_t, kMaxTracks> in_cluster_{};  // UVDAR framing: one cluster's track indices
};

}  // namespace uvdar::pipeline
