#include "drivers/recording.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "pipeline/frame_limits.hpp"

namespace uvdar::drivers {

RecordingWriter::~RecordingWriter() { close(); }

std::string RecordingWriter::open(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return "cannot create recording directory " + dir + ": " + ec.message();
  dir_ = dir;
  const std::string csv = dir + "/frames.csv";
  csv_ = std::fopen(csv.c_str(), "w");
  if (!csv_) return "cannot create " + csv + ": " + std::strerror(errno);
  std::fprintf(csv_, "%s\n", kFramesCsvHeader);
  return {};
}

std::string RecordingWriter::write(const pipeline::FrameView& f, std::uint64_t seq,
                                   std::int64_t t_trigger_ns, std::uint32_t exposure_us) {
  if (!csv_) return "recording is not open";
  char name[64];
  std::snprintf(name, sizeof name, "frame_%010llu.pgm", static_cast<unsigned long long>(seq));
  const std::string path = dir_ + "/" + name;
  std::FILE* out = std::fopen(path.c_str(), "wb");
  if (!out) return "cannot create " + path + ": " + std::strerror(errno);
  std::fprintf(out, "P5\n%d %d\n255\n", f.width, f.height);
  bool ok = true;
  for (int y = 0; y < f.height && ok; ++y) ok = std::fwrite(f.row(y), 1, std::size_t(f.width), out) == std::size_t(f.width);
  ok = (std::fclose(out) == 0) && ok;
  if (!ok) return "writing " + path + " failed: " + std::strerror(errno);
  std::fprintf(csv_, "%llu,%lld,%u,%s\n", static_cast<unsigned long long>(seq),
               static_cast<long long>(t_trigger_ns), exposure_us, name);
  if (++written_ % 32 == 0) std::fflush(csv_);
  return {};
}

void RecordingWriter::close() {
  if (csv_) std::fclose(csv_);
  csv_ = nullptr;
}

namespace {
std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    out.push_back(line.substr(start, comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  for (auto& s : out) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.erase(s.begin());
  }
  return out;
}

template <typename T>
bool parse_int(const std::string& s, T& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  if constexpr (std::is_signed_v<T>) out = T(std::strtoll(s.c_str(), &end, 10));
  else {
    if (s[0] == '-') return false;
    out = T(std::strtoull(s.c_str(), &end, 10));
  }
  return errno == 0 && end && *end == 0;
}
}  // namespace

std::string RecordingReader::open(const std::string& dir) {
  dir_ = dir;
  entries_.clear();
  const std::string csv = dir + "/frames.csv";
  std::ifstream in(csv);
  if (!in) return csv + ": cannot open (is " + dir + " a recording directory?)";
  std::string line;
  int line_no = 0;
  if (!std::getline(in, line)) return csv + ":1: empty file, expected the header " + kFramesCsvHeader;
  ++line_no;
  const auto header = split_csv(line);
  if (header.size() < 4 || header[0] != "seq" || header[1] != "t_trigger_ns" || header[2] != "exposure_us" ||
      header[3] != "file")
    return csv + ":1: header must start with " + std::string(kFramesCsvHeader) + ", found '" + line + "'";
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const auto f = split_csv(line);
    const std::string where = csv + ":" + std::to_string(line_no) + ": ";
    if (f.size() < 4) return where + "expected 4 columns, found " + std::to_string(f.size());
    RecordingEntry e;
    if (!parse_int(f[0], e.seq)) return where + "seq '" + f[0] + "' is not a non-negative integer";
    if (!parse_int(f[1], e.t_trigger_ns)) return where + "t_trigger_ns '" + f[1] + "' is not an integer";
    if (!parse_int(f[2], e.exposure_us)) return where + "exposure_us '" + f[2] + "' is not a non-negative integer";
    if (f[3].empty()) return where + "file is empty";
    e.file = f[3];
    if (!entries_.empty() && e.seq <= entries_.back().seq)
      return where + "seq " + f[0] + " does not increase (previous " + std::to_string(entries_.back().seq) + ")";
    entries_.push_back(std::move(e));
  }
  if (entries_.empty()) return csv + ": no frames listed";
  return {};
}

bool read_pgm_header(std::FILE* f, int& width, int& height, int& maxval) {
  if (std::fgetc(f) != 'P' || std::fgetc(f) != '5') return false;
  int values[3];
  for (int& v : values) {
    int c = std::fgetc(f);
    while (c != EOF && (std::isspace(c) || c == '#')) {
      if (c == '#')
        while (c != EOF && c != '\n') c = std::fgetc(f);
      c = std::fgetc(f);
    }
    if (c == EOF || !std::isdigit(c)) return false;
    long n = 0;
    while (c != EOF && std::isdigit(c)) {
      n = n * 10 + (c - '0');
      if (n > 1'000'000) return false;
      c = std::fgetc(f);
    }
    v = int(n);
    if (c == EOF || !std::isspace(c)) return false;  // exactly one whitespace before pixels
  }
  width = values[0];
  height = values[1];
  maxval = values[2];
  return width > 0 && height > 0 && maxval > 0 && maxval <= 65535;
}

std::string RecordingReader::probe_size(int& width, int& height) const {
  if (entries_.empty()) return "recording has no frames";
  const std::string path = dir_ + "/" + entries_[0].file;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return path + ": " + std::strerror(errno);
  int maxval = 0;
  const bool ok = read_pgm_header(f, width, height, maxval);
  std::fclose(f);
  if (!ok) return path + ": not a binary PGM (P5) file";
  // Checked before the replay camera sizes its frame pool from it.
  if (std::string err = pipeline::frame_size_error(width, height); !err.empty())
    return path + ": " + err + "; is the PGM header damaged?";
  return {};
}

namespace {
// The PGM header at the start of `buf` (the same grammar as read_pgm_header); `header_len`
// is where the pixels start. False if it is not a P5 header or does not end inside `buf`.
bool parse_pgm_header(const unsigned char* buf, std::size_t n, int& width, int& height, int& maxval,
                      std::size_t& header_len) {
  std::size_t at = 0;
  const auto next = [&]() -> int { return at < n ? buf[at++] : EOF; };
  if (next() != 'P' || next() != '5') return false;
  int values[3];
  for (int& v : values) {
    int c = next();
    while (c != EOF && (std::isspace(c) || c == '#')) {
      if (c == '#')
        while (c != EOF && c != '\n') c = next();
      c = next();
    }
    if (c == EOF || !std::isdigit(c)) return false;
    long value = 0;
    while (c != EOF && std::isdigit(c)) {
      value = value * 10 + (c - '0');
      if (value > 1'000'000) return false;
      c = next();
    }
    v = int(value);
    if (c == EOF || !std::isspace(c)) return false;  // exactly one whitespace before pixels
  }
  width = values[0];
  height = values[1];
  maxval = values[2];
  header_len = at;
  return width > 0 && height > 0 && maxval > 0 && maxval <= 65535;
}

// Reads exactly `n` bytes (fewer only at the end of the file). -1 on an error.
ssize_t read_fully(int fd, void* out, std::size_t n) {
  std::size_t got = 0;
  while (got < n) {
    const ssize_t r = ::read(fd, static_cast<char*>(out) + got, n - got);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return -1;
    if (r == 0) break;
    got += std::size_t(r);
  }
  return ssize_t(got);
}
}  // namespace

std::string RecordingReader::read_frame(std::size_t i, std::uint8_t* out, int width, int height) const {
  // Hand-written rather than cv::imread, and with open/read rather than fopen (which
  // allocates its FILE and buffer): it runs per frame on the capture thread, reads straight
  // into the pool buffer with no allocation, and must say exactly what is wrong with a
  // broken file. The path is formatted on the stack; strings are built on errors only.
  char path[4096];
  std::snprintf(path, sizeof path, "%s/%s", dir_.c_str(), entries_[i].file.c_str());
  const int fd = ::open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::string(path) + ": " + std::strerror(errno);
  // The header and the first pixels: one read. A header longer than this chunk (a long
  // comment) is refused rather than read a byte at a time.
  unsigned char chunk[4096];
  const ssize_t head = read_fully(fd, chunk, sizeof chunk);
  int w = 0, h = 0, maxval = 0;
  std::size_t header_len = 0;
  std::string err;
  const std::size_t pixels = std::size_t(width) * std::size_t(height);
  if (head < 0) err = std::string(path) + ": " + std::strerror(errno);
  else if (!parse_pgm_header(chunk, std::size_t(head), w, h, maxval, header_len))
    err = std::string(path) + ": not a binary PGM (P5) file (or its header is longer than " +
          std::to_string(sizeof chunk) + " bytes)";
  else if (w != width || h != height)
    err = std::string(path) + ": frame is " + std::to_string(w) + "x" + std::to_string(h) + ", expected " +
          std::to_string(width) + "x" + std::to_string(height);
  else if (maxval <= 255) {
    const std::size_t first = std::min(pixels, std::size_t(head) - header_len);
    std::memcpy(out, chunk + header_len, first);
    if (first < pixels && read_fully(fd, out + first, pixels - first) != ssize_t(pixels - first))
      err = std::string(path) + ": truncated";
  } else {
    // 16-bit big-endian samples, scaled by maxval, converted a chunk at a time.
    std::size_t have = std::size_t(head) - header_len, k = 0;
    std::memmove(chunk, chunk + header_len, have);
    while (k < pixels && err.empty()) {
      const std::size_t pairs = std::min(have / 2, pixels - k);
      for (std::size_t j = 0; j < pairs; ++j, ++k)
        out[k] = std::uint8_t(std::min(255u, ((unsigned(chunk[2 * j]) << 8 | chunk[2 * j + 1]) * 255u) / unsigned(maxval)));
      if (k == pixels) break;
      const std::size_t left = have - 2 * pairs;  // an odd byte waits for its partner
      if (left) chunk[0] = chunk[2 * pairs];
      const ssize_t r = read_fully(fd, chunk + left, sizeof chunk - left);
      if (r <= 0) err = std::string(path) + ": truncated";
      have = left + std::size_t(std::max<ssize_t>(r, 0));
    }
  }
  ::close(fd);
  return err;
}

}  // namespace uvdar::drivers
