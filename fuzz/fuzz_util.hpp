#pragma once
// Shared by the fuzz targets: a private scratch directory, and splitting one fuzz input
// into several datagrams (each protocol datagram starts with the magic "UVDR", so an input
// that is a concatenation of datagrams is split before every magic after the first byte).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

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

}  // namespace uvdar::fuzz
