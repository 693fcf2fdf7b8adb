#pragma once
// Blink tracker: follows each bright point from frame to frame, keeps its bit history by
// trigger sequence number and decodes its signal ID.
//
// - Time is the trigger sequence (frames), never wall-clock seconds: the motion model is
//   constant velocity in pixels per frame.
// - Association is a global minimum-cost assignment (Hungarian) with a gate, not a
//   first-come greedy search; a track may also be left unmatched at the cost of its gate.
// - A frame that never arrived (missed trigger, dropped or broken frame) is an erasure in
//   every history: the sequence number jumps and the histories advance by the jump. The bit
//   train can never shift (UVDAR's AMI shifted it).
//
// Thread-bound: one tracker per camera, used by that camera's tracker thread.
#include <array>
#include <cstdint>
#include <span>

#include "pipeline/assignment.hpp"
#include "pipeline/blink_decoder.hpp"
#include "pipeline/detections.hpp"

namespace uvdar::pipeline {

inline constexpr std::size_t kMaxTracks = 128;

struct TrackerParams {
  float gate_px = 3;          // association radius around the prediction
  float gate_growth_px = 1;   // added per consecutive frame without a detection
  int max_missed = 10;        // a track dies after more consecutive frames without one
  float position_gain = 0.7f; // alpha of the alpha-beta filter
  float velocity_gain = 0.3f; // beta
  int hold_frames = -1;       // keep a decoded ID while the history still fits it; -1 = L
  // A new ID is reported once the track's samples have followed one code, at a phase
  // advancing with the trigger, for long enough that a random bit train (a glint's flicker,
  // noise, a halo) would do so with at most this probability: with P different L-sample
  // windows in the book, n consistent samples happen by chance with probability P / 2^n, so
  // n = ceil(log2(P / id_false_alarm)) samples (erasures do not count). The L12 book shows
  // P = 108 windows: 17 samples at 1e-3, i.e. L + 5 frames when none is lost.
  float id_false_alarm = 1e-3f;
  int confirm_frames_noisy = 15;  // consistent decodes after noisy_frames unexplained frames (2L + 2 in all)
  int noisy_frames = 24;      // frames of blinking that fit no code before a track is noisy
  int noisy_memory_frames = 1800;  // how long a noisy place is remembered (30 s at 60 Hz)
  int hold_mismatches = 1;    // extra wrong bits a held ID tolerates (besides one slipped bit)
  float merge_px = 2.0f;      // two tracks closer than this follow one LED: merge them
  // A point much dimmer than a track's usual ON level is not that LED lit (a dim LED behind
  // it, a reflection): it neither counts as ON for the track nor starts a track beside it.
  float min_level_ratio = 0.35f;
  // Soft bits (local mode): a track's bit is decided from its probe (the light measured at
  // its prediction, detected or not) against its own ON and OFF levels, so two LEDs whose
  // spots overlap, or one too dim to pass the detector, still give their own codes.
  bool soft_bits = false;
  float soft_snr = 4.0f;      // ON needs the probe this many noise sigmas above background
  // Soft bits: a probe whose light is between these shares of the way from the track's OFF
  // to its ON level is unsure (the exposure straddled a bit boundary of a drifting
  // transmitter clock, or half the spot fell outside the prediction). The bit still counts
  // for decoding; holding an ID through a slipped bit ignores it.
  float unsure_low = 0.2f, unsure_high = 0.75f;
  float echo_px = 6.0f;       // soft bits: tracks this close with identical bits are one LED
  // Soft bits: a new ID needs the track's ON and OFF levels this many noise sigmas apart. A
  // blinking LED shows two levels; a steady source near the threshold (a hot pixel, a
  // texture peak, noise) shows one, and splitting one Gaussian at a threshold separates the
  // two halves' means by at most 1.6 sigma (2 x 0.8), so such a track never gets here.
  float min_contrast_snr = 4.0f;
};

struct Track {
  std::uint32_t id = 0;
  float x = 0, y = 0;           // filtered position at last_seen_seq
  float vx = 0, vy = 0;         // px per frame
  float mx = 0, my = 0;         // last measured centroid
  std::uint64_t born_seq = 0, last_seen_seq = 0;
  std::uint32_t missed = 0;     // consecutive frames without a detection
  BitHistory history;
  std::uint16_t peak = 0;
  float on_level = 0;           // running mean of the peak when detected
  float on_amp = 0, off_amp = 0; // soft bits: running probe amplitude when ON / OFF
  bool amp_known = false;       // on_amp has been measured
  bool off_known = false;       // off_amp has been measured
  float noise_level = 0;        // soft bits: running mean of the probe's noise sigma
  float probe_amplitude = 0, probe_noise = 0;  // this frame's probe (0, 0 = none)
  bool detected = false;        // matched in the newest frame
  Decision decision;            // this frame's decode
  int signal = -1;              // ID (decoded, or held)
  bool dark_where_lit = false;  // soft bits: held, but its LED is missing (see decode())
  [[nodiscard]] int reported_signal() const { return dark_where_lit ? -1 : signal; }
  float confidence = 0;
  std::uint64_t signal_seen_seq = 0;  // newest frame whose decode gave `signal`
  std::uint64_t first_id_seq = 0;     // first frame with a decoded ID (0 = never)
  int candidate_signal = -1, candidate_shift = 0, candidate_count = 0;  // confirmation
  std::uint64_t candidate_since = 0;  // the frame of the run's first consistent decode
  int unexplained = 0;          // decodable windows that fit no code (a glint's flicker)
  std::uint64_t candidate_seq = 0;
  // Our message framing (docs/com.md): this LED interleaves data periods with its code, and
  // the samples of its data periods are erasures for the ID decoder. Set by the message
  // receiver (Tracker::set_interleaved) only after a frame of ours passed its CRC, so a LED
  // that only blinks its code is decoded exactly as before.
  std::uint64_t interleave_anchor = 0;  // seq of the last sample of an ID period (0 = none)
  std::uint64_t interleave_until = 0;   // masking ends after this seq

  [[nodiscard]] float predict_x(std::uint64_t seq) const { return x + vx * float(seq - last_seen_seq); }
  [[nodiscard]] float predict_y(std::uint64_t seq) const { return y + vy * float(seq - last_seen_seq); }
};

// Predicted positions for the next frame, for the adaptive detector (through the
// PredictionFeed, which moves them to a later frame along vx, vy when frames lie between).
struct PredictedPoint {
  float x, y;
  std::int16_t signal;
  std::uint32_t track_id;
  float vx = 0, vy = 0;  // pixels per frame
};
struct Predictions {
  std::uint64_t for_seq = 0;  // the frame these positions are for
  std::uint32_t count = 0;
  std::array<PredictedPoint, kMaxTracks> points{};
};

class Tracker {
 public:
  Tracker(const CodeBook& book, TrackerParams params, DecoderParams decoder);

  // Feeds the detections of frame `seq`. Sequence numbers must increase; a jump of k means
  // k-1 frames are missing and become erasures.
  // `probes` (soft bits): the light at each track's prediction, in track order.
  void update(std::uint64_t seq, std::span<const DetectedPoint> points, std::span<const Probe> probes = {});
  [[nodiscard]] std::span<const Track> tracks() const { return {tracks_.data(), count_}; }
  void predict(std::uint64_t seq, Predictions& out) const;
  [[nodiscard]] std::uint64_t tracks_started() const { return next_id_ - 1; }
  [[nodiscard]] std::uint64_t tracks_refused() const { return refused_; }
  [[nodiscard]] const BlinkDecoder& decoder() const { return decoder_; }
  // Consistent samples a new ID needs (from id_false_alarm and the book).
  [[nodiscard]] int confirm_samples() const { return confirm_samples_; }
  // Our framing: track `track_id` sends data periods between its code periods; one of its
  // ID periods ended with the sample of `anchor_seq` (the next ones every 2L frames). Its
  // data periods are erasures for the ID decoder until `until_seq`. The tracker follows a
  // drifting transmitter's slips (anchor +-1 when only that decodes). Unknown ids: ignored.
  void set_interleaved(std::uint32_t track_id, std::uint64_t anchor_seq, std::uint64_t until_seq);

 private:
  void decode(Track& t, std::uint64_t seq);
  [[nodiscard]] BitHistory masked(const Track& t, std::uint64_t seq, std::uint64_t anchor) const;
  void merge_duplicates(std::uint64_t seq);
  static bool distinct_leds(const Track& a, const Track& b);
  static bool same_bits(const Track& a, const Track& b);
  bool brightest_continuing_near(const Track& a, const Track& b, std::uint64_t seq, float reach) const;
  void remember_if_noisy(const Track& t, std::uint64_t seq);
  [[nodiscard]] bool noisy_place(float x, float y, std::uint64_t seq) const;
  struct NoisyPlace {
    float x = 0, y = 0;
    std::uint64_t seq = 0;
  };
  std::array<NoisyPlace, 32> noisy_{};
  // Our framing: data-period samples (bit i = age i) for each offset (seq - anchor) mod 2L.
  std::array<std::uint64_t, 128> data_masks_{};
  std::size_t noisy_next_ = 0;

  int confirm_samples_ = 1;
  TrackerParams params_;
  BlinkDecoder decoder_;
  AssignmentSolver solver_;
  std::array<Track, kMaxTracks> tracks_{};
  std::size_t count_ = 0;
  std::array<bool, kMaxPointsPerFrame> point_used_{};
  std::array<std::int8_t, kMaxTracks> probe_bit_{};  // per track this frame: -1 none, 0 off, 1 on
  std::array<bool, kMaxTracks> probe_fix_{};         // the probe's position is good enough to use
  std::array<bool, kMaxTracks> probe_unsure_{};      // its light was between the track's levels
  std::array<float, kMaxTracks> probe_x_{}, probe_y_{};
  std::uint32_t next_id_ = 1;
  std::uint64_t last_seq_ = 0;
  bool started_ = false;
  std::uint64_t refused_ = 0;  // new points that found no free track slot
};

}  // namespace uvdar::pipeline
