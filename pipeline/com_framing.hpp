#pragma once
// Message framings carried by the blinking LEDs, at bit level: what a transmitter puts on
// the air and what a receiver accepts. Shared by the receiver (pipeline/com_receiver.*), the
// fake camera's transmitters (fakes/) and uvdar-tx. Layouts and rates: docs/com.md.
//
// - UVDAR's framing (UVDAR-COM, as ctu-mrs/uvdar_core's uvdar_tx sends it): start '01',
//   data, odd parity, stop '10', a separator of 5 ones; bit stuffing from bit 3 through
//   the first stop bit; the frame type follows from the length (status 7 data bits, one
//   payload 8, two payloads 12). No CRC, a 2-bit sender id.
// - Ours: a frame of whole "data periods" interleaved with the ID code (docs/com.md):
//   sync byte, 16-bit sender id, type and length nibbles, 0-8 payload bytes, CRC-16.
//
// Everything here works on fixed-size arrays: no allocation (the receiver calls it per
// frame), reentrant.
#include <array>
#include <cstdint>
#include <span>

namespace uvdar::pipeline::com {

// ---- UVDAR's framing -----------------------------------------------------------------

inline constexpr int kUvdarSeparatorBits = 5;
inline constexpr int kUvdarMaxAirBits = 32;  // 28 at most (13 bits of D + p, 6 stuffed; tests/com_framing_test.cpp)

enum class UvdarKind : std::uint8_t { kStatus, kOnePayload, kTwoPayloads };

// What a UVDAR frame carries (before quantisation on the sending side, after it on the
// receiving side). uav_id is sent mod 4.
struct UvdarMessage {
  UvdarKind kind = UvdarKind::kStatus;
  std::uint8_t uav_id = 0;     // 2 bits on air
  // Status: enable flag and the 4-bit angle code H (22.5 deg sectors, 8 = 0 rad at the TX).
  bool enable = false;
  std::uint8_t angle_code = 0;
  // One payload: 2-bit msg_type and a 4-bit value; two payloads: azimuth then velocity.
  std::uint8_t msg_type = 0;
  std::uint8_t value = 0;      // one payload
  std::uint8_t azimuth = 0, velocity = 0;  // two payloads (type 0)
  // Equal on air: the same kind, uav_id mod 4 and the fields that kind sends.
  friend bool operator==(const UvdarMessage& a, const UvdarMessage& b) {
    if (a.kind != b.kind || (a.uav_id & 3) != (b.uav_id & 3)) return false;
    switch (a.kind) {
      case UvdarKind::kStatus: return a.enable == b.enable && (a.angle_code & 15) == (b.angle_code & 15);
      case UvdarKind::kOnePayload: return (a.msg_type & 3) == (b.msg_type & 3) && (a.value & 15) == (b.value & 15);
      case UvdarKind::kTwoPayloads: return (a.azimuth & 15) == (b.azimuth & 15) && (a.velocity & 15) == (b.velocity & 15);
    }
    return false;
  }
};

// UVDAR's angle code for an angle in rad: floor(((a + pi) * 180/pi + 11.25) / 22.5), low 4
// bits (uvdar_tx; negative codes below -pi - 0.196 rad are not wrapped there, here they are).
std::uint8_t uvdar_angle_code(double angle_rad);

struct AirBits {
  std::array<std::uint8_t, 64> bits{};
  int count = 0;
  void push(int b) { bits[std::size_t(count++)] = std::uint8_t(b ? 1 : 0); }
  [[nodiscard]] std::span<const std::uint8_t> view() const { return {bits.data(), std::size_t(count)}; }
};

// The frame as sent, separator included (e.g. UAV 1, status, angle code 8, E = 0 ->
// 010101000111011111).
AirBits uvdar_encode(const UvdarMessage& m);

// Checks and parses the bits from the start '0' through the stop '1' (the stop '0' and the
// separator excluded): unstuffing (a fourth equal bit rejects), start '01', stop '1', a
// length of 8, 9 or 13 after unstuffing, odd parity; a two-payload frame needs type 0.
// Returns false if any check fails.
bool uvdar_decode(std::span<const std::uint8_t> bits, UvdarMessage& out);

// ---- Our framing -----------------------------------------------------------------------

inline constexpr std::uint8_t kOursSync = 0xD2;    // 11010010: no run longer than 2
inline constexpr int kOursMaxPayload = 8;           // bytes
inline constexpr int kOursHeaderBits = 8 + 16 + 8;  // sync, sender, type|length
inline constexpr int kOursCrcBits = 16;

struct OursMessage {
  std::uint16_t sender = 0;
  std::uint8_t type = 0;     // 4 bits, the application's
  std::uint8_t length = 0;   // payload bytes, 0-8
  std::array<std::uint8_t, kOursMaxPayload> payload{};
  friend bool operator==(const OursMessage& a, const OursMessage& b) {
    if (a.sender != b.sender || a.type != b.type || a.length != b.length) return false;
    for (int i = 0; i < a.length; ++i)
      if (a.payload[std::size_t(i)] != b.payload[std::size_t(i)]) return false;
    return true;
  }
};

// CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor).
std::uint16_t crc16_ccitt(std::span<const std::uint8_t> bytes);

// Frame bits (MSB first): sync, sender, type, length, payload, CRC over sender..payload.
// The CRC's polynomial has the factor (x + 1) and a Hamming distance of 4 at these lengths:
// every 1-, 2- and 3-bit error and every odd number of errors is caught.
inline constexpr int ours_frame_bits(int payload_bytes) { return kOursHeaderBits + 8 * payload_bytes + kOursCrcBits; }

struct OursBits {
  std::array<std::uint8_t, ours_frame_bits(kOursMaxPayload)> bits{};
  int count = 0;
  [[nodiscard]] std::span<const std::uint8_t> view() const { return {bits.data(), std::size_t(count)}; }
};
OursBits ours_encode(const OursMessage& m);

// Parses a frame that starts at bits[0]: sync, a length that fits in `bits`, the CRC.
bool ours_decode(std::span<const std::uint8_t> bits, OursMessage& out);

// Which ways of flipping some of the bits at positions `at` (at most 16) turn a reading of
// a frame with `payload_bytes` into one that decodes with that length: sync byte, length
// field and CRC. Bit i of a mask flips at[i]; the masks (never 0, and none flipping a bit
// past the frame) go to `masks`, and the count is returned (at most masks.size()). The CRC
// is linear, so each flip's effect on the sync byte, the length and the CRC's syndrome is a
// constant: 2^n ways cost 2^n XORs, not 2^n decodes.
int ours_flips_passing(std::span<const std::uint8_t> bits, int payload_bytes, std::span<const std::uint16_t> at,
                       std::span<std::uint32_t> masks);

// ---- Our framing on the air: data periods interleaved with the ID code ------------------
// A superframe is 2L bits of the transmitter's ID bit clock (L = code length): L bits of the
// arm's own code, then a data period of L bits in which every LED of the drone shows the
// same data. Data-period bit 0 and bit L/2 are pilots (always 1): together with the codes'
// runs they keep every OFF run shorter than the tracker's max_missed, and they show a
// receiver that its period boundary is right.
inline constexpr int ours_data_bits_per_period(int L) { return L - 2; }
inline constexpr bool ours_is_pilot(int pos, int L) { return pos == 0 || pos == L / 2; }
// Data periods a frame of `payload_bytes` takes (the last one padded with zeros).
inline constexpr int ours_frame_periods(int payload_bytes, int L) {
  return (ours_frame_bits(payload_bytes) + ours_data_bits_per_period(L) - 1) / ours_data_bits_per_period(L);
}

}  // namespace uvdar::pipeline::com
