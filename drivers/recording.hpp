#pragma once
// The recording format, shared with other tools: a directory holding `frames.csv` whose
// header line is `seq,t_trigger_ns,exposure_us,file` (seq = trigger sequence number, a gap
// means missed triggers; t_trigger_ns = trigger time, CLOCK_REALTIME ns; file = the frame's
// path relative to the directory; further columns are allowed and ignored), and the frames
// as binary PGM (P5), 8-bit (maxval <= 255) or 16-bit (big-endian, maxval <= 65535).
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "pipeline/frame.hpp"

namespace uvdar::drivers {

inline constexpr const char* kFramesCsvHeader = "seq,t_trigger_ns,exposure_us,file";

struct RecordingEntry {
  std::uint64_t seq = 0;
  std::int64_t t_trigger_ns = 0;
  std::uint32_t exposure_us = 0;
  std::string file;
};

class RecordingWriter {
 public:
  ~RecordingWriter();
  // Creates the directory (and parents) and frames.csv. Returns an error, or empty.
  std::string open(const std::string& dir);
  // Writes one 8-bit frame. Returns an error, or empty.
  std::string write(const pipeline::FrameView& frame, std::uint64_t seq, std::int64_t t_trigger_ns,
                    std::uint32_t exposure_us);
  void close();
  [[nodiscard]] std::uint64_t frames_written() const { return written_; }

 private:
  std::string dir_;
  std::FILE* csv_ = nullptr;
  std::uint64_t written_ = 0;
};

class RecordingReader {
 public:
  // Parses frames.csv; errors name the file and line. Returns an error, or empty.
  std::string open(const std::string& dir);
  [[nodiscard]] const std::vector<RecordingEntry>& entries() const { return entries_; }
  [[nodiscard]] const std::string& dir() const { return dir_; }
  // Size of the first frame (all frames must share it); an error if it exceeds
  // pipeline::kMaxFrameSide / kMaxFramePixels.
  std::string probe_size(int& width, int& height) const;
  // Reads frame `i` into `out` (width*height bytes, 8-bit; 16-bit frames are scaled by
  // their maxval). No allocation: it runs on the capture thread.
  std::string read_frame(std::size_t i, std::uint8_t* out, int width, int height) const;

 private:
  std::string dir_;
  std::vector<RecordingEntry> entries_;
};

// PGM header of an open file: leaves the file at the first pixel byte.
bool read_pgm_header(std::FILE* f, int& width, int& height, int& maxval);

}  // namespace uvdar::drivers
