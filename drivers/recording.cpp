#include "drivers/recording.hpp"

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

std::string RecordingReader::read_frame(std::size_t i, std::uint8_t* out, int width, int height) const {
  // Hand-written rather than cv::imread: it reads straight into a pool buffer with no
  // allocation, and it must say exactly what is wrong with a broken file.
  char path[4096];
  std::snprintf(path, sizeof path, "%s/%s", dir_.c_str(), entries_[i].file.c_str());
  std::FILE* f = std::fopen(path, "rb");
  if (!f) return std::string(path) + ": " + std::strerror(errno);
  int w = 0, h = 0, maxval = 0;
  std::string err;
  if (!read_pgm_header(f, w, h, maxval)) err = std::string(path) + ": not a binary PGM (P5) file";
  else if (w != width || h != height)
    err = std::string(path) + ": frame is " + std::to_string(w) + "x" + std::to_string(h) + ", expected " +
          std::to_string(width) + "x" + std::to_string(height);
  else if (maxval <= 255) {
    if (std::fread(out, 1, std::size_t(w) * h, f) != std::size_t(w) * h) err = std::string(path) + ": truncated";
  } else {
    std::uint8_t px[2];
    for (std::size_t k = 0; k < std::size_t(w) * h && err.empty(); ++k) {
      if (std::fread(px, 1, 2, f) != 2) err = std::string(path) + ": truncated";
      else out[k] = std::uint8_t(std::min(255u, ((unsigned(px[0]) << 8 | px[1]) * 255u) / unsigned(maxval)));
    }
  }
  std::fclose(f);
  return err;
}

}  // namespace uvdar::drivers
