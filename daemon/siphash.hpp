#pragma once
// SipHash-2-4 (Aumasson & Bernstein), the keyed hash behind the subscription cookies: a
// cookie proves the client received a datagram at its claimed address, and without the
// daemon's random key nobody can forge one. Hand-written (about 30 lines) because no
// Debian package of the design card's libraries exposes it.
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace uvdar::daemon {

inline std::uint64_t siphash24(const std::uint8_t key[16], const std::uint8_t* data, std::size_t len) {
  auto rotl = [](std::uint64_t x, int b) { return (x << b) | (x >> (64 - b)); };
  auto load = [](const std::uint8_t* p) {
    std::uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
    return v;
  };
  const std::uint64_t k0 = load(key), k1 = load(key + 8);
  std::uint64_t v0 = 0x736f6d6570736575ULL ^ k0, v1 = 0x646f72616e646f6dULL ^ k1;
  std::uint64_t v2 = 0x6c7967656e657261ULL ^ k0, v3 = 0x7465646279746573ULL ^ k1;
  auto round = [&] {
    v0 += v1; v1 = rotl(v1, 13); v1 ^= v0; v0 = rotl(v0, 32);
    v2 += v3; v3 = rotl(v3, 16); v3 ^= v2;
    v0 += v3; v3 = rotl(v3, 21); v3 ^= v0;
    v2 += v1; v1 = rotl(v1, 17); v1 ^= v2; v2 = rotl(v2, 32);
  };
  const std::size_t full = len & ~std::size_t(7);
  for (std::size_t i = 0; i < full; i += 8) {
    const std::uint64_t m = load(data + i);
    v3 ^= m;
    round();
    round();
    v0 ^= m;
  }
  std::uint64_t b = std::uint64_t(len) << 56;
  for (std::size_t i = 0; i < (len & 7); ++i) b |= std::uint64_t(data[full + i]) << (8 * i);
  v3 ^= b;
  round();
  round();
  v0 ^= b;
  v2 ^= 0xff;
  for (int i = 0; i < 4; ++i) round();
  return v0 ^ v1 ^ v2 ^ v3;
}

}  // namespace uvdar::daemon
