#pragma once
// Little-endian, bounds-checked byte writer and reader for the wire format. Hand-written
// because the format is tiny, fixed-layout and the encoder runs per frame: it must not
// allocate, and a reader must never read past a (possibly hostile) datagram.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

namespace uvdar::protocol {

class ByteWriter {
 public:
  explicit ByteWriter(std::span<std::uint8_t> out) : out_(out) {}

  void u8(std::uint8_t v) { put(&v, 1); }
  void u16(std::uint16_t v) { le(v); }
  void u32(std::uint32_t v) { le(v); }
  void u64(std::uint64_t v) { le(v); }
  void i16(std::int16_t v) { le(static_cast<std::uint16_t>(v)); }
  void i64(std::int64_t v) { le(static_cast<std::uint64_t>(v)); }
  void f32(float v) {
    std::uint32_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    le(bits);
  }
  void zeros(std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) u8(0);
  }
  // Overwrites a u16 already written at `at` (used to patch lengths and sequence numbers).
  void patch_u16(std::size_t at, std::uint16_t v) {
    if (at + 2 <= pos_) { out_[at] = std::uint8_t(v); out_[at + 1] = std::uint8_t(v >> 8); }
  }

  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] std::size_t size() const { return pos_; }

 private:
  template <typename T>
  void le(T v) {
    std::uint8_t b[sizeof(T)];
    for (std::size_t i = 0; i < sizeof(T); ++i) b[i] = std::uint8_t(v >> (8 * i));
    put(b, sizeof(T));
  }
  void put(const std::uint8_t* p, std::size_t n) {
    if (!ok_ || pos_ + n > out_.size()) { ok_ = false; return; }
    std::memcpy(out_.data() + pos_, p, n);
    pos_ += n;
  }
  std::span<std::uint8_t> out_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

class ByteReader {
 public:
  explicit ByteReader(std::span<const std::uint8_t> in) : in_(in) {}

  std::uint8_t u8() { std::uint8_t v = 0; get(&v, 1); return v; }
  std::uint16_t u16() { return le<std::uint16_t>(); }
  std::uint32_t u32() { return le<std::uint32_t>(); }
  std::uint64_t u64() { return le<std::uint64_t>(); }
  std::int16_t i16() { return static_cast<std::int16_t>(le<std::uint16_t>()); }
  std::int64_t i64() { return static_cast<std::int64_t>(le<std::uint64_t>()); }
  float f32() {
    std::uint32_t bits = le<std::uint32_t>();
    float v;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  void skip(std::size_t n) {
    if (!ok_ || pos_ + n > in_.size()) { ok_ = false; return; }
    pos_ += n;
  }
  // Moves to an absolute offset (used to skip fields appended by a newer minor version).
  void seek(std::size_t at) {
    if (at > in_.size() || at < pos_) { ok_ = false; return; }
    pos_ = at;
  }

  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] std::size_t pos() const { return pos_; }
  [[nodiscard]] std::size_t remaining() const { return ok_ ? in_.size() - pos_ : 0; }

 private:
  template <typename T>
  T le() {
    std::uint8_t b[sizeof(T)] = {};
    get(b, sizeof(T));
    T v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) v = T(v | (T(b[i]) << (8 * i)));
    return v;
  }
  void get(std::uint8_t* p, std::size_t n) {
    if (!ok_ || pos_ + n > in_.size()) { ok_ = false; return; }
    std::memcpy(p, in_.data() + pos_, n);
    pos_ += n;
  }
  std::span<const std::uint8_t> in_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

}  // namespace uvdar::protocol
