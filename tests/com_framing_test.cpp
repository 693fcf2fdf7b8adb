// Message framings at bit level (pipeline/com_framing.*): UVDAR's worked examples from
// ../shared/notes/uvdar-com.md, its stuffing edge cases and checks, our CRC against every
// single and double bit error.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "pipeline/com_framing.hpp"

namespace {
using namespace uvdar::pipeline::com;

std::string str(const AirBits& b) {
  std::string s;
  for (int i = 0; i < b.count; ++i) s += char('0' + b.bits[std::size_t(i)]);
  return s;
}
// The bits the receiver checks: start '0' through the stop '1' (no stop '0', no separator).
std::vector<std::uint8_t> checked_part(const AirBits& b) {
  return {b.bits.begin(), b.bits.begin() + (b.count - 1 - kUvdarSeparatorBits)};
}

UvdarMessage status(int uav, bool enable, std::uint8_t angle_code) {
  UvdarMessage m;
  m.kind = UvdarKind::kStatus;
  m.uav_id = std::uint8_t(uav);
  m.enable = enable;
  m.angle_code = angle_code;
  return m;
}

TEST(UvdarFraming, AngleCodeRoundsToTheNearestSectorWithZeroRadAtEight) {
  EXPECT_EQ(uvdar_angle_code(0.0), 8);
  EXPECT_EQ(uvdar_angle_code(M_PI), 0);          // +pi wraps to 0
  EXPECT_EQ(uvdar_angle_code(-M_PI), 0);
  EXPECT_EQ(uvdar_angle_code(22.5 * M_PI / 180), 9);
  EXPECT_EQ(uvdar_angle_code(11.0 * M_PI / 180), 8);   // within half a sector
  EXPECT_EQ(uvdar_angle_code(12.0 * M_PI / 180), 9);
  EXPECT_EQ(uvdar_angle_code(-M_PI - 0.3), 15);        // UVDAR leaves this negative; we wrap it
}

TEST(UvdarFraming, WorkedExamplesOfTheNote) {
  // UAV 1, status, angle 0, E = 0: one stuffed 1.
  EXPECT_EQ(str(uvdar_encode(status(1, false, uvdar_angle_code(0.0)))), "010101000111011111");
  // UAV 0, velocity 1.0 m/s (code 10): one payload of type 0.
  UvdarMessage v;
  v.kind = UvdarKind::kOnePayload;
  v.uav_id = 0;
  v.msg_type = 0;
  v.value = 10;
  EXPECT_EQ(str(uvdar_encode(v)), "0100010101011011111");
  // UAV 1, azimuth 45 deg (code 2), velocity 1.2 m/s (code 12).
  UvdarMessage both;
  both.kind = UvdarKind::kTwoPayloads;
  both.uav_id = 1;
  both.azimuth = 2;
  both.velocity = 12;
  EXPECT_EQ(str(uvdar_encode(both)), "01010001010110011011111");
}

TEST(UvdarFraming, TwelveZerosNeedFourStuffedBitsFor26BitsOnAir) {
  UvdarMessage z;
  z.kind = UvdarKind::kTwoPayloads;  // UAV 0, az 0, v 0: D is twelve zeros
  const AirBits b = uvdar_encode(z);
  EXPECT_EQ(b.count, 26);
  EXPECT_EQ(str(b), "01000100010001000111011111");
  UvdarMessage back;
  ASSERT_TRUE(uvdar_decode(checked_part(b), back));
  EXPECT_EQ(back, z);
}

// Every message of every kind: no run longer than 3 from the start through the first stop
// bit, the separator is the only run of 5, and the receiver gets the message back.
TEST(UvdarFraming, EveryMessageRoundTripsWithRunsOfAtMostThree) {
  std::vector<UvdarMessage> all;
  for (int u = 0; u < 4; ++u) {
    for (int e = 0; e < 2; ++e)
      for (int h = 0; h < 16; ++h) all.push_back(status(u, e, std::uint8_t(h)));
    for (int t = 0; t < 4; ++t)
      for (int p = 0; p < 16; ++p) {
        UvdarMessage m;
        m.kind = UvdarKind::kOnePayload;
        m.uav_id = std::uint8_t(u);
        m.msg_type = std::uint8_t(t);
        m.value = std::uint8_t(p);
        all.push_back(m);
      }
    for (int a = 0; a < 16; ++a)
      for (int v = 0; v < 16; ++v) {
        UvdarMessage m;
        m.kind = UvdarKind::kTwoPayloads;
        m.uav_id = std::uint8_t(u);
        m.azimuth = std::uint8_t(a);
        m.velocity = std::uint8_t(v);
        all.push_back(m);
      }
  }
  int longest = 0;
  for (const UvdarMessage& m : all) {
    const AirBits b = uvdar_encode(m);
    const auto part = checked_part(b);
    int run = 1;
    for (std::size_t i = 1; i < part.size(); ++i) {
      run = part[i] == part[i - 1] ? run + 1 : 1;
      ASSERT_LE(run, 3) << str(b);
    }
    ASSERT_EQ(part.back(), 1);
    ASSERT_EQ(b.bits[std::size_t(b.count - 6)], 0) << "stop '0' before the separator";
    longest = std::max(longest, b.count);
    UvdarMessage back;
    ASSERT_TRUE(uvdar_decode(part, back)) << str(b);
    ASSERT_EQ(back, m) << str(b);
  }
  std::printf("longest UVDAR frame on air: %d bits\n", longest);
  EXPECT_LE(longest, kUvdarMaxAirBits);
}

// Re-stated stuffing with a chosen parity bit, to build frames the encoder never sends.
std::vector<std::uint8_t> stuff(const std::vector<std::uint8_t>& d_and_p) {
  std::vector<std::uint8_t> out{0, 1};
  std::vector<std::uint8_t> in = d_and_p;
  in.push_back(1);  // first stop bit
  for (std::uint8_t b : in) {
    const std::size_t n = out.size();
    if (n >= 3 && out[n - 1] == out[n - 2] && out[n - 2] == out[n - 3]) out.push_back(!out[n - 1]);
    out.push_back(b);
  }
  return out;
}

TEST(UvdarFraming, WrongParityIsRejected) {
  int checked = 0;
  for (unsigned d = 0; d < 128; ++d) {  // every 7-bit status D
    std::vector<std::uint8_t> dp;
    int ones = 0;
    for (int i = 6; i >= 0; --i) {
      dp.push_back(std::uint8_t((d >> i) & 1u));
      ones += (d >> i) & 1u;
    }
    const std::uint8_t odd = ones % 2 == 0 ? 1 : 0;
    UvdarMessage m;
    dp.push_back(odd);
    EXPECT_TRUE(uvdar_decode(stuff(dp), m)) << d;
    dp.back() = std::uint8_t(!odd);
    EXPECT_FALSE(uvdar_decode(stuff(dp), m)) << "even parity accepted for D = " << d;
    ++checked;
  }
  EXPECT_EQ(checked, 128);
}

TEST(UvdarFraming, BrokenStructureIsRejected) {
  const auto good = checked_part(uvdar_encode(status(1, false, 8)));  // 0101010001110
  UvdarMessage m;
  ASSERT_TRUE(uvdar_decode(good, m));
  auto four = good;
  four[9] = 0;  // 0101010000...: a fourth equal bit where a stuffed 1 belongs
  EXPECT_FALSE(uvdar_decode(four, m));
  auto start = good;
  start[1] = 0;
  EXPECT_FALSE(uvdar_decode(start, m));
  auto stop = good;
  stop.back() = 0;
  EXPECT_FALSE(uvdar_decode(stop, m));
  auto shorter = good;
  shorter.erase(shorter.begin() + 4);  // 7 bits of D + p: no UVDAR frame has that length
  EXPECT_FALSE(uvdar_decode(shorter, m));
  EXPECT_FALSE(uvdar_decode({}, m));
  // Two payloads need type 0: the same bits with type 1 are refused like UVDAR's receiver does.
  std::vector<std::uint8_t> dp = {0, 1, 0, 1, 0, 0, 1, 0, 1, 1, 0, 0};  // U=1, T=1
  int ones = 0;
  for (auto b : dp) ones += b;
  dp.push_back(ones % 2 == 0 ? 1 : 0);
  EXPECT_FALSE(uvdar_decode(stuff(dp), m));
}

// UVDAR's parity catches every single bit error of D + p, but not a stuffing or length
// error: count how many single flips of the sent bits still decode (as another message).
TEST(UvdarFraming, SomeSingleFlipsOnAirDecodeAsAnotherMessage) {
  int flips = 0, accepted = 0;
  for (int u = 0; u < 4; ++u)
    for (int h = 0; h < 16; ++h) {
      const UvdarMessage sent = status(u, h % 2, std::uint8_t(h));
      const auto part = checked_part(uvdar_encode(sent));
      for (std::size_t i = 0; i < part.size(); ++i) {
        auto bad = part;
        bad[i] ^= 1u;
        UvdarMessage got;
        ++flips;
        if (uvdar_decode(bad, got)) {
          ++accepted;
          EXPECT_FALSE(got == sent);
        }
      }
    }
  std::printf("UVDAR status frames: %d of %d single flips on air decode as another message\n", accepted, flips);
  EXPECT_GT(flips, 0);
}

TEST(OursFraming, Crc16CcittFalseCheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(crc16_ccitt({reinterpret_cast<const std::uint8_t*>(s.data()), s.size()}), 0x29B1);
}

OursMessage sample_message(int len) {
  OursMessage m;
  m.sender = 0xBEEF;
  m.type = 5;
  m.length = std::uint8_t(len);
  for (int i = 0; i < len; ++i) m.payload[std::size_t(i)] = std::uint8_t(0x35 * (i + 1));
  return m;
}

TEST(OursFraming, RoundTripsEveryLength) {
  for (int len = 0; len <= kOursMaxPayload; ++len) {
    const OursMessage m = sample_message(len);
    const OursBits b = ours_encode(m);
    EXPECT_EQ(b.count, ours_frame_bits(len));
    OursMessage back;
    ASSERT_TRUE(ours_decode(b.view(), back)) << len;
    EXPECT_EQ(back, m);
  }
  EXPECT_EQ(ours_frame_periods(0, 12), 5);   // 48 bits in periods of 10 data bits
  EXPECT_EQ(ours_frame_periods(4, 12), 8);   // 80 bits
  EXPECT_EQ(ours_frame_periods(8, 12), 12);  // 112 bits
}

// Every single and every double bit error anywhere in the frame (sync, header, payload, CRC)
// is rejected, at every payload length.
TEST(OursFraming, EverySingleAndDoubleBitErrorIsRejected) {
  long long tried = 0, expected = 0;
  for (int len = 0; len <= kOursMaxPayload; ++len) {
    const OursBits b = ours_encode(sample_message(len));
    std::vector<std::uint8_t> bits(b.bits.begin(), b.bits.begin() + b.count);
    expected += b.count + b.count * (b.count - 1) / 2;
    OursMessage got;
    for (std::size_t i = 0; i < bits.size(); ++i) {
      bits[i] ^= 1u;
      ++tried;
      ASSERT_FALSE(ours_decode(bits, got)) << "len " << len << " flip " << i;
      for (std::size_t j = i + 1; j < bits.size(); ++j) {
        bits[j] ^= 1u;
        ++tried;
        ASSERT_FALSE(ours_decode(bits, got)) << "len " << len << " flips " << i << "," << j;
        bits[j] ^= 1u;
      }
      bits[i] ^= 1u;
    }
  }
  EXPECT_EQ(tried, expected);
  EXPECT_GT(tried, 30000);
}

// The flips that repair a reading (MessageReceiver tries unsure bits both ways): for every
// length and every set of up to 6 unsure positions (random, seeded) with some of them
// misread, the one returned mask is exactly the misread ones, checked against decoding
// each of the 2^n readings. A flip of bits past the frame (the last data period's padding)
// is never returned.
TEST(OursFraming, FlipsPassingAreExactlyTheReadingsThatDecode) {
  std::uint64_t rng = 12345;
  const auto next = [&rng] {
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    return unsigned(rng >> 33);
  };
  int repaired = 0;
  for (int len = 0; len <= kOursMaxPayload; ++len) {
    const OursBits b = ours_encode(sample_message(len));
    for (int trial = 0; trial < 300; ++trial) {
      std::vector<std::uint8_t> bits(b.bits.begin(), b.bits.begin() + b.count);
      bits.resize(bits.size() + 6, 0);  // padding past the frame
      const std::size_t n = 1 + next() % 6;
      std::vector<std::uint16_t> at;
      while (at.size() < n) {
        const auto p = std::uint16_t(next() % bits.size());
        if (std::find(at.begin(), at.end(), p) == at.end()) at.push_back(p);
      }
      std::uint32_t misread = next() % (1u << n);
      for (std::size_t i = 0; i < n; ++i)
        if ((misread >> i) & 1u) bits[at[i]] ^= 1u;
      std::array<std::uint32_t, 64> masks{};
      const int count = ours_flips_passing(bits, len, at, masks);
      // The reference: decode every one of the 2^n readings.
      std::vector<std::uint32_t> want;
      for (std::uint32_t m = 1; m < (1u << n); ++m) {
        bool padding = false;
        for (std::size_t i = 0; i < n; ++i) {
          if ((m >> i) & 1u) bits[at[i]] ^= 1u;
          padding |= ((m >> i) & 1u) && at[i] >= b.count;
        }
        OursMessage got;
        const bool length_kept = (bits[28] << 3 | bits[29] << 2 | bits[30] << 1 | bits[31]) == unsigned(len);
        if (!padding && length_kept && ours_decode(bits, got)) want.push_back(m);
        for (std::size_t i = 0; i < n; ++i)
          if ((m >> i) & 1u) bits[at[i]] ^= 1u;
      }
      ASSERT_EQ(std::vector<std::uint32_t>(masks.begin(), masks.begin() + count), want)
          << "len " << len << " trial " << trial;
      bool past = false;
      for (std::size_t i = 0; i < n; ++i) past |= ((misread >> i) & 1u) && at[i] >= b.count;
      if (misread != 0 && !past) {
        ASSERT_EQ(count, 1) << "len " << len << " trial " << trial;
        EXPECT_EQ(masks[0], misread);
        ++repaired;
      }
    }
  }
  EXPECT_GT(repaired, 1500);
}

}  // namespace
