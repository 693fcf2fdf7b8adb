#include "pipeline/com_framing.hpp"

#include <cmath>

namespace uvdar::pipeline::com {

std::uint8_t uvdar_angle_code(double angle_rad) {
  const double code = std::floor(((angle_rad + M_PI) * 180.0 / M_PI + 11.25) / 22.5);
  const long long c = static_cast<long long>(code);
  return std::uint8_t(((c % 16) + 16) % 16);
}

namespace {
void push_field(std::array<std::uint8_t, 16>& d, int& n, unsigned value, int bits) {
  for (int i = bits - 1; i >= 0; --i) d[std::size_t(n++)] = std::uint8_t((value >> i) & 1u);
}
unsigned read_field(const std::uint8_t* bits, int bits_n) {
  unsigned v = 0;
  for (int i = 0; i < bits_n; ++i) v = (v << 1) | bits[i];
  return v;
}
}  // namespace

AirBits uvdar_encode(const UvdarMessage& m) {
  std::array<std::uint8_t, 16> d{};
  int n = 0;
  push_field(d, n, m.uav_id & 3u, 2);
  switch (m.kind) {
    case UvdarKind::kStatus:
      push_field(d, n, m.enable ? 1 : 0, 1);
      push_field(d, n, m.angle_code & 15u, 4);
      break;
    case UvdarKind::kOnePayload:
      push_field(d, n, m.msg_type & 3u, 2);
      push_field(d, n, m.value & 15u, 4);
      break;
    case UvdarKind::kTwoPayloads:
      push_field(d, n, 0, 2);
      push_field(d, n, m.azimuth & 15u, 4);
      push_field(d, n, m.velocity & 15u, 4);
      break;
  }
  int ones = 0;
  for (int i = 0; i < n; ++i) ones += d[std::size_t(i)];
  d[std::size_t(n++)] = (ones % 2 == 0) ? 1 : 0;  // odd parity over D
  d[std::size_t(n++)] = 1;                          // first stop bit
  AirBits out;
  out.push(0);
  out.push(1);
  // Stuffing from bit 3 through the first stop bit: after three equal bits, their complement.
  for (int i = 0; i < n; ++i) {
    const int c = out.count;
    if (c >= 3 && out.bits[std::size_t(c - 1)] == out.bits[std::size_t(c - 2)] &&
        out.bits[std::size_t(c - 2)] == out.bits[std::size_t(c - 3)])
      out.push(!out.bits[std::size_t(c - 1)]);
    out.push(d[std::size_t(i)]);
  }
  out.push(0);  // second stop bit
  for (int i = 0; i < kUvdarSeparatorBits; ++i) out.push(1);
  return out;
}

bool uvdar_decode(std::span<const std::uint8_t> bits, UvdarMessage& out) {
  if (bits.size() > std::size_t(kUvdarMaxAirBits)) return false;
  std::array<std::uint8_t, kUvdarMaxAirBits> u{};
  int n = 0;
  for (std::size_t i = 0; i < bits.size(); ++i) {
    if (i >= 3 && bits[i - 1] == bits[i - 2] && bits[i - 2] == bits[i - 3]) {
      if (bits[i] == bits[i - 1]) return false;  // a fourth equal bit: not a UVDAR frame
      continue;                                  // a stuffed bit
    }
    u[std::size_t(n++)] = bits[i];
  }
  if (n < 4 || u[0] != 0 || u[1] != 1 || u[std::size_t(n - 1)] != 1) return false;
  const int dp = n - 3;  // data plus parity
  if (dp != 8 && dp != 9 && dp != 13) return false;
  const std::uint8_t* d = u.data() + 2;
  int ones = 0;
  for (int i = 0; i < dp; ++i) ones += d[i];
  if (ones % 2 != 1) return false;
  UvdarMessage m;
  m.uav_id = std::uint8_t(read_field(d, 2));
  if (dp == 8) {
    m.kind = UvdarKind::kStatus;
    m.enable = d[2] != 0;
    m.angle_code = std::uint8_t(read_field(d + 3, 4));
  } else if (dp == 9) {
    m.kind = UvdarKind::kOnePayload;
    m.msg_type = std::uint8_t(read_field(d + 2, 2));
    m.value = std::uint8_t(read_field(d + 4, 4));
  } else {
    m.kind = UvdarKind::kTwoPayloads;
    if (read_field(d + 2, 2) != 0) return false;  // UVDAR's receiver takes two payloads with type 0 only
    m.azimuth = std::uint8_t(read_field(d + 4, 4));
    m.velocity = std::uint8_t(read_field(d + 8, 4));
  }
  out = m;
  return true;
}

std::uint16_t crc16_ccitt(std::span<const std::uint8_t> bytes) {
  std::uint16_t crc = 0xFFFF;
  for (std::uint8_t b : bytes) {
    crc = std::uint16_t(crc ^ (std::uint16_t(b) << 8));
    for (int k = 0; k < 8; ++k) crc = std::uint16_t((crc & 0x8000) ? (crc << 1) ^ 0x1021 : crc << 1);
  }
  return crc;
}

namespace {
void push_bits(OursBits& o, unsigned value, int bits) {
  for (int i = bits - 1; i >= 0; --i) o.bits[std::size_t(o.count++)] = std::uint8_t((value >> i) & 1u);
}
}  // namespace

OursBits ours_encode(const OursMessage& m) {
  const int len = m.length > kOursMaxPayload ? kOursMaxPayload : m.length;
  std::array<std::uint8_t, 3 + kOursMaxPayload> body{};
  body[0] = std::uint8_t(m.sender >> 8);
  body[1] = std::uint8_t(m.sender & 0xff);
  body[2] = std::uint8_t(((m.type & 15u) << 4) | unsigned(len));
  for (int i = 0; i < len; ++i) body[std::size_t(3 + i)] = m.payload[std::size_t(i)];
  const std::uint16_t crc = crc16_ccitt({body.data(), std::size_t(3 + len)});
  OursBits o;
  push_bits(o, kOursSync, 8);
  for (int i = 0; i < 3 + len; ++i) push_bits(o, body[std::size_t(i)], 8);
  push_bits(o, crc, 16);
  return o;
}

bool ours_decode(std::span<const std::uint8_t> bits, OursMessage& out) {
  if (bits.size() < std::size_t(ours_frame_bits(0))) return false;
  if (read_field(bits.data(), 8) != kOursSync) return false;
  const unsigned tl = read_field(bits.data() + 24, 8);
  const int len = int(tl & 15u);
  if (len > kOursMaxPayload || bits.size() < std::size_t(ours_frame_bits(len))) return false;
  std::array<std::uint8_t, 3 + kOursMaxPayload> body{};
  for (int i = 0; i < 3 + len; ++i) body[std::size_t(i)] = std::uint8_t(read_field(bits.data() + 8 + 8 * i, 8));
  const unsigned crc = read_field(bits.data() + 8 + 8 * (3 + len), 16);
  if (crc16_ccitt({body.data(), std::size_t(3 + len)}) != crc) return false;
  OursMessage m;
  m.sender = std::uint16_t((body[0] << 8) | body[1]);
  m.type = std::uint8_t(tl >> 4);
  m.length = std::uint8_t(len);
  for (int i = 0; i < len; ++i) m.payload[std::size_t(i)] = body[std::size_t(3 + i)];
  out = m;
  return true;
}

namespace {
// The CRC (init 0) of a lone 1 followed by d zeros, for every d a frame body has: 0x1021
// shifted on d times through the register. A flip d bits before the body's end adds it.
constexpr std::array<std::uint16_t, 8 * (3 + kOursMaxPayload)> kCrcOfLoneBit = [] {
  std::array<std::uint16_t, 8 * (3 + kOursMaxPayload)> t{};
  unsigned r = 0x1021;
  for (std::size_t d = 0; d < t.size(); ++d) {
    t[d] = std::uint16_t(r);
    r = ((r & 0x8000u) ? (r << 1) ^ 0x1021u : r << 1) & 0xFFFFu;
  }
  return t;
}();
}  // namespace

int ours_flips_passing(std::span<const std::uint8_t> bits, int payload_bytes, std::span<const std::uint16_t> at,
                       std::span<std::uint32_t> masks) {
  const int body_bits = kOursHeaderBits - 8 + 8 * payload_bytes;  // sender .. payload
  const int total = ours_frame_bits(payload_bytes);
  if (payload_bytes < 0 || payload_bytes > kOursMaxPayload || at.size() > 16 || bits.size() < std::size_t(total))
    return 0;
  std::array<std::uint8_t, 3 + kOursMaxPayload> body{};
  for (int i = 0; i < body_bits / 8; ++i) body[std::size_t(i)] = std::uint8_t(read_field(bits.data() + 8 + 8 * i, 8));
  const unsigned sync = read_field(bits.data(), 8);
  const unsigned syndrome =
      crc16_ccitt({body.data(), std::size_t(body_bits / 8)}) ^ read_field(bits.data() + 8 + body_bits, 16);
  const unsigned length = read_field(bits.data() + 28, 4);
  // Each flip's effect on the sync byte, the length field and the syndrome. A flip past the
  // frame (the last period's padding) gives the same reading again: never returned.
  std::array<unsigned, 16> sync_of{}, crc_of{}, length_of{};
  std::uint32_t never = 0;
  for (std::size_t i = 0; i < at.size(); ++i) {
    const int p = at[i];
    if (p < 8) {
      sync_of[i] = 0x80u >> p;
    } else if (p < 8 + body_bits) {
      if (p >= 28 && p < 32) length_of[i] = 0x8u >> (p - 28);
      crc_of[i] = kCrcOfLoneBit[std::size_t(body_bits - 1 - (p - 8))];
    } else if (p < total) {
      crc_of[i] = 0x8000u >> (p - 8 - body_bits);
    } else {
      never |= 1u << i;
    }
  }
  int count = 0;
  const std::uint32_t n_masks = std::uint32_t(1) << at.size();
  for (std::uint32_t m = 1; m < n_masks && std::size_t(count) < masks.size(); ++m) {
    if (m & never) continue;
    unsigned sy = sync, cr = syndrome, le = length;
    for (std::size_t i = 0; i < at.size(); ++i)
      if ((m >> i) & 1u) {
        sy ^= sync_of[i];
        cr ^= crc_of[i];
        le ^= length_of[i];
      }
    if (sy == kOursSync && cr == 0 && le == unsigned(payload_bytes)) masks[std::size_t(count++)] = m;
  }
  return count;
}

}  // namespace uvdar::pipeline::com
