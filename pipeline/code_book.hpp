#pragma once
// The set of blink codes a swarm uses, read from UVDAR's sequence-file format: one code per
// line, comma-separated 0/1, '#' starts a comment, all codes of equal length, and the line's
// index among code lines is the signal ID.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace uvdar::pipeline {

inline constexpr int kMaxCodeLength = 32;  // bit histories are 64-bit masks

class CodeBook {
 public:
  struct ParseResult;
  // `source` names the text in errors ("file:line: ...").
  static ParseResult parse(std::string_view text, const std::string& source);
  static ParseResult load(const std::string& path);
  // The seed thesis' Table 3.1 set (L12), the default when no file is configured.
  static CodeBook builtin_l12();

  [[nodiscard]] int length() const { return length_; }
  [[nodiscard]] int size() const { return int(codes_.size()); }
  [[nodiscard]] const std::vector<std::uint8_t>& code(int id) const { return codes_[id]; }
  // Smallest Hamming distance between any two different codes over all cyclic shifts.
  [[nodiscard]] int min_cyclic_distance() const;

 private:
  int length_ = 0;
  std::vector<std::vector<std::uint8_t>> codes_;
};

struct CodeBook::ParseResult {
  CodeBook book;
  std::string error;  // empty on success
  [[nodiscard]] bool ok() const { return error.empty(); }
};

}  // namespace uvdar::pipeline
