#include "daemon/png_writer.hpp"

#include <png.h>

namespace uvdar::daemon {

std::string encode_grey_png(const std::uint8_t* pixels, int width, int height, int stride, std::vector<std::uint8_t>& out) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  image.width = png_uint_32(width);
  image.height = png_uint_32(height);
  image.format = PNG_FORMAT_GRAY;
  image.flags = PNG_IMAGE_FLAG_FAST;  // the page wants the frame soon, not small
  png_alloc_size_t size = PNG_IMAGE_PNG_SIZE_MAX(image);
  out.resize(size);
  if (!png_image_write_to_memory(&image, out.data(), &size, 0, pixels, stride, nullptr)) {
    const std::string why = image.message;
    png_image_free(&image);
    out.clear();
    return "PNG encoding failed: " + why;
  }
  out.resize(size);
  return {};
}

}  // namespace uvdar::daemon
