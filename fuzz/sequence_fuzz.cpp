// UVDAR's sequence file (the code book): CodeBook::parse, then what the daemon computes
// from a parsed book.
#include <string_view>

#include "pipeline/code_book.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace uvdar::pipeline;
  const auto r = CodeBook::parse(std::string_view(reinterpret_cast<const char*>(data), size), "<fuzz>");
  if (!r.ok()) return 0;
  if (r.book.size() < 1 || r.book.length() < 1 || r.book.length() > kMaxCodeLength) std::abort();
  if (r.book.size() <= 256) (void)r.book.min_cyclic_distance();  // quadratic: bounded for speed
  return 0;
}
