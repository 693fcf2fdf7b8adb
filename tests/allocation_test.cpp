// Proves the steady state allocates nothing: every operator new in the process is counted
// while 1,000 frames go through the fake camera, the capture loop, the detector, the
// tracker and the datagram encoder, after a warm-up.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <thread>

#include "daemon/capture_loop.hpp"
#include "drivers/time_util.hpp"
#include "fakes/fake_camera.hpp"
#include "fakes/fake_clock.hpp"
#include "protocol/wire.hpp"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<std::uint64_t> g_allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace uvdar;

TEST(Allocation, SteadyStateAllocatesNothingPerFrame) {
  auto calib = pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "b");
  std::shared_ptr<const pipeline::CameraModel> model = pipeline::make_ocam(calib.calib);
  const pipeline::CodeBook codes = pipeline::CodeBook::builtin_l12();
  auto scene = std::make_shared<fakes::SceneModel>(fakes::builtin_scene(), codes, model);
  drivers::CameraSpec spec;
  spec.options = fakes::FakeCameraOptions{scene};
  std::string err;
  auto camera = fakes::make_fake_camera(spec, err);
  ASSERT_TRUE(camera) << err;
  drivers::CameraSettings settings;
  ASSERT_EQ(camera->configure(settings), "");
  fakes::FakeClock clock(60, {true});
  pipeline::CameraPipelineConfig pc;
  pipeline::CameraPipeline pipe(pc, codes, model);
  pipe.start();
  daemon::CaptureLoop capture(*camera, &clock, pipe, 0);
  capture.start(false);
  while (capture.counters().state.load() != protocol::CameraState::kStreaming)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));

  protocol::Datagram datagram;
  std::array<protocol::TargetRecord, pipeline::kMaxTracks> targets;
  std::uint64_t decoded = 0, results = 0;
  // One frame at a time, like a 60 Hz clock would pace it (but faster).
  auto run_frames = [&](std::uint64_t first, std::uint64_t count) {
    for (std::uint64_t seq = first; seq < first + count; ++seq) {
      (void)clock.inject(drivers::mono_ns());
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
      bool got = false;
      while (!got && std::chrono::steady_clock::now() < deadline) {
        pipeline::FrameResult* r = pipe.results().front();
        if (!r) {
          std::this_thread::yield();
          continue;
        }
        protocol::FrameReportHeader h;
        h.trigger_seq = r->meta.trigger_seq;
        for (std::uint32_t i = 0; i < r->count; ++i) {
          targets[i].track_id = r->tracks[i].track_id;
          targets[i].signal_id = r->tracks[i].signal;
          decoded += r->tracks[i].signal >= 0;
        }
        const std::span<const protocol::TargetRecord> all(targets.data(), r->count);
        for (std::size_t part = 0; part < protocol::frame_report_parts(r->count); ++part)
          (void)protocol::encode_frame_report_part(datagram, 0, h, all, part);
        ++results;
        pipe.results().pop();
        got = true;
      }
    }
  };
  run_frames(0, 200);  // warm-up: first tracks, first decodes
  g_allocations = 0;
  g_counting = true;
  run_frames(200, 1000);
  g_counting = false;
  const std::uint64_t allocations = g_allocations.load();
  capture.stop();
  pipe.stop();
  EXPECT_EQ(results, 1200u);
  EXPECT_GT(decoded, 3000u) << "the frames really carried decodable LEDs";
  EXPECT_EQ(allocations, 0u) << "heap allocations during 1,000 steady-state frames";
}
