// Issue 9 item 6: on a steady scene with N LEDs, local mode reports N tracks: no duplicate
// (one with an ID, one unknown on the same LED) and no coasting ("predicted") track for an
// LED that is still detected. A 7x5 grid of steady UV LEDs, as in the real frames of the
// independent evaluation, rendered with the fake camera's sensor noise.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "fakes/frame_renderer.hpp"
#include "pipeline/camera_pipeline.hpp"

using namespace uvdar;
using namespace uvdar::pipeline;

namespace {
struct CountingReleaser final : BufferReleaser {
  void release(std::uint32_t) override {}
};
}  // namespace

TEST(TrackerSteadyGrid, SevenByFiveLedsGiveExactlyThirtyFiveTracksNoneCoasting) {
  const CodeBook book = CodeBook::builtin_l12();
  std::shared_ptr<const CameraModel> model =
      make_ocam(OcamCalibration::parse(builtin_uvdar_fisheye_calibration(), "builtin").calib);
  fakes::Scene scene;
  scene.transmitters.clear();
  for (int row = 0; row < 5; ++row)
    for (int col = 0; col < 7; ++col) {
      fakes::Glint g;
      g.pixel = {200.0 + 50.0 * col + 0.37 * row, 130.0 + 50.0 * row + 0.21 * col};
      g.peak = 120 + 15 * ((row * 7 + col) % 5);  // a spread of brightness, all well lit
      g.sigma_px = 0.9;
      scene.glints.push_back(g);
    }
  auto scene_model = std::make_shared<fakes::SceneModel>(scene, book, model);
  fakes::FrameRenderer renderer(scene_model);
  const int w = renderer.width(), h = renderer.height();
  std::vector<std::uint8_t> frame(std::size_t(w) * h);
  std::vector<fakes::LedTruth> truth;

  CameraPipelineConfig cfg;
  cfg.width = w;
  cfg.height = h;
  cfg.lossless = true;
  cfg.detector_mode = DetectorMode::kLocal;
  CameraPipeline pipe(cfg, book, model);
  pipe.start();
  CountingReleaser releaser;
  int checked = 0;
  for (std::uint64_t seq = 0; seq < 240; ++seq) {
    renderer.render(seq, frame.data(), truth);
    FrameHandle handle;
    handle.view = {frame.data(), w, h, w};
    handle.meta.trigger_seq = seq;
    handle.meta.exposure_us = 1000;
    handle.releaser = &releaser;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!pipe.submit(handle)) {
      ASSERT_LT(std::chrono::steady_clock::now(), deadline);
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    FrameResult* r = nullptr;
    while (!(r = pipe.results().front())) {
      ASSERT_LT(std::chrono::steady_clock::now(), deadline);
      std::this_thread::yield();
    }
    if (seq >= 30) {  // past the first frames' track births
      ++checked;
      EXPECT_EQ(r->count, 35u) << "seq " << seq << [&] {
        std::string all;
        for (std::uint32_t i = 0; i < r->count; ++i)
          all += " " + std::to_string(r->tracks[i].x) + "," + std::to_string(r->tracks[i].y);
        return all;
      }();
      for (std::uint32_t i = 0; i < r->count; ++i) {
        EXPECT_FALSE(r->tracks[i].predicted) << "coasting track " << r->tracks[i].track_id << " at " << r->tracks[i].x
                                             << "," << r->tracks[i].y << ", seq " << seq;
        for (std::uint32_t j = i + 1; j < r->count; ++j) {
          const float dx = r->tracks[i].x - r->tracks[j].x, dy = r->tracks[i].y - r->tracks[j].y;
          EXPECT_GT(dx * dx + dy * dy, 9.f) << "two tracks on one LED, seq " << seq;
        }
      }
    }
    pipe.results().pop();
    if (::testing::Test::HasFailure()) break;  // one frame's failures say it all
  }
  pipe.stop();
  EXPECT_EQ(checked, 210);
}
