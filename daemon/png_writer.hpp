#pragma once
// Grey images to PNG in memory (libpng's simplified API, fastest compression): the live
// view's frames. libpng is already the daemon's mask reader, so this adds no library.
#include <cstdint>
#include <string>
#include <vector>

namespace uvdar::daemon {

// Encodes width x height 8-bit grey pixels (rows `stride` bytes apart) into `out`, reusing
// its storage. Returns an error, or empty.
std::string encode_grey_png(const std::uint8_t* pixels, int width, int height, int stride, std::vector<std::uint8_t>& out);

}  // namespace uvdar::daemon
