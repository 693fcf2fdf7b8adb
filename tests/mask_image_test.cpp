// camera.mask: read by daemon/mask_image.cpp (libpng and the PGM reader), through the config
// loader the daemon uses, with errors that name the file and the line of the mask key.
#include <gtest/gtest.h>
#include <png.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "daemon/config.hpp"
#include "daemon/mask_image.hpp"
#include "test_util.hpp"

namespace uvdar::daemon {
namespace {

using test::any_starts_with;
using test::joined;

constexpr int kW = 752, kH = 480;  // the fake camera's default calibration

struct TempDir {
  std::filesystem::path path = std::filesystem::temp_directory_path() / ("uvdar-mask-" + std::to_string(::getpid()));
  TempDir() { std::filesystem::create_directories(path); }
  ~TempDir() { std::filesystem::remove_all(path); }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

// A mask with a masked-out block at x 100-199, y 50-99 and a gradient elsewhere (0 only in the block).
std::vector<std::uint8_t> test_mask(int w, int h) {
  std::vector<std::uint8_t> m(std::size_t(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) m[std::size_t(y) * w + x] = (x >= 100 && x < 200 && y >= 50 && y < 100) ? 0 : std::uint8_t(1 + (x + y) % 255);
  return m;
}

void write_png(const std::string& path, const std::vector<std::uint8_t>& px, int w, int h, bool sixteen_bit) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  image.width = png_uint_32(w);
  image.height = png_uint_32(h);
  image.format = sixteen_bit ? PNG_FORMAT_LINEAR_Y : PNG_FORMAT_GRAY;
  if (sixteen_bit) {
    std::vector<png_uint_16> wide(px.size());
    for (std::size_t i = 0; i < px.size(); ++i) wide[i] = png_uint_16(px[i] * 257);
    ASSERT_TRUE(png_image_write_to_file(&image, path.c_str(), 0, wide.data(), 0, nullptr)) << image.message;
  } else {
    ASSERT_TRUE(png_image_write_to_file(&image, path.c_str(), 0, px.data(), 0, nullptr)) << image.message;
  }
}

ConfigResult config_with_mask(const TempDir& dir, const std::string& mask) {
  // Line 4 holds the mask key; the path is relative to the config file's folder.
  return parse_config("[[camera]]\nbackend = \"fake\"\n\nmask = \"" + mask + "\"\n", dir.file("uvdar-rx.toml"));
}

TEST(MaskImage, AGreyPngIsTheCamerasMaskPixelForPixel) {
  TempDir dir;
  const auto want = test_mask(kW, kH);
  write_png(dir.file("mask.png"), want, kW, kH, false);
  const ConfigResult r = config_with_mask(dir, "mask.png");
  ASSERT_TRUE(r.ok()) << joined(r.errors);
  ASSERT_EQ(r.config.cameras.size(), 1u);
  EXPECT_EQ(r.config.cameras[0].mask, want);
}

TEST(MaskImage, SixteenBitPngAndPgmMasksKeepTheirZeros) {
  TempDir dir;
  const auto want = test_mask(kW, kH);
  write_png(dir.file("mask16.png"), want, kW, kH, true);
  MaskImage m;
  ASSERT_EQ(read_mask_image(dir.file("mask16.png"), m), "");
  ASSERT_EQ(m.pixels.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) ASSERT_EQ(m.pixels[i] == 0, want[i] == 0) << "pixel " << i;

  std::ofstream(dir.file("mask.pgm"), std::ios::binary) << "P5\n# a comment\n" << kW << " " << kH << "\n255\n"
                                                        << std::string(want.begin(), want.end());
  const ConfigResult r = config_with_mask(dir, "mask.pgm");
  ASSERT_TRUE(r.ok()) << joined(r.errors);
  EXPECT_EQ(r.config.cameras[0].mask, want);
}

TEST(MaskImage, BadMasksAreConfigErrorsWithFileAndLine) {
  TempDir dir;
  const std::string where = dir.file("uvdar-rx.toml") + ":4: ";
  const auto expect_error = [&](const std::string& mask, const std::string& says) {
    const ConfigResult r = config_with_mask(dir, mask);
    EXPECT_FALSE(r.ok()) << mask;
    EXPECT_TRUE(any_starts_with(r.errors, where)) << joined(r.errors);
    EXPECT_NE(joined(r.errors).find(says), std::string::npos) << mask << ": " << joined(r.errors);
  };
  expect_error("missing.png", "No such file");
  write_png(dir.file("small.png"), test_mask(320, 240), 320, 240, false);
  expect_error("small.png", "mask is 320x240 but the camera is 752x480");
  {
    // A PNG cut short after its header: libpng's complaint, not a crash.
    write_png(dir.file("whole.png"), test_mask(kW, kH), kW, kH, false);
    std::ifstream in(dir.file("whole.png"), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(dir.file("cut.png"), std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  }
  expect_error("cut.png", "broken PNG");
  std::ofstream(dir.file("notes.txt")) << "this is not an image\n";
  expect_error("notes.txt", "neither a PNG nor a binary PGM");
  std::ofstream(dir.file("huge.pgm"), std::ios::binary) << "P5\n1000000 1000000\n255\n";
  expect_error("huge.pgm", "exceeds the limit");
  std::ofstream(dir.file("short.pgm"), std::ios::binary) << "P5\n" << kW << " " << kH << "\n255\n" << std::string(100, '\1');
  expect_error("short.pgm", "ends before");
}

}  // namespace
}  // namespace uvdar::daemon
