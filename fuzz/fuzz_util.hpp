#pragma once
// Shared by the fuzz targets: a private scratch directory, the keyed receivers' key and
// sealing, and splitting one fuzz input into several datagrams (each protocol datagram starts with the magic "UVDR", so an input
// that is a concatenation of datagrams is split before every magic after the first byte).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <algorithm>

#include "protocol/auth.hpp"

namespace uvdar::fuzz {

// Created on first use, removed at exit.
inline const std::string& scratch_dir() {
  static const std::string dir = [] {
    std::string tmpl = (std::filesystem::temp_directory_path() / "uvdar-fuzz-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) std::abort();
    static const std::string keep = tmpl;
    std::atexit([] { std::filesystem::remove_all(keep); });
    return tmpl;
  }();
  return dir;
}

inline void write_file(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
}

inline std::vector<std::span<const std::uint8_t>> split_datagrams(const std::uint8_t* data, std::size_t size,
                                                                  std::size_t max_parts = 16) {
  std::vector<std::span<const std::uint8_t>> parts;
  std::size_t start = 0;
  for (std::size_t i = 1; i + 4 <= size && parts.size() + 1 < max_parts; ++i)
    if (data[i] == 'U' && data[i + 1] == 'V' && data[i + 2] == 'D' && data[i + 3] == 'R') {
      parts.emplace_back(data + start, i - start);
      start = i;
    }
  parts.emplace_back(data + start, size - start);
  return parts;
}

// The keyed receivers' key (known to the harness, so that the fuzzer reaches what lies
// behind the tag check: sessions, replay windows, the decoders).
inline const protocol::AuthKey& fuzz_key() {
  static const protocol::AuthKey key = protocol::make_key(std::array<std::uint8_t, protocol::kKeySize>{0x5e, 0x7e});
  return key;
}

// A fuzzed datagram for a keyed receiver: one that claims a trailer (kFlagAuthenticated,
// room for it) is sealed for real with fuzz_key(), keeping the session it names (below
// kMaxFuzzSession: the sentinels use a larger one); any other goes as it is (the
// unauthenticated, wrong-key and bad-tag paths).
inline constexpr std::uint64_t kMaxFuzzSession = ~std::uint64_t(0) - 1;
inline std::size_t sealed_for_keyed(std::span<const std::uint8_t> in, protocol::Datagram& out) {
  const std::size_t n = std::min(in.size(), out.size());
  std::copy(in.begin(), in.begin() + long(n), out.begin());
  if (n < protocol::kHeaderSize + protocol::kAuthTrailerSize || !(out[7] & protocol::kFlagAuthenticated)) return n;
  const std::size_t body = n - protocol::kAuthTrailerSize;
  std::uint64_t session = 0;
  for (int i = 7; i >= 0; --i) session = (session << 8) | out[body + 4 + std::size_t(i)];
  const std::size_t sealed = protocol::seal(out, body, fuzz_key(), std::min(session, kMaxFuzzSession));
  return sealed ? sealed : n;
}

}  // namespace uvdar::fuzz
