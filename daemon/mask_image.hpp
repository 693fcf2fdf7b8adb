#pragma once
// Reads a camera's detection mask (camera.mask): an 8-bit grey PNG or a binary PGM, where 0
// means "ignore this pixel". PNG through libpng and PGM through the recording reader's
// header parser, not OpenCV's imgcodecs: that module alone pulled GDAL, HDF5, poppler and
// MariaDB's client into the daemon (159 shared libraries) to read one image at start-up.
#include <cstdint>
#include <string>
#include <vector>

namespace uvdar::daemon {

struct MaskImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> pixels;  // row-major, width * height, 0 = masked out
};

// Empty on success; otherwise what is wrong with the file, for the config error.
std::string read_mask_image(const std::string& path, MaskImage& out);

}  // namespace uvdar::daemon
