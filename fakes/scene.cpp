#include "fakes/scene.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace uvdar::fakes {

Scene builtin_scene() {
  Scene s;
  // Both face the camera (heading 0): the two front arms are visible and well apart. Seen
  // from the side, a rear arm would sit within a pixel or two of a front one.
  Transmitter near;
  near.path = {Pose{0, {0.0, 0.3, 6.0}, 0}};
  near.velocity = {0, -0.02, 0};  // climbs slowly
  // Arms +x+y, +x-y, -x-y, -x+y carry local ids 2 0 3 1 (+4 for the far drone), as in
  // UVDAR's quadrotor layout, the daemon's default geometry: the demo's positions are then
  // those of the drones it draws. Facing the camera, each shows its front arms: 2 and 0.
  near.arm_signals = {2, 0, 3, 1};
  Transmitter far;
  far.path = {Pose{0, {1.0, -0.3, 11.0}, 0}};
  far.velocity = {-0.03, 0, 0};   // drifts slowly to the left
  far.arm_signals = {6, 4, 7, 5};
  far.clock_phase_bits = 5;
  s.transmitters = {near, far};
  return s;
}

pipeline::TargetGeometry led_geometry(const Transmitter& tx, int ids_per_target) {
  pipeline::TargetGeometry g;
  g.name = "fake transmitter";
  for (int arm = 0; arm < 4; ++arm) {
    const int signal = tx.arm_signals[std::size_t(arm)];
    if (signal < 0) continue;
    const double sx = kArmSigns[arm][0], sy = kArmSigns[arm][1];
    pipeline::LedSpec led;
    led.position = Eigen::Vector3d(sx, sy, 0) * tx.arm_half_span_m;
    led.local_id = ids_per_target > 0 ? signal % ids_per_target : signal;
    led.yaw_rad = sx > 0 ? 0 : M_PI;  // along +-x
    g.leds.push_back(led);
    led.yaw_rad = sy > 0 ? M_PI / 2 : -M_PI / 2;  // along +-y
    g.leds.push_back(led);
  }
  return g;
}

namespace {
std::uint64_t mix(std::uint64_t x) {  // splitmix64 finaliser
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}
}  // namespace

double hash_uniform(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  const std::uint64_t h = mix(mix(mix(seed) ^ stream) ^ index);
  return (double(h >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

double hash_gaussian(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  const double u1 = hash_uniform(seed, stream * 2 + 1, index), u2 = hash_uniform(seed, stream * 2 + 2, index);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * M_PI * u2);
}

TxMessages make_messages(MessageFraming framing, int count, int payload_bytes, std::uint16_t sender,
                         std::uint64_t seed, int code_length, double uvdar_bit_rate_hz) {
  namespace com = pipeline::com;
  TxMessages m;
  m.framing = framing;
  m.uvdar_bit_rate_hz = uvdar_bit_rate_hz;
  if (framing == MessageFraming::kNone) return m;
  const int per = com::ours_data_bits_per_period(code_length);
  for (int i = 0; i < count; ++i) {
    auto rnd = [&](int stream, int bits) {
      return unsigned(hash_uniform(seed, 900 + std::uint64_t(stream), std::uint64_t(i)) * double(1u << bits)) &
             ((1u << bits) - 1);
    };
    m.frame_start.push_back(std::uint32_t(m.stream.size()));
    if (framing == MessageFraming::kUvdar) {
      com::UvdarMessage u;
      u.uav_id = std::uint8_t(sender & 3u);
      u.kind = com::UvdarKind(i % 3);
      u.enable = rnd(0, 1) != 0;
      u.angle_code = std::uint8_t(rnd(1, 4));
      u.msg_type = std::uint8_t(rnd(2, 1));  // 0 velocity, 1 azimuth (UVDAR's TX sends these)
      u.value = std::uint8_t(rnd(3, 4));
      u.azimuth = std::uint8_t(rnd(4, 4));
      u.velocity = std::uint8_t(rnd(5, 4));
      m.uvdar.push_back(u);
      const com::AirBits b = com::uvdar_encode(u);
      m.stream.insert(m.stream.end(), b.bits.begin(), b.bits.begin() + b.count);
    } else {
      com::OursMessage o;
      o.sender = sender;
      o.type = std::uint8_t(i % 16);
      o.length = std::uint8_t(std::clamp(payload_bytes, 0, com::kOursMaxPayload));
      for (int k = 0; k < o.length; ++k) o.payload[std::size_t(k)] = std::uint8_t(rnd(10 + k, 8));
      m.ours.push_back(o);
      const com::OursBits b = com::ours_encode(o);
      m.stream.insert(m.stream.end(), b.bits.begin(), b.bits.begin() + b.count);
      while (m.stream.size() % std::size_t(per) != 0) m.stream.push_back(0);
    }
  }
  return m;
}

namespace {
enum Stream : std::uint64_t { kJitter = 11, kMissed = 12, kDropped = 13 };
}

SceneModel::SceneModel(Scene scene, pipeline::CodeBook codes, std::shared_ptr<const pipeline::CameraModel> model)
    : scene_(std::move(scene)), codes_(std::move(codes)), model_(std::move(model)) {
  for (std::size_t i = 0; i < scene_.transmitters.size(); ++i) {
    Transmitter& tx = scene_.transmitters[i];
    if (tx.message_framing != MessageFraming::kNone && tx.messages.framing == MessageFraming::kNone)
      tx.messages = make_messages(tx.message_framing, tx.message_count, tx.message_payload_bytes, tx.message_sender,
                                  std::uint64_t(scene_.seed) * 1009 + i, codes_.length(), tx.uvdar_bit_rate_hz);
  }
}

double SceneModel::trigger_time(std::uint64_t seq) const {
  const double t = double(seq) / scene_.timing.frame_rate_hz;
  if (scene_.timing.trigger_jitter_us <= 0) return t;
  return t + scene_.timing.trigger_jitter_us * 1e-6 * hash_gaussian(scene_.seed, kJitter, seq);
}

bool SceneModel::trigger_missed(std::uint64_t seq) const {
  return scene_.timing.missed_trigger_probability > 0 &&
         hash_uniform(scene_.seed, kMissed, seq) < scene_.timing.missed_trigger_probability;
}

bool SceneModel::frame_dropped(std::uint64_t seq) const {
  return scene_.timing.frame_drop_probability > 0 &&
         hash_uniform(scene_.seed, kDropped, seq) < scene_.timing.frame_drop_probability;
}

Pose SceneModel::pose(const Transmitter& tx, double t) const {
  Pose p = tx.path.front();
  if (t >= tx.path.back().t_s) {
    p = tx.path.back();
  } else {
    for (std::size_t i = 0; i + 1 < tx.path.size(); ++i) {
      const Pose& a = tx.path[i];
      const Pose& b = tx.path[i + 1];
      if (t < a.t_s || t >= b.t_s) continue;
      const double u = b.t_s > a.t_s ? (t - a.t_s) / (b.t_s - a.t_s) : 1.0;
      p.position = a.position + u * (b.position - a.position);
      p.heading_deg = a.heading_deg + u * (b.heading_deg - a.heading_deg);
      break;
    }
  }
  p.t_s = t;
  p.position += tx.velocity * t;
  p.heading_deg += tx.heading_rate_deg_s * t;
  for (const Occlusion& o : tx.occlusions)
    if (t >= o.to_s) p.position += o.shift_m;
  if (tx.range_rate_m_s != 0 && tx.range_far_m > tx.range_near_m) {
    // A triangle wave between the limits, starting from where the path puts it.
    const double d0 = p.position.norm();
    if (d0 > 0) {
      const double span = tx.range_far_m - tx.range_near_m;
      double m = std::fmod(d0 - tx.range_near_m + tx.range_rate_m_s * t, 2 * span);
      if (m < 0) m += 2 * span;
      p.position *= (tx.range_near_m + (m <= span ? m : 2 * span - m)) / d0;
    }
  }
  if (const double turn_deg = scene_.receiver_yaw_rate_deg_s * t; turn_deg != 0) {
    // The camera turned right by turn_deg (about its down axis): the scene turns the other
    // way around it, a point ahead moving to the left, and the heading (0: nose towards the
    // camera) grows by the same angle.
    p.position = Eigen::AngleAxisd(-turn_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()) * p.position;
    p.heading_deg += turn_deg;
  }
  return p;
}

bool SceneModel::occluded(const Transmitter& tx, double t) {
  for (const Occlusion& o : tx.occlusions)
    if (t >= o.from_s && t < o.to_s) return true;
  return false;
}

double SceneModel::bit_position(const Transmitter& tx, double t) const {
  return bit_position(tx, t, scene_.timing.frame_rate_hz);
}

double SceneModel::bit_position(const Transmitter& tx, double t, double f) const {
  // b(t) = phase + f * integral of (1 + ppm(t) * 1e-6) dt, with
  // ppm(t) = clock_ppm + clock_wander_ppm * sin(2 pi t / period).
  double b = t * (f * (1.0 + tx.clock_ppm * 1e-6)) + tx.clock_phase_bits;
  if (tx.clock_wander_ppm != 0 && tx.clock_wander_period_s > 0) {
    const double w = 2 * M_PI / tx.clock_wander_period_s;
    b += f * tx.clock_wander_ppm * 1e-6 * (1.0 - std::cos(w * t)) / w;
  }
  return b;
}

bool SceneModel::led_bit(const Transmitter& tx, int signal, long long k) const {
  const TxMessages& m = tx.messages;
  const auto mod = [](long long a, long long n) { return ((a % n) + n) % n; };
  if (m.framing == MessageFraming::kUvdar) {
    // Communication mode: every LED shows the same frame bits, looped; no ID code.
    return !m.stream.empty() && m.stream[std::size_t(mod(k, (long long)m.stream.size()))] != 0;
  }
  return ours_led_bit(codes_, m, signal, k);
}

bool ours_led_bit(const pipeline::CodeBook& codes, const TxMessages& m, int signal, long long k) {
  const int L = codes.length();
  const auto mod = [](long long a, long long n) { return ((a % n) + n) % n; };
  // Superframes of 2L bits, the arm's code then a data period with two pilots.
  const long long pos = mod(k, 2LL * L);
  if (m.stream.empty() || pos < L) return codes.code(signal)[std::size_t(mod(k, L))] != 0;
  const int d = int(pos - L);
  if (pipeline::com::ours_is_pilot(d, L)) return true;
  const int per = pipeline::com::ours_data_bits_per_period(L);
  const int before = d - (d > L / 2 ? 2 : 1);  // data bits before d in this period
  const long long superframe = (k - pos) / (2LL * L);
  return m.stream[std::size_t(mod(superframe * per + before, (long long)m.stream.size()))] != 0;
}

double ours_lit_share(const pipeline::CodeBook& codes, const TxMessages& m, int signal, double t0, double t1) {
  const long long k0 = (long long)std::floor(t0), k1 = (long long)std::floor(t1);
  const double a = ours_led_bit(codes, m, signal, k0) ? 1 : 0;
  if (k1 == k0 || t1 <= t0) return a;
  const double b = ours_led_bit(codes, m, signal, k1) ? 1 : 0;
  return (a * (double(k1) - t0) + b * (t1 - double(k1))) / (t1 - t0);
}

double SceneModel::message_bit_position(const Transmitter& tx, double t) const {
  const TxMessages& m = tx.messages;
  if (m.framing == MessageFraming::kUvdar) return bit_position(tx, t, m.uvdar_bit_rate_hz);
  // Ours: data bits sent by time t (whole data periods, counted at the end of each).
  const int L = codes_.length();
  const double b = bit_position(tx, t);
  return std::floor(b / (2.0 * L)) * pipeline::com::ours_data_bits_per_period(L);  // periods completed
}

double SceneModel::on_fraction(const Transmitter& tx, int signal, double t0, double duration) const {
  if (tx.messages.framing != MessageFraming::kNone) {
    const double rate = tx.messages.framing == MessageFraming::kUvdar ? tx.messages.uvdar_bit_rate_hz
                                                                      : scene_.timing.frame_rate_hz;
    const double b0 = bit_position(tx, t0, rate), b1 = bit_position(tx, t0 + duration, rate);
    double lit = 0;
    for (double b = b0; b < b1;) {
      const double k = std::floor(b);
      const double end = std::min(b1, k + 1);
      if (led_bit(tx, signal, static_cast<long long>(k))) lit += end - b;
      b = end;
    }
    return b1 > b0 ? lit / (b1 - b0) : 0.0;
  }
  // Bit position of the transmitter's free-running clock: b(t) = t * f_tx + phase.
  const auto& code = codes_.code(signal);
  const int L = codes_.length();
  const double b0 = bit_position(tx, t0), b1 = bit_position(tx, t0 + duration);
  double lit = 0;
  for (double b = b0; b < b1;) {
    const double k = std::floor(b);
    const double end = std::min(b1, k + 1);
    const long long idx = ((static_cast<long long>(k) % L) + L) % L;
    if (code[std::size_t(idx)]) lit += end - b;
    b = end;
  }
  return b1 > b0 ? lit / (b1 - b0) : 0.0;
}

void SceneModel::leds(std::uint64_t seq, std::vector<LedTruth>& out) const {
  out.clear();
  const double t = trigger_time(seq);
  const double t_exp = t + scene_.timing.exposure_delay_us * 1e-6;
  const double exposure_s = scene_.timing.exposure_us * 1e-6;
  const double exposure_scale = scene_.timing.exposure_us / 1000.0;
  for (std::size_t i = 0; i < scene_.transmitters.size(); ++i) {
    const Transmitter& tx = scene_.transmitters[i];
    const Pose p = pose(tx, t);
    const bool hidden = occluded(tx, t);
    const double yaw = p.heading_deg * M_PI / 180.0;
    // Body axes in the camera frame: x = nose, z = up (camera -y), y = z cross x (left).
    const Eigen::Vector3d bx(std::sin(yaw), 0, -std::cos(yaw));
    const Eigen::Vector3d bz(0, -1, 0);
    const Eigen::Vector3d by = bz.cross(bx);
    for (int arm = 0; arm < 4; ++arm) {
      const int signal = tx.arm_signals[std::size_t(arm)];
      if (signal < 0) continue;
      const double sx = kArmSigns[arm][0], sy = kArmSigns[arm][1];
      LedTruth led;
      led.transmitter = int(i);
      led.arm = arm;
      led.signal = signal;
      led.position = p.position + tx.arm_half_span_m * (sx * bx + sy * by);
      led.distance = led.position.norm();
      led.bearing = led.position / led.distance;
      const Eigen::Vector3d to_camera = -led.bearing;
      auto emission = [&](double c) {  // cos(angle)^n, negative parts clipped
        c = std::max(0.0, c);
        return tx.emission_exponent == 1 ? c : std::pow(c, tx.emission_exponent);
      };
      led.facing = emission((sx * bx).dot(to_camera)) + emission((sy * by).dot(to_camera));
      led.peak = scene_.peak_at_1m * tx.brightness * exposure_scale * led.facing / (led.distance * led.distance);
      if (signal < codes_.size()) led.on_fraction = on_fraction(tx, signal, t_exp, exposure_s);
      led.on = led.on_fraction >= 0.5;
      if (const auto px = model_->ray_to_pixel(led.bearing)) {
        led.pixel = *px;
        led.in_image = px->x() >= 0 && px->y() >= 0 && px->x() < model_->width() && px->y() < model_->height();
        // A ray outside the lens' field of view (behind the camera: a yawing receiver puts
        // targets there) can still map into the image through the lens polynomial: only a
        // pixel whose own ray is this one is a real image of the LED.
        if (led.in_image && model_->pixel_to_ray(px->x(), px->y()).normalized().dot(led.bearing) < 0.9999) led.in_image = false;
      }
      if (hidden) {  // nothing to render, nothing to see: the scorers find no LED here
        led.occluded = true;
        led.in_image = false;
        led.on_fraction = 0;
        led.on = false;
      }
      out.push_back(led);
    }
  }
}

}  // namespace uvdar::fakes
