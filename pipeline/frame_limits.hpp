#pragma once
// The largest frame the daemon accepts from any source (a camera's configured or reported
// size, a calibration, a recording). Every stage allocates per-frame buffers at start
// (frame pools, masks, detector scratch), so a size read from a file or a device must be
// checked before anything is allocated: a PGM header claiming 1000000x1000000 must be an
// error message, not std::bad_alloc.
#include <cstdint>
#include <string>

namespace uvdar::pipeline {

// 16384 on a side and 64 Mpx: four times the largest global-shutter sensors UVDAR uses
// (5 Mpx), yet 64 pool buffers of it still fit a drone computer's address space.
inline constexpr int kMaxFrameSide = 16384;
inline constexpr std::int64_t kMaxFramePixels = std::int64_t(64) << 20;

// Empty if width x height is a usable frame size; otherwise what is wrong, for an error
// message that goes on with where the size came from.
inline std::string frame_size_error(std::int64_t width, std::int64_t height) {
  if (width < 1 || height < 1)
    return "frame size " + std::to_string(width) + "x" + std::to_string(height) + " is empty";
  if (width > kMaxFrameSide || height > kMaxFrameSide || width * height > kMaxFramePixels)
    return "frame size " + std::to_string(width) + "x" + std::to_string(height) + " exceeds the limit (" +
           std::to_string(kMaxFrameSide) + " pixels a side, " + std::to_string(kMaxFramePixels >> 20) + " Mpx)";
  return {};
}

}  // namespace uvdar::pipeline
