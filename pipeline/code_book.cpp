#include "pipeline/code_book.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

namespace uvdar::pipeline {

namespace {
constexpr std::string_view kBuiltinL12 = R"(# L12-P0.5, the seed thesis Table 3.1
0,0,1,0,0,1,0,1,0,1,1,1
0,0,1,1,1,0,1,0,1,1,0,1
0,0,0,1,1,1,0,0,0,1,1,1
0,0,0,1,0,0,1,1,0,1,1,1
0,1,1,1,0,1,1,1,0,1,1,1
0,0,1,1,0,1,1,0,1,0,1,1
0,0,1,0,1,1,0,0,1,0,1,1
0,0,1,1,0,1,0,0,1,1,0,1
0,0,0,1,0,1,0,1,1,0,1,1
0,1,0,1,0,1,0,1,0,1,0,1
0,0,1,0,1,1,1,0,0,1,1,1
0,0,0,1,1,0,0,1,1,1,0,1
)";

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}
}  // namespace

CodeBook::ParseResult CodeBook::parse(std::string_view text, const std::string& source) {
  ParseResult r;
  int line_no = 0;
  while (!text.empty()) {
    const std::size_t nl = text.find('\n');
    std::string_view line = text.substr(0, nl);
    text = nl == std::string_view::npos ? std::string_view{} : text.substr(nl + 1);
    ++line_no;
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    line = trim(line);
    if (line.empty()) continue;
    const auto fail = [&](const std::string& what) {
      r.error = source + ":" + std::to_string(line_no) + ": " + what;
      return r;
    };
    std::vector<std::uint8_t> code;
    while (true) {
      const std::size_t comma = line.find(',');
      const std::string_view field = trim(line.substr(0, comma));
      if (field == "0") code.push_back(0);
      else if (field == "1") code.push_back(1);
      else return fail("expected 0 or 1, found '" + std::string(field) + "'");
      if (comma == std::string_view::npos) break;
      line = line.substr(comma + 1);
    }
    if (code.size() > std::size_t(kMaxCodeLength))
      return fail("code of length " + std::to_string(code.size()) + " is longer than the maximum " +
                  std::to_string(kMaxCodeLength));
    if (!r.book.codes_.empty() && int(code.size()) != r.book.length_)
      return fail("code has " + std::to_string(code.size()) + " bits but the first code has " +
                  std::to_string(r.book.length_));
    // The signal ID travels as an int16 (protocol/wire.hpp).
    if (r.book.codes_.size() >= 32767) return fail("more than 32767 codes: signal IDs would not fit the protocol");
    r.book.length_ = int(code.size());
    r.book.codes_.push_back(std::move(code));
  }
  if (r.book.codes_.empty()) r.error = source + ": no codes found";
  return r;
}

CodeBook::ParseResult CodeBook::load(const std::string& path) {
  // A sequence file is a few dozen lines; /dev/zero or a huge file must be an error, not a hang.
  constexpr std::uintmax_t kMaxBytes = 1u << 20;
  std::ifstream in(path);
  if (!in) {
    ParseResult r;
    r.error = path + ": cannot open the sequence file";
    return r;
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec) || std::filesystem::file_size(path, ec) > kMaxBytes || ec) {
    ParseResult r;
    r.error = path + ": not a regular file of at most 1 MiB (a sequence file is one line per code)";
    return r;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), path);
}

CodeBook CodeBook::builtin_l12() { return parse(kBuiltinL12, "<builtin L12>").book; }

int CodeBook::min_cyclic_distance() const {
  int best = length_;
  for (std::size_t a = 0; a < codes_.size(); ++a)
    for (std::size_t b = a + 1; b < codes_.size(); ++b)
      for (int s = 0; s < length_; ++s) {
        int d = 0;
        for (int i = 0; i < length_; ++i) d += codes_[a][i] != codes_[b][(i + s) % length_];
        best = std::min(best, d);
      }
  return best;
}

}  // namespace uvdar::pipeline
