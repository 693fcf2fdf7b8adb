#include <gtest/gtest.h>
#include <poll.h>

#include <cmath>

#include "drivers/backend_registry.hpp"
#include "drivers/time_util.hpp"
#include "fakes/fake_camera.hpp"
#include "fakes/fake_clock.hpp"
#include "pipeline/static_detector.hpp"

using namespace uvdar;

TEST(FakeClock, ManualEdgesThroughThePollableFd) {
  fakes::FakeClock clock(60, {true});
  ASSERT_EQ(clock.start(), "");
  drivers::ClockEdge e;
  EXPECT_FALSE(clock.read(e));
  ASSERT_TRUE(clock.inject(1000));
  ASSERT_TRUE(clock.inject(2000, 3));  // three edges the kernel never delivered
  pollfd p{clock.fd(), POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 100), 1);
  ASSERT_TRUE(clock.read(e));
  EXPECT_EQ(e.seq, 0u);
  EXPECT_EQ(e.t_mono_ns, 1000);
  ASSERT_TRUE(clock.read(e));
  EXPECT_EQ(e.seq, 4u);
  EXPECT_EQ(clock.missed_edges(), 3u);
  EXPECT_FALSE(clock.read(e));
}

TEST(FakeClock, TimerEdgesAtTheNominalRate) {
  fakes::FakeClock clock(200, {});
  ASSERT_EQ(clock.start(), "");
  std::vector<drivers::ClockEdge> edges;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd p{clock.fd(), POLLIN, 0};
    if (::poll(&p, 1, 50) > 0) {
      drivers::ClockEdge e;
      while (clock.read(e)) edges.push_back(e);
    }
  }
  ASSERT_GE(edges.size(), 40u);
  ASSERT_LE(edges.size(), 70u);
  for (std::size_t i = 1; i < edges.size(); ++i) {
    EXPECT_EQ(edges[i].seq, edges[i - 1].seq + 1);
    EXPECT_EQ(edges[i].t_mono_ns - edges[i - 1].t_mono_ns, 5'000'000);
  }
}

TEST(FakeCamera, RendersTheSceneWhereTheCalibrationSaysAndStampsTheEdge) {
  auto calib = pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "b");
  std::shared_ptr<const pipeline::CameraModel> model = pipeline::make_ocam(calib.calib);
  auto scene = std::make_shared<fakes::SceneModel>(fakes::builtin_scene(), pipeline::CodeBook::builtin_l12(), model);
  drivers::BackendRegistry reg;
  fakes::register_fake_backends(reg);
  drivers::CameraSpec spec;
  spec.backend = "fake";
  spec.options = fakes::FakeCameraOptions{scene};
  std::string err;
  auto cam = reg.create_camera(spec, err);
  ASSERT_TRUE(cam) << err;
  drivers::CameraSettings s;
  s.trigger = drivers::TriggerMode::kHardware;
  const drivers::Validation v = cam->validate(s);
  EXPECT_EQ(v.status, drivers::Validation::Status::kAdjusted) << "no trigger input on a fake";
  EXPECT_EQ(s.trigger, drivers::TriggerMode::kSoftware);
  ASSERT_EQ(cam->configure(s), "");
  ASSERT_EQ(cam->start(), "");
  pipeline::StaticDetector det({}, cam->width(), cam->height());
  std::vector<fakes::LedTruth> truth;
  int matched = 0, expected = 0;
  for (std::uint64_t seq = 10; seq < 22; ++seq) {
    cam->trigger({drivers::EdgeKind::kRising, 123456 + std::int64_t(seq), seq});
    pipeline::FrameHandle f;
    drivers::CameraEvent ev;
    ASSERT_EQ(cam->acquire(f, ev), drivers::AcquireResult::kFrame);
    EXPECT_EQ(f.meta.trigger_seq, seq);
    EXPECT_EQ(f.meta.t_trigger_mono_ns, 123456 + std::int64_t(seq));
    pipeline::DetectedFrame d;
    det.detect(f.view, d);
    f.release();
    scene->leds(seq, truth);
    for (const auto& led : truth) {
      if (!led.on || led.peak < 100 || !led.in_image) continue;
      ++expected;
      for (std::uint32_t i = 0; i < d.count; ++i)
        if (std::hypot(d.points[i].x - led.pixel.x(), d.points[i].y - led.pixel.y()) < 0.3) ++matched;
    }
  }
  EXPECT_GT(expected, 20);
  EXPECT_EQ(matched, expected) << "every ON LED detected within 0.3 px of its true pixel";
}

TEST(BackendRegistry, UnknownBackendSaysWhatExists) {
  drivers::BackendRegistry reg;
  drivers::register_builtin_backends(reg);
  fakes::register_fake_backends(reg);
  drivers::CameraSpec spec;
  spec.backend = "aravsi";
  std::string err;
  EXPECT_EQ(reg.create_camera(spec, err), nullptr);
  EXPECT_NE(err.find("fake"), std::string::npos) << err;
  EXPECT_NE(err.find("replay"), std::string::npos) << err;
  spec.backend = "replay";
  EXPECT_EQ(reg.create_camera(spec, err), nullptr);
  EXPECT_NE(err.find("replay.path"), std::string::npos) << err;
}
