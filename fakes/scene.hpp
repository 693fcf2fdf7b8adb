#pragma once
// The scene the fake camera renders, and its ground truth. The model follows what the seed
// thesis measured (chapter 3) and what UVDAR's hardware does:
//
// - Transmitters carry UVDAR's quadrotor LED layout: an LED pair at each arm end
//   (+-0.1732, +-0.1732) m, normals along the two body axes, one signal per arm.
// - Photometry (thesis eq. 3.4): peak ~ I_max * cos(theta) / d^2 (cos^n for a variant's LED
//   lens, fakes/variant.hpp), scaled by exposure; each
//   transmitter free-runs its own bit clock (RC oscillator: ppm offset and phase), and the
//   exposure window is integrated against the LED state, so an exposure straddling a bit
//   edge gives a partial level ("edge sampling").
// - Trigger timing: nominal rate plus jitter; missed triggers and dropped frames are drawn
//   per sequence number from the seed, so every run of a scene is identical.
// Rendering (PSF, bloom, backgrounds, glints, sensor noise) is FrameRenderer's job.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "pipeline/camera_model.hpp"
#include "pipeline/code_book.hpp"
#include "pipeline/com_framing.hpp"
#include "pipeline/target_geometry.hpp"

namespace uvdar::fakes {

inline constexpr double kArmHalfSpan = 0.1732;  // m, UVDAR quadrotor LED positions
// Arm k's end sits at arm_half_span_m * (x, y) in the transmitter's body frame (FLU), with
// one LED facing along each of the two outward body axes; k is the index of arm_signals.
inline constexpr int kArmSigns[4][2] = {{1, 1}, {1, -1}, {-1, -1}, {-1, 1}};

// A keyframe of a transmitter's trajectory (camera optical frame: x right, y down, z forward).
struct Pose {
  double t_s = 0;
  Eigen::Vector3d position{0, 0, 10};
  double heading_deg = 0;  // 0: the nose points at the camera
};

// What a transmitter's LEDs send besides (ours) or instead of (UVDAR's) the ID codes
// (docs/com.md, docs/fake-camera.md). Built by make_messages(); kNone: the ID codes only.
enum class MessageFraming { kNone, kUvdar, kOurs };
struct TxMessages {
  MessageFraming framing = MessageFraming::kNone;
  double uvdar_bit_rate_hz = 20;  // UVDAR framing: the LED board's bit clock (60 / 3)
  // The bits on the air, looped: UVDAR: every frame's air bits back to back (separator
  // included), one bit per uvdar clock tick; ours: the data-period bits (pilots excluded),
  // every frame padded to whole data periods.
  std::vector<std::uint8_t> stream;
  std::vector<std::uint32_t> frame_start;  // index in `stream` where each frame begins
  std::vector<pipeline::com::UvdarMessage> uvdar;
  std::vector<pipeline::com::OursMessage> ours;
  [[nodiscard]] std::size_t frames() const { return frame_start.size(); }
};
// `count` messages from a seed: UVDAR's kinds in turn (status, one payload, two payloads)
// with random values; ours with `payload_bytes` random bytes and type = index mod 16.
// `code_length` is L (ours: L - 2 data bits a period).
TxMessages make_messages(MessageFraming framing, int count, int payload_bytes, std::uint16_t sender,
                         std::uint64_t seed, int code_length, double uvdar_bit_rate_hz = 20);
// Whether LED `signal` of a transmitter speaking our framing (`m`, whose stream may be empty:
// the code alone) is lit at its clock tick k: superframes of 2L ticks, the arm's code, then
// a data period with its two pilots (docs/com.md).
bool ours_led_bit(const pipeline::CodeBook& codes, const TxMessages& m, int signal, long long k);
// The share of an exposure from t0 to t1 (in ticks of the transmitter's clock, t1 - t0 at
// most one tick) in which that LED is lit: a mix of two bits where it straddles a tick.
double ours_lit_share(const pipeline::CodeBook& codes, const TxMessages& m, int signal, double t0, double t1);

// An interval in which a transmitter is hidden (behind a building, another drone): its LEDs
// render nothing and are out of view in the truth. At `to_s` it reappears moved by
// `shift_m` (camera frame), and stays moved. from_s == to_s: a jump with no gap.
struct Occlusion {
  double from_s = 0, to_s = 0;
  Eigen::Vector3d shift_m{0, 0, 0};
};

struct Transmitter {
  std::vector<Pose> path{Pose{}};       // linear interpolation, held after the last keyframe
  Eigen::Vector3d velocity{0, 0, 0};    // m/s, added on top of the path
  double heading_rate_deg_s = 0;
  std::vector<Occlusion> occlusions;    // in time order, not overlapping
  // Approach and retreat along the line of sight: the distance from the camera changes at
  // this rate (m/s, positive: away), bouncing between range_near_m and range_far_m.
  double range_rate_m_s = 0;
  double range_near_m = 5, range_far_m = 25;
  std::array<int, 4> arm_signals{0, 1, 2, 3};  // -1: that arm has no LEDs
  double clock_ppm = 0;                 // bit clock offset from the receiver's nominal rate
  double clock_phase_bits = 0;          // bit-clock phase at t = 0
  // The RC oscillator also wanders with temperature: the offset swings by this much
  // (ppm, sinusoidally) over this period. 0 = a constant offset.
  double clock_wander_ppm = 0;
  double clock_wander_period_s = 30;
  double brightness = 1;                // relative LED power
  // > 0: brightness is set instead so that the median integrated matched-filter SNR of the
  // transmitter's LEDs is this, whatever the variant drew (calibrate_target_snr,
  // fakes/led_snr.hpp; the sensitivity scenario).
  double target_snr = 0;
  double arm_half_span_m = kArmHalfSpan;  // LED position along each body axis (frame size)
  // Angular emission pattern: intensity ~ cos(angle)^n off the LED's normal (1: Lambertian,
  // larger: a narrower lens, smaller: a diffuser).
  double emission_exponent = 1;
  // Messages (docs/com.md): kNone = the ID codes alone. SceneModel builds `messages` from
  // these (make_messages, seeded by the scene seed and the transmitter's index).
  MessageFraming message_framing = MessageFraming::kNone;
  int message_count = 8;                // distinct messages, sent in turn, looped
  int message_payload_bytes = 4;        // ours
  std::uint16_t message_sender = 1;     // ours: 16-bit sender id; UVDAR: uav_id (mod 4 on air)
  double uvdar_bit_rate_hz = 20;        // UVDAR framing: the LED board's bit clock
  TxMessages messages;
};

// The LED layout SceneModel::leds() renders for `tx`, in the pose estimator's terms (docs/pose.md):
// an LED pair per arm with a signal, local id = signal % ids_per_target. The emission pattern
// (emission_exponent) is not part of a layout: the estimator assumes cos.
pipeline::TargetGeometry led_geometry(const Transmitter& tx, int ids_per_target);

// A specular reflection or other point-like non-LED source.
struct Glint {
  Eigen::Vector2d pixel{100, 100};
  Eigen::Vector2d velocity_px_s{0, 0};
  double peak = 200;
  double sigma_px = 0.7;
  double on_probability = 1;  // 1 = steady; below 1 it flickers at random, frame by frame
};

struct Background {
  double level = 6;                // UV-filtered sky
  double clutter_amplitude = 0;    // low-frequency clutter (terrain), grey levels
  double clutter_scale_px = 60;
  double clutter_speed_px_s = 0;   // moving clutter drifts sideways
  bool sun = false;
  Eigen::Vector2d sun_pixel{620, 70};
  double sun_radius_px = 16;       // saturated disk
  double halo_amplitude = 70;      // glare around it
  double halo_sigma_px = 45;
  // Variant backgrounds (fakes/variant.cpp), all off by default:
  double gradient_dn = 0;          // linear ramp, grey levels from one edge of the frame to the other
  double gradient_angle_deg = 0;   // direction it rises towards (0: right, 90: down)
  double texture_amplitude = 0;    // band-limited random texture (clouds, vegetation), grey levels
  double texture_scale_px = 20;
  bool horizon = false;            // ground below a (tilted) horizon line, sky above
  double horizon_row_fraction = 0.5;  // where the line crosses the frame's centre column
  double horizon_tilt_deg = 0;
  double ground_level = 20;        // added below the line, grey levels
  double ground_texture = 0;       // texture amplitude on the ground only
};

// Point-spread function families (fakes/psf.hpp says what each stands for).
enum class PsfKind { kGaussian, kDefocusDisc, kComatic, kHalo };

struct Sensor {
  double read_noise = 1.2;         // grey levels, sigma
  double shot_gain = 0.08;         // grey levels^2 of variance per grey level of signal
  double row_noise = 0.4;          // sigma of a per-row offset, new each frame
  double fixed_pattern = 0.8;      // sigma of a per-pixel offset, fixed for the camera
  double psf_sigma_px = 0.8;       // optics + pixel
  double bloom_fraction = 0.01;    // halo amplitude relative to the core (near LEDs look large)
  double bloom_sigma_px = 2.5;
  // Variant optics and sensor (fakes/variant.cpp); the defaults are the nominal camera.
  PsfKind psf = PsfKind::kGaussian;
  double psf_disc_radius_px = 1.5;  // kDefocusDisc
  double psf_coma = 0;              // kComatic: radial stretch at the frame corner (1 = twice as wide)
  double psf_coma_tail_px = 0;      // kComatic: how far out the comet tail sits at the corner
  double psf_gain = 1;              // keeps the 3x3 window at an LED what the thesis measured
  double column_noise = 0;          // sigma of a per-column offset, fixed for the camera
  double hot_pixel_fraction = 0;    // share of pixels with a large fixed dark signal
  double hot_pixel_peak = 60;       // their mean excess, grey levels
};

struct Timing {
  double frame_rate_hz = 60;       // trigger rate = nominal bit rate
  double exposure_us = 1000;
  double exposure_delay_us = 0;    // trigger edge to start of exposure
  double trigger_jitter_us = 0;    // sigma
  double missed_trigger_probability = 0;
  double frame_drop_probability = 0;
};

struct Scene {
  std::vector<Transmitter> transmitters;
  std::vector<Glint> glints;
  Background background;
  Sensor sensor;
  Timing timing;
  // Peak level above background of one LED facing the camera at 1 m with 1000 us exposure,
  // centred on a pixel. Calibrated against the thesis (docs/fake-camera.md).
  double peak_at_1m = 24'000;
  std::uint32_t seed = 1;
  // The receiver yaws (turns right, about the camera's down axis) at this rate: the whole
  // scene turns the other way around the camera, every target sweeping across the image.
  double receiver_yaw_rate_deg_s = 0;
};

// The demo: two transmitters facing the camera, about 6 m and 11 m away, slowly moving.
Scene builtin_scene();

struct LedTruth {
  int signal = -1;
  int transmitter = -1;
  int arm = -1;
  double on_fraction = 0;          // share of the exposure the LED was lit
  bool on = false;                 // on_fraction >= 0.5
  double facing = 0;               // sum of cos(angle) of the arm's LEDs towards the camera
  double peak = 0;                 // expected peak above background when fully lit
  double distance = 0;             // m
  Eigen::Vector3d position{0, 0, 0};
  Eigen::Vector3d bearing{0, 0, 1};
  Eigen::Vector2d pixel{0, 0};
  bool in_image = false;           // false while occluded
  bool occluded = false;           // hidden (Transmitter::occlusions): renders nothing
  // Geometrically visible: in the image and facing the camera at all.
  [[nodiscard]] bool visible() const { return in_image && facing > 0.05; }
};

// Deterministic per-(seed, stream, index) randomness, so truth and rendering need no state.
double hash_uniform(std::uint64_t seed, std::uint64_t stream, std::uint64_t index);
double hash_gaussian(std::uint64_t seed, std::uint64_t stream, std::uint64_t index);

class SceneModel {
 public:
  SceneModel(Scene scene, pipeline::CodeBook codes, std::shared_ptr<const pipeline::CameraModel> model);

  // Every arm end of every transmitter for trigger `seq`; `out` is reused (no allocation
  // once it has grown).
  void leds(std::uint64_t seq, std::vector<LedTruth>& out) const;
  // Trigger time of `seq` (s, with jitter) and whether that trigger or frame is lost.
  [[nodiscard]] double trigger_time(std::uint64_t seq) const;
  [[nodiscard]] bool trigger_missed(std::uint64_t seq) const;
  [[nodiscard]] bool frame_dropped(std::uint64_t seq) const;
  // Where a transmitter is at time t, in the camera frame at t (the receiver's yaw included).
  [[nodiscard]] Pose pose(const Transmitter& tx, double t) const;
  [[nodiscard]] static bool occluded(const Transmitter& tx, double t);
  // Message truth: how far the transmitter's message stream has got at time t, in stream
  // bits (UVDAR: its own bit clock; ours: the data bits of the data periods completed).
  [[nodiscard]] double message_bit_position(const Transmitter& tx, double t) const;

  [[nodiscard]] const Scene& scene() const { return scene_; }
  [[nodiscard]] const pipeline::CameraModel& model() const { return *model_; }
  [[nodiscard]] std::shared_ptr<const pipeline::CameraModel> model_ptr() const { return model_; }
  [[nodiscard]] const pipeline::CodeBook& codes() const { return codes_; }

 private:
  // Where the transmitter's free-running bit clock is at time t, in bits (`rate_hz`: its
  // nominal rate; the ID codes' is the frame rate).
  double bit_position(const Transmitter& tx, double t) const;
  double bit_position(const Transmitter& tx, double t, double rate_hz) const;
  // Whether the LED of `signal` is lit during bit k of its clock (messages included).
  bool led_bit(const Transmitter& tx, int signal, long long k) const;

  double on_fraction(const Transmitter& tx, int signal, double t0, double duration) const;
  Scene scene_;
  pipeline::CodeBook codes_;
  std::shared_ptr<const pipeline::CameraModel> model_;
};

}  // namespace uvdar::fakes
