#include "daemon/mask_image.hpp"

#include <png.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include "drivers/recording.hpp"
#include "pipeline/frame_limits.hpp"

namespace uvdar::daemon {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

std::string read_png(const std::string& path, MaskImage& out) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str())) return std::string("not a readable PNG: ") + image.message;
  if (std::string err = pipeline::frame_size_error(image.width, image.height); !err.empty()) {
    png_image_free(&image);
    return err;
  }
  image.format = PNG_FORMAT_GRAY;  // colour or 16-bit PNGs are converted to 8-bit grey
  out.width = int(image.width);
  out.height = int(image.height);
  out.pixels.assign(PNG_IMAGE_SIZE(image), 0);
  if (!png_image_finish_read(&image, nullptr, out.pixels.data(), 0, nullptr)) {
    const std::string why = image.message;
    png_image_free(&image);
    return "broken PNG: " + why;
  }
  return {};
}

std::string read_pgm(const std::string& path, MaskImage& out) {
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "rb"));
  if (!f) return std::strerror(errno);
  int w = 0, h = 0, maxval = 0;
  if (!drivers::read_pgm_header(f.get(), w, h, maxval)) return "not a binary PGM (P5) header";
  if (std::string err = pipeline::frame_size_error(w, h); !err.empty()) return err;
  const std::size_t n = std::size_t(w) * std::size_t(h), bytes = maxval > 255 ? 2 : 1;
  std::vector<std::uint8_t> raw(n * bytes);
  if (std::fread(raw.data(), 1, raw.size(), f.get()) != raw.size())
    return "the PGM ends before its " + std::to_string(w) + "x" + std::to_string(h) + " pixels";
  out.width = w;
  out.height = h;
  out.pixels.resize(n);
  // A mask only tells 0 from not 0: a 16-bit sample is kept where either byte is set.
  for (std::size_t i = 0; i < n; ++i)
    out.pixels[i] = bytes == 1 ? raw[i] : (raw[2 * i] | raw[2 * i + 1]) ? 255 : 0;
  return {};
}

}  // namespace

std::string read_mask_image(const std::string& path, MaskImage& out) {
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "rb"));
  if (!f) return std::strerror(errno);
  unsigned char magic[8] = {};
  const std::size_t got = std::fread(magic, 1, sizeof magic, f.get());
  f.reset();
  if (got == sizeof magic && png_sig_cmp(magic, 0, sizeof magic) == 0) return read_png(path, out);
  if (got >= 2 && magic[0] == 'P' && magic[1] == '5') return read_pgm(path, out);
  return "neither a PNG nor a binary PGM (P5)";
}

}  // namespace uvdar::daemon
