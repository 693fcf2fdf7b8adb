#pragma once
// Renders a SceneModel frame: background (sky level, low-frequency clutter that may drift,
// a saturated sun with its halo, a fixed per-pixel pattern; a variant's gradient, texture,
// horizon, column offsets and hot pixels), glints (steady or flickering), every LED as a
// point-spread function (fakes/psf.hpp) scaled by its on-fraction, then sensor noise (shot,
// read, per-row) and 8-bit saturation.
//
// Everything is sized at construction; render() allocates nothing. Deterministic: the same
// scene seed and sequence number give the same frame.
// Thread-bound.
#include <cstdint>
#include <memory>
#include <vector>

#include "fakes/scene.hpp"

namespace uvdar::fakes {

class FrameRenderer {
 public:
  explicit FrameRenderer(std::shared_ptr<const SceneModel> scene);

  // Writes frame `seq` (width*height bytes, row-major) and its ground truth.
  void render(std::uint64_t seq, std::uint8_t* out, std::vector<LedTruth>& truth);

  // The noiseless background (sky, sun halo, clutter as at t = 0, variant layers) around
  // pixel (cx, cy), without any LED or glint: what the LED's shot noise rides on.
  [[nodiscard]] double background_at(double cx, double cy) const;

  [[nodiscard]] int width() const { return w_; }
  [[nodiscard]] int height() const { return h_; }
  [[nodiscard]] const SceneModel& scene() const { return *scene_; }

 private:
  void add_spot(double cx, double cy, double amplitude, double sigma);
  // One LED through the lens (fakes/psf.hpp), at its calibrated amplitude.
  void add_psf(double cx, double cy, double amplitude);
  // The static background and sensor layers of a variant (fakes/variant.cpp).
  void add_variant_layers();

  std::shared_ptr<const SceneModel> scene_;
  int w_, h_;
  int clutter_w_;                       // clutter texture is wider than the frame when it drifts
  std::vector<float> base_;             // level + sun + halo + fixed pattern
  std::vector<float> clutter_;          // clutter_w_ x h_
  std::vector<float> work_;             // this frame, before noise
  std::vector<float> row_offset_;
  std::vector<float> normal_table_;     // N(0,1) samples, indexed from a per-frame offset
};

}  // namespace uvdar::fakes
