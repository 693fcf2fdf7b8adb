// The V4L2 camera against a simulated sensor behind the V4l2Io seam (no /dev/video can
// exist here): formats, controls, zero-copy mmap frames, 10-bit conversion, broken and
// dropped frames as gaps, hardware-trigger pairing, and a device that vanishes and returns.
#include <gtest/gtest.h>
#include <linux/videodev2.h>
#include <poll.h>

#include <cstring>
#include <filesystem>
#include <map>
#include <thread>

#include "drivers/time_util.hpp"
#include "drivers/v4l2/v4l2_camera.hpp"
#include "fakes/fake_v4l2.hpp"

using namespace uvdar;
using drivers::AcquireResult;
using drivers::TriggerMode;

namespace {

struct Rig {
  std::shared_ptr<fakes::FakeV4l2Device> dev;
  std::unique_ptr<drivers::Camera> cam;
  drivers::CameraSettings settings;

  explicit Rig(TriggerMode mode = TriggerMode::kFreeRun, fakes::FakeV4l2Config cfg = {}, std::string pixel = "Mono8") {
    dev = std::make_shared<fakes::FakeV4l2Device>(cfg);
    drivers::CameraSpec spec;
    spec.id = 3;
    spec.backend = "v4l2";
    spec.buffers = 4;
    drivers::v4l2::V4l2Options o;
    o.io = dev;
    o.trigger_control = "trigger_mode";
    o.reopen_min_ms = 20;
    spec.options = o;
    std::string err;
    cam = drivers::v4l2::make_v4l2_camera(spec, err);
    settings.pixel_format = pixel;
    settings.trigger = mode;
    settings.exposure_us = 1500;
    settings.trigger_rate_hz = 60;
  }
  bool wait_readable(int ms = 10'000) {  // returns at once when readable: generous for a loaded machine
    pollfd p{cam->event_fd(), POLLIN, 0};
    return ::poll(&p, 1, ms) == 1;
  }
};


}  // namespace

TEST(V4l2Camera, ValidatesFormatsTriggerAndControls) {
  {
    Rig r(TriggerMode::kFreeRun, {}, "Mono12");
    auto v = r.cam->validate(r.settings);
    EXPECT_EQ(v.status, drivers::Validation::Status::kInvalid);
    ASSERT_FALSE(v.notes.empty());
    EXPECT_NE(v.notes[0].find("it offers GREY, Y10 "), std::string::npos) << v.notes[0];
  }
  {
    Rig r(TriggerMode::kSoftware);
    EXPECT_EQ(r.cam->validate(r.settings).status, drivers::Validation::Status::kInvalid) << "no software trigger in V4L2";
  }
  {
    fakes::FakeV4l2Config c;
    c.has_trigger_control = false;
    Rig r(TriggerMode::kHardware, c);
    auto v = r.cam->validate(r.settings);
    EXPECT_EQ(v.status, drivers::Validation::Status::kInvalid);
    EXPECT_NE(v.notes.back().find("no control named 'trigger_mode'"), std::string::npos) << v.notes.back();
  }
  {
    fakes::FakeV4l2Config c;
    c.path = "/dev/video5";
    Rig r(TriggerMode::kFreeRun, c);
    auto v = r.cam->validate(r.settings);
    EXPECT_EQ(v.status, drivers::Validation::Status::kInvalid);
    EXPECT_NE(v.notes[0].find("cannot open /dev/video0"), std::string::npos) << v.notes[0];
  }
}

TEST(V4l2Camera, FreeRunFramesAreZeroCopyAndNumberedByTheDriver) {
  Rig r;
  ASSERT_EQ(r.cam->validate(r.settings).status, drivers::Validation::Status::kValid);
  ASSERT_EQ(r.cam->configure(r.settings), "");
  EXPECT_EQ(r.dev->control("Exposure Time, Absolute"), 15) << "1500 us in the control's 100 us units";
  EXPECT_EQ(r.dev->control("Auto Exposure"), V4L2_EXPOSURE_MANUAL);
  EXPECT_EQ(r.dev->control("Trigger Mode"), 0) << "free-run switches the sensor's trigger off";
  ASSERT_EQ(r.cam->start(), "");
  EXPECT_EQ(r.cam->width(), 752);
  EXPECT_TRUE(r.dev->streaming());
  EXPECT_EQ(r.dev->queued(), 4u);

  pipeline::FrameHandle f;
  drivers::CameraEvent ev;
  EXPECT_EQ(r.cam->acquire(f, ev), AcquireResult::kNothing);
  const std::uint8_t* where = nullptr;
  ASSERT_TRUE(r.dev->produce([&](std::uint8_t* d, std::size_t n, std::uint32_t) { std::fill(d, d + n, 77); where = d; }, 123'000'000));
  ASSERT_TRUE(r.wait_readable());
  ASSERT_EQ(r.cam->acquire(f, ev), AcquireResult::kFrame);
  EXPECT_EQ(f.view.data, where) << "the frame is the driver's buffer, not a copy";
  EXPECT_EQ(f.view.data[1000], 77);
  EXPECT_EQ(f.meta.trigger_seq, 0u);
  EXPECT_EQ(f.meta.t_trigger_mono_ns, 123'000'000) << "the driver's monotonic timestamp";
  EXPECT_EQ(f.meta.camera_id, 3);
  EXPECT_EQ(r.dev->queued(), 3u);
  f.release();
  EXPECT_EQ(r.dev->queued(), 4u) << "release queues the buffer back";

  // A frame flagged by the driver, a short one, and a frame dropped with no buffer queued.
  ASSERT_TRUE(r.dev->produce([](std::uint8_t*, std::size_t, std::uint32_t) {}, 140'000'000, true));
  ASSERT_TRUE(r.dev->produce([](std::uint8_t*, std::size_t, std::uint32_t) {}, 157'000'000, false, 100));
  ASSERT_EQ(r.cam->acquire(f, ev), AcquireResult::kBadFrame);
  ASSERT_EQ(r.cam->acquire(f, ev), AcquireResult::kBadFrame);
  EXPECT_EQ(r.dev->queued(), 4u) << "bad buffers go straight back";
  ASSERT_TRUE(r.dev->produce([](std::uint8_t* d, std::size_t n, std::uint32_t) { std::fill(d, d + n, 5); }, 174'000'000));
  ASSERT_EQ(r.cam->acquire(f, ev), AcquireResult::kFrame);
  EXPECT_EQ(f.meta.trigger_seq, 3u) << "the broken frames' numbers are gaps";
  f.release();
  r.cam->stop();
  EXPECT_FALSE(r.dev->streaming());
}

TEST(V4l2Camera, TenBitFramesAreShiftedToEightBits) {
  Rig r(TriggerMode::kFreeRun, {}, "Mono10");
  ASSERT_EQ(r.cam->validate(r.settings).status, drivers::Validation::Status::kValid);
  ASSERT_EQ(r.cam->configure(r.settings), "");
  ASSERT_EQ(r.cam->start(), "");
  EXPECT_EQ(r.dev->pixel_format(), V4L2_PIX_FMT_Y10);
  ASSERT_TRUE(r.dev->produce(
      [](std::uint8_t* d, std::size_t n, std::uint32_t) {
        auto* p = reinterpret_cast<std::uint16_t*>(d);
        for (std::size_t i = 0; i < n / 2; ++i) p[i] = std::uint16_t(i % 1024);
      },
      1'000'000));
  pipeline::FrameHandle f;
  drivers::CameraEvent ev;
  ASSERT_EQ(r.cam->acquire(f, ev), AcquireResult::kFrame);
  EXPECT_EQ(f.view.stride, 752);
  EXPECT_EQ(f.view.data[0], 0);
  EXPECT_EQ(f.view.data[1023], 255);
  EXPECT_EQ(f.view.data[512], 128);
  f.release();
}

TEST(V4l2Camera, HardwareTriggerPairsFramesWithClockEdges) {
  Rig r(TriggerMode::kHardware);
  ASSERT_EQ(r.cam->validate(r.settings).status, drivers::Validation::Status::kValid);
  ASSERT_EQ(r.cam->configure(r.settings), "");
  EXPECT_EQ(r.dev->control("Trigger Mode"), 1);
  ASSERT_EQ(r.cam->start(), "");
  const std::int64_t P = 16'666'667, t0 = 2'000'000'000;
  pipeline::FrameHandle f;
  drivers::CameraEvent ev;
  std::vector<std::uint64_t> seqs;
  for (std::uint64_t s = 10; s < 20; ++s) {
    r.cam->trigger({drivers::EdgeKind::kFalling, t0 + std::int64_t(s) * P, s});
    if (s == 14) continue;  // this frame never comes
    // End-of-frame timestamps: exposure + readout after the edge.
    ASSERT_TRUE(r.dev->produce([](std::uint8_t*, std::size_t, std::uint32_t) {}, t0 + std::int64_t(s) * P + 6'000'000));
    ASSERT_EQ(r.cam->acquire(f, ev), AcquireResult::kFrame);
    seqs.push_back(f.meta.trigger_seq);
    EXPECT_EQ(f.meta.t_trigger_mono_ns, t0 + std::int64_t(s) * P) << "stamped with its edge's time";
    f.release();
  }
  EXPECT_EQ(seqs, (std::vector<std::uint64_t>{10, 11, 12, 13, 15, 16, 17, 18, 19}));
  EXPECT_EQ(r.cam->health().edges_without_frame, 1u);
  EXPECT_EQ(r.cam->health().frames_without_edge, 0u);
}

TEST(V4l2Camera, AVanishedDeviceIsReportedAndReopenedWhileHeldFramesStayValid) {
  Rig r;
  ASSERT_EQ(r.cam->validate(r.settings).status, drivers::Validation::Status::kValid);
  ASSERT_EQ(r.cam->configure(r.settings), "");
  ASSERT_EQ(r.cam->start(), "");
  pipeline::FrameHandle held, f;
  drivers::CameraEvent ev;
  ASSERT_TRUE(r.dev->produce([](std::uint8_t* d, std::size_t n, std::uint32_t) { std::fill(d, d + n, 9); }, 1'000'000));
  ASSERT_EQ(r.cam->acquire(held, ev), AcquireResult::kFrame);

  r.dev->unplug();
  ASSERT_TRUE(r.wait_readable());
  ASSERT_EQ(r.cam->acquire(f, ev), AcquireResult::kEvent);
  EXPECT_EQ(ev.kind, drivers::CameraEventKind::kDisconnected);
  EXPECT_NE(ev.message.find("/dev/video0 lost"), std::string::npos) << ev.message;
  EXPECT_EQ(held.view.data[100], 9) << "a frame the pipeline still holds stays mapped";
  // Back-off retries fail while it is gone...
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  for (int i = 0; i < 5; ++i) EXPECT_NE(r.cam->acquire(f, ev), AcquireResult::kFrame);
  const int opens_while_gone = r.dev->opens();
  r.dev->replug();
  bool back = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!back && std::chrono::steady_clock::now() < deadline) {
    r.wait_readable(50);
    back = r.cam->acquire(f, ev) == AcquireResult::kEvent && ev.kind == drivers::CameraEventKind::kReconnected;
  }
  ASSERT_TRUE(back);
  EXPECT_GT(r.dev->opens(), opens_while_gone);
  EXPECT_EQ(r.cam->health().reopens, 1u);
  held.release();  // a stale buffer: not queued into the new session
  EXPECT_EQ(r.dev->queued(), 4u);
  ASSERT_TRUE(r.dev->produce([](std::uint8_t* d, std::size_t n, std::uint32_t) { std::fill(d, d + n, 4); }, 9'000'000));
  ASSERT_TRUE(r.wait_readable());
  ASSERT_EQ(r.cam->acquire(f, ev), AcquireResult::kFrame);
  EXPECT_EQ(f.view.data[7], 4);
  f.release();
}

namespace {
// Several simulated devices behind one seam, routed by path (and then by handle).
class DeviceTree final : public drivers::v4l2::V4l2Io {
 public:
  void add(std::shared_ptr<fakes::FakeV4l2Device> dev, const std::string& path) { by_path_[path] = std::move(dev); }
  int open(const std::string& path) override {
    const auto it = by_path_.find(path);
    if (it == by_path_.end()) return -ENOENT;
    const int fd = it->second->open(path);
    if (fd >= 0) by_fd_[fd] = it->second;
    return fd;
  }
  void close(int fd) override {
    if (auto it = by_fd_.find(fd); it != by_fd_.end()) {
      it->second->close(fd);
      by_fd_.erase(it);
    }
  }
  int ioctl(int fd, unsigned long request, void* arg) override {
    const auto it = by_fd_.find(fd);
    return it == by_fd_.end() ? -EBADF : it->second->ioctl(fd, request, arg);
  }
  void* mmap(std::size_t, int, off_t) override { return nullptr; }
  void munmap(void*, std::size_t) override {}
  [[nodiscard]] std::size_t open_handles() const { return by_fd_.size(); }

 private:
  std::map<std::string, std::shared_ptr<fakes::FakeV4l2Device>> by_path_;
  std::map<int, std::shared_ptr<fakes::FakeV4l2Device>> by_fd_;
};

std::shared_ptr<fakes::FakeV4l2Device> fake_at(const std::string& path, std::vector<std::uint32_t> formats) {
  fakes::FakeV4l2Config c;
  c.path = path;
  c.formats = std::move(formats);
  return std::make_shared<fakes::FakeV4l2Device>(c);
}
}  // namespace

// One line per device: its card and driver and the mono formats it offers (by the names
// pixel_format takes), or that it has none, or why it could not be opened.
TEST(V4l2Camera, ListsEachDeviceWithItsMonoFormatsOrWhyNot) {
  DeviceTree tree;
  tree.add(fake_at("/dev/video0", {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_Y10, V4L2_PIX_FMT_Y16}), "/dev/video0");
  tree.add(fake_at("/dev/video1", {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG}), "/dev/video1");
  auto unplugged = fake_at("/dev/video3", {V4L2_PIX_FMT_Y12});
  unplugged->unplug();
  tree.add(unplugged, "/dev/video3");
  const auto lines = drivers::v4l2::list_v4l2_devices(tree, {"/dev/video0", "/dev/video1", "/dev/video2", "/dev/video3"});
  const std::vector<std::string> want = {
      "/dev/video0: Fake global-shutter UV sensor (fake-mono), Mono8, Mono10, Mono16",
      "/dev/video1: Fake global-shutter UV sensor (fake-mono), no mono format",
      "/dev/video2: cannot open: " + std::string(std::strerror(ENOENT)) +
          " (no such device: `uvdar-rx --list-devices` lists them)",
      "/dev/video3: cannot open: " + std::string(std::strerror(ENOENT)) +
          " (no such device: `uvdar-rx --list-devices` lists them)",
  };
  EXPECT_EQ(lines, want);
  EXPECT_EQ(tree.open_handles(), 0u) << "every device it opened is closed again";
}

TEST(V4l2Camera, ListsNoDevicesHereWithAReason) {
  for (const auto& e : std::filesystem::directory_iterator("/dev"))
    if (e.path().filename().string().rfind("video", 0) == 0) GTEST_SKIP() << "this machine has " << e.path();
  auto io = drivers::v4l2::make_kernel_v4l2_io();
  const auto lines = drivers::v4l2::list_v4l2_devices(*io);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0], "no V4L2 devices (/dev/video* does not exist on this machine)");
}
