// Proves the steady state allocates nothing per frame, thread by thread. The counter
// (alloc_counter.hpp) sees every malloc-family call and every operator new of the process,
// whoever makes it: our code, libstdc++, Eigen, GLib/Aravis, Asio, glibc's fopen.
//
// In this process: the daemon's chain for one camera (camera -> capture thread -> detector
// and tracker threads -> the UdpServer on a network thread -> a client subscribed on
// loopback) with the fake camera, the replay camera and an Aravis camera on the in-process
// fake GigE camera. Under LD_PRELOAD: the real uvdar-rx binary, every one of its threads.
// The capture, detector and tracker threads must make no allocation over hundreds of
// frames after a warm-up; the network and main threads' figures are printed and must stay
// below one per frame.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <thread>

#include "alloc_counter.hpp"
#include "daemon/capture_loop.hpp"
#include "daemon/udp_server.hpp"
#include "daemon_process.hpp"
#include "raw_http.hpp"
#include "drivers/aravis/aravis_camera.hpp"
#include "drivers/recording.hpp"
#include "drivers/replay_camera.hpp"
#include "drivers/time_util.hpp"
#include "fake_gige_camera.hpp"
#include "fakes/fake_camera.hpp"
#include "fakes/fake_clock.hpp"
#include "fakes/frame_renderer.hpp"
#include "pipeline/thread_setup.hpp"
#include "protocol/auth.hpp"
#include "protocol/client.hpp"

using namespace uvdar;
namespace alloc = uvdar::test::alloc;
using namespace std::chrono_literals;

namespace {

// The threads that touch every frame. Each must exist once, and allocate nothing.
constexpr const char* kPerFrameThreads[] = {"uvdar-cap", "uvdar-det", "uvdar-trk"};

bool starts_with(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// `capture_allowance`: allocations the capture thread may make inside a library we cannot
// change (Aravis allocates a GVCP packet for every software-trigger command).
void expect_per_frame_threads_allocate_nothing(const std::vector<alloc::ThreadDelta>& d, const std::string& what,
                                               std::uint64_t capture_allowance = 0) {
  for (const char* prefix : kPerFrameThreads) {
    int found = 0;
    for (const auto& t : d) {
      if (!starts_with(t.name, prefix)) continue;
      ++found;
      EXPECT_LE(t.allocations, starts_with(t.name, "uvdar-cap") ? capture_allowance : 0u)
          << what << ": the " << t.name << " thread allocated in steady state\n"
          << alloc::describe(d);
    }
    EXPECT_EQ(found, 1) << what << ": expected one " << prefix << "* thread\n" << alloc::describe(d);
  }
}

const alloc::ThreadDelta* find_thread(const std::vector<alloc::ThreadDelta>& d, const char* prefix) {
  for (const auto& t : d)
    if (starts_with(t.name, prefix)) return &t;
  return nullptr;
}

struct World {
  pipeline::CodeBook codes = pipeline::CodeBook::builtin_l12();
  std::shared_ptr<const pipeline::CameraModel> model;
  std::shared_ptr<fakes::SceneModel> scene;
  World() {
    auto calib = pipeline::OcamCalibration::parse(pipeline::builtin_uvdar_fisheye_calibration(), "builtin");
    model = pipeline::make_ocam(calib.calib);
    scene = std::make_shared<fakes::SceneModel>(fakes::builtin_scene(), codes, model);
  }
};

// One camera's chain as the daemon builds it, in this process: capture loop, pipeline,
// UdpServer on its own network thread ("uvdar-net", where the daemon has its main
// thread), and a client subscribed on loopback, polled from the test's thread.
class Chain {
 public:
  Chain(drivers::Camera& camera, drivers::TriggerClock* clock, const World& w, bool lossless = false) {
    pipeline::CameraPipelineConfig pc;
    pc.width = camera.width();
    pc.height = camera.height();
    pc.lossless = lossless;
    pipe_ = std::make_unique<pipeline::CameraPipeline>(pc, w.codes, w.model);
    capture_ = std::make_unique<daemon::CaptureLoop>(camera, clock, *pipe_, 0);
    daemon::NetworkConfig nc;
    nc.bind = "127.0.0.1";
    nc.port = 0;
    server_ = std::make_unique<daemon::UdpServer>(io_, nc,
                                                  std::vector<daemon::CameraChannel>{{pipe_.get(), capture_.get(), false}});
  }
  ~Chain() {
    capture_->stop();
    pipe_->stop();
    io_.stop();
    if (net_.joinable()) net_.join();
    server_->close();
  }

  std::string start() {
    if (std::string e = server_->open(); !e.empty()) return e;
    net_ = std::thread([this] {
      pipeline::name_this_thread("uvdar-net");
      io_.run();
    });
    if (std::string w = pipe_->start(); !w.empty()) return w;
    capture_->start(false);
    protocol::ClientOptions o;
    o.daemon_port = server_->port();
    o.lease_ms = 30'000;
    client_ = std::make_unique<protocol::Client>(o);
    return client_->open();
  }

  // Polls the client once for up to `timeout`; counts frame reports and decoded targets.
  void pump(std::chrono::milliseconds timeout) {
    auto ev = client_->poll(timeout);
    if (!ev) return;
    if (auto* r = std::get_if<protocol::FrameReport>(&*ev)) {
      ++reports_;
      for (const auto& t : r->targets) decoded_ += t.signal_id >= 0;
    }
  }

  [[nodiscard]] std::uint64_t frames() const { return pipe_->counters().frames_tracked.load(); }
  [[nodiscard]] std::uint64_t reports() const { return reports_; }
  [[nodiscard]] std::uint64_t decoded() const { return decoded_; }
  [[nodiscard]] const daemon::CaptureLoop& capture() const { return *capture_; }

 private:
  boost::asio::io_context io_;
  std::unique_ptr<pipeline::CameraPipeline> pipe_;
  std::unique_ptr<daemon::CaptureLoop> capture_;
  std::unique_ptr<daemon::UdpServer> server_;
  std::thread net_;
  std::unique_ptr<protocol::Client> client_;
  std::uint64_t reports_ = 0, decoded_ = 0;
};

struct Window {
  std::vector<alloc::ThreadDelta> deltas;
  std::uint64_t frames = 0, reports = 0, decoded = 0;
  double seconds = 0;
};

// Runs `warmup` frames through the chain, then counts allocations per thread over the next
// `frames`. `drive` makes frames come (or just waits for them) and pumps the client.
template <typename Drive>
Window measure(Chain& chain, std::uint64_t warmup, std::uint64_t frames, Drive drive) {
  auto run_until = [&](std::uint64_t target) {
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (chain.frames() < target && std::chrono::steady_clock::now() < deadline) drive();
    return chain.frames() >= target;
  };
  Window w;
  EXPECT_TRUE(run_until(warmup)) << "warm-up: " << chain.frames() << " of " << warmup << " frames";
  const auto before = alloc::snapshot();
  const std::uint64_t f0 = chain.frames(), r0 = chain.reports(), d0 = chain.decoded();
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(run_until(f0 + frames)) << "window: " << chain.frames() - f0 << " of " << frames << " frames";
  const auto after = alloc::snapshot();
  w.frames = chain.frames() - f0;
  w.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  w.reports = chain.reports() - r0;
  w.decoded = chain.decoded() - d0;
  w.deltas = alloc::difference(before, after);
  return w;
}

// The network thread serves every frame (a report per frame) and, once a second, the
// status datagram: it must make fewer allocations than there are frames.
void check_and_print(const Window& w, const std::string& what, std::uint64_t capture_allowance = 0) {
  expect_per_frame_threads_allocate_nothing(w.deltas, what, capture_allowance);
  const alloc::ThreadDelta* net = find_thread(w.deltas, "uvdar-net");
  ASSERT_NE(net, nullptr) << alloc::describe(w.deltas);
  EXPECT_GT(w.reports, w.frames / 2) << what << ": the subscriber received the reports";
  EXPECT_LT(net->allocations, w.frames) << what << ": the network thread allocates per frame\n"
                                        << alloc::describe(w.deltas);
  std::printf("%s (%s): %llu frames in %.1f s, %llu reports received, %llu decoded targets\n%s", what.c_str(),
              alloc::mode().c_str(), (unsigned long long)w.frames, w.seconds, (unsigned long long)w.reports,
              (unsigned long long)w.decoded, alloc::describe(w.deltas).c_str());
  ::testing::Test::RecordProperty("network_thread_allocations", std::to_string(net->allocations));
  ::testing::Test::RecordProperty("window_frames", std::to_string(w.frames));
}

// A recording of `distinct` rendered frames of the built-in scene, listed `repeats` times
// at `rate_hz` (the files are reused: 48 frames are 17 MB, 1200 would be 430 MB).
std::string make_recording(const World& world, const std::string& name, int distinct, int repeats, double rate_hz) {
  const std::string dir = test::temp_path(name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  fakes::FrameRenderer renderer(world.scene);
  std::vector<std::uint8_t> px(std::size_t(renderer.width()) * renderer.height());
  std::vector<fakes::LedTruth> truth;
  for (int k = 0; k < distinct; ++k) {
    renderer.render(std::uint64_t(k), px.data(), truth);
    std::ofstream f(dir + "/f" + std::to_string(k) + ".pgm", std::ios::binary);
    f << "P5\n" << renderer.width() << " " << renderer.height() << "\n255\n";
    f.write(reinterpret_cast<const char*>(px.data()), std::streamsize(px.size()));
  }
  std::ofstream csv(dir + "/frames.csv");
  csv << drivers::kFramesCsvHeader << "\n";
  for (int i = 0; i < distinct * repeats; ++i)
    csv << i << "," << std::llround(1e9 * i / rate_hz) << ",1000,f" << (i % distinct) << ".pgm\n";
  return dir;
}

// 4 periods of the L12 codes: a repeated recording blinks the same codes without a break.
constexpr int kDistinctFrames = 48;

}  // namespace

// Keeps the compiler from eliding an allocation whose result is unused (it may, for
// new/delete and malloc/free pairs).
template <typename T>
T* keep(T* p) {
  asm volatile("" : : "r"(p) : "memory");
  return p;
}

TEST(Allocation, TheCounterSeesMallocAlignedNewAndThreads) {
  // The counter itself: every kind of call is counted once, on the thread that made it.
  const auto before = alloc::snapshot();
  std::atomic<int> stage{0};
  std::thread t([&] {
    pipeline::name_this_thread("alloc-probe");
    void* a = keep(std::malloc(10));
    void* b = keep(std::calloc(2, 8));
    b = keep(std::realloc(b, 64));
    void* c = keep(std::aligned_alloc(64, 128));
    void* d = nullptr;
    EXPECT_EQ(::posix_memalign(&d, 64, 32), 0);
    keep(d);
    auto* e = keep(new int(1));
    struct alignas(64) Wide {
      char x[64];
    };
    auto* f = keep(new Wide);  // operator new(size_t, align_val_t)
    auto* g = keep(new (std::nothrow) int[4]);
    std::FILE* file = std::fopen("/proc/self/stat", "r");  // glibc's own calls: FILE and its buffer
    char buf[16];
    EXPECT_NE(std::fgets(buf, sizeof buf, file), nullptr);
    std::fclose(file);
    std::free(a);
    std::free(b);
    std::free(c);
    std::free(d);
    delete e;
    delete f;
    delete[] g;
    stage = 1;
    while (stage.load() != 2) std::this_thread::yield();  // alive (and named) for the snapshot
  });
  while (stage.load() != 1) std::this_thread::yield();
  const auto after = alloc::snapshot();
  stage = 2;
  t.join();
  const auto d = alloc::difference(before, after);
  const alloc::ThreadDelta* probe = find_thread(d, "alloc-probe");
  ASSERT_NE(probe, nullptr) << alloc::describe(d);
  // malloc, calloc, realloc, aligned_alloc, posix_memalign, three news, fopen's FILE and
  // buffer: 10 (gtest may add one for a message).
  EXPECT_GE(probe->allocations, 10u) << alloc::mode() << "\n" << alloc::describe(d);
  // Under a sanitizer its interceptors (fopen, fgets) allocate a few more of their own.
  EXPECT_LE(probe->allocations, alloc::mode() == "glibc interposition" ? 11u : 16u)
      << "counted twice? " << alloc::describe(d);
}

TEST(Allocation, FakeCameraChainAllocatesNothingPerFrame) {
  World world;
  drivers::CameraSpec spec;
  spec.options = fakes::FakeCameraOptions{world.scene};
  std::string err;
  auto camera = fakes::make_fake_camera(spec, err);
  ASSERT_TRUE(camera) << err;
  ASSERT_EQ(camera->configure(drivers::CameraSettings{}), "");
  fakes::FakeClock clock(60, {true});
  Chain chain(*camera, &clock, world);
  ASSERT_EQ(chain.start(), "");
  // One frame at a time, as a 60 Hz clock would pace it (but faster): an edge, then wait
  // until the tracker has the frame.
  const Window w = measure(chain, 200, 600, [&] {
    const std::uint64_t f = chain.frames();
    (void)clock.inject(drivers::mono_ns());
    const auto deadline = std::chrono::steady_clock::now() + 10s;
    while (chain.frames() == f && std::chrono::steady_clock::now() < deadline) chain.pump(1ms);
    chain.pump(0ms);
  });
  EXPECT_GT(w.decoded, 1200u) << "the frames really carried decodable LEDs (4 per frame)";
  check_and_print(w, "fake camera");
}

TEST(Allocation, ReplayChainAllocatesNothingPerFrame) {
  World world;
  const std::string dir = make_recording(world, "alloc-replay", kDistinctFrames, 25, 60);
  drivers::CameraSpec spec;
  spec.backend = "replay";
  spec.options = drivers::ReplayOptions{dir, 0};  // as fast as the pipeline takes frames
  std::string err;
  auto camera = drivers::make_replay_camera(spec, err);
  ASSERT_TRUE(camera) << err;
  Chain chain(*camera, nullptr, world, true);
  ASSERT_EQ(chain.start(), "");
  const Window w = measure(chain, 200, 800, [&] { chain.pump(5ms); });
  EXPECT_EQ(chain.capture().counters().bad_frames.load(), 0u) << "every recorded frame was read";
  EXPECT_GT(w.decoded, 1000u) << "the replayed frames carried decodable LEDs";
  check_and_print(w, "replay camera (speed 0)");
  std::filesystem::remove_all(dir);
}

namespace {
// Aravis returns a buffer with arv_stream_push_buffer: a g_async_queue_push, whose list node
// comes from GLib's slice allocator (GLib 2.74). The releasing thread (the detector) takes
// nodes that Aravis' stream thread frees, so its magazine is refilled from new memory for
// the first few frames, and from the recycled nodes after that: warm up past them.
constexpr std::uint64_t kAravisWarmupFrames = 90;

// An Aravis camera on the in-process fake GigE camera, which draws the built-in scene.
struct AravisRig {
  World world;
  fakes::FrameRenderer renderer{world.scene};
  std::vector<fakes::LedTruth> truth;
  std::atomic<std::uint64_t> drawn{0};
  test::InProcessFakeGigECamera fake{"ALLOC1", [this](std::uint8_t* data, int w, int h, std::uint64_t) {
                                       if (w == renderer.width() && h == renderer.height())
                                         renderer.render(drawn.fetch_add(1), data, truth);
                                     }};
  std::unique_ptr<drivers::Camera> camera;

  std::string open(drivers::TriggerMode mode, double rate_hz) {
    if (!fake.running()) return "the in-process fake GigE camera could not bind 127.0.0.1:3956";
    drivers::CameraSpec spec;
    spec.id = 0;
    spec.backend = "aravis";
    drivers::aravis::AravisOptions o;
    o.device = "127.0.0.1";
    spec.options = o;
    std::string err;
    camera = drivers::aravis::make_aravis_camera(spec, err);
    if (!camera) return err;
    drivers::CameraSettings s;
    s.roi = {0, 0, 752, 480};
    s.exposure_us = 1000;
    s.trigger = mode;
    s.trigger_rate_hz = rate_hz;
    s.frame_rate_hz = rate_hz;
    if (camera->validate(s).status == drivers::Validation::Status::kInvalid) return "invalid settings";
    return camera->configure(s);
  }
};
}  // namespace

TEST(Allocation, AravisFreeRunChainAllocatesNothingPerFrame) {
  AravisRig rig;
  ASSERT_EQ(rig.open(drivers::TriggerMode::kFreeRun, 60), "");
  Chain chain(*rig.camera, nullptr, rig.world);
  ASSERT_EQ(chain.start(), "");
  const Window w = measure(chain, kAravisWarmupFrames, 300, [&] { chain.pump(5ms); });
  check_and_print(w, "Aravis, free-run");
  if (const auto* s = find_thread(w.deltas, "arv_gv_stream"))
    std::printf("Aravis' own stream thread: %llu allocations over %llu frames\n", (unsigned long long)s->allocations,
                (unsigned long long)w.frames);
}

TEST(Allocation, AravisSoftwareTriggerChainAllocatesNothingPerFrameButAravisTriggerCommands) {
  AravisRig rig;
  ASSERT_EQ(rig.open(drivers::TriggerMode::kSoftware, 30), "");
  fakes::FakeClock clock(30, {});
  Chain chain(*rig.camera, &clock, rig.world);
  ASSERT_EQ(chain.start(), "");
  // Beside stress-ng the in-process fake GigE camera (a thread of this process, at the
  // hogs' priority) now and then misses a trigger command's deadline or a frame for the
  // stall timeout, and the backend reopens it: a fault path, with its own thread (it inherits
  // the name uvdar-cap0) and allocations, not the steady state this test measures. A window
  // with a reopen in it is measured again (at most 3 times); one must be clean.
  std::uint64_t triggers0 = 0, triggers = 0;
  Window w;
  int attempts = 0;
  for (std::uint64_t warmup = kAravisWarmupFrames; attempts < 3; warmup = chain.frames() + kAravisWarmupFrames) {
    ++attempts;
    const std::uint64_t reopens0 = rig.camera->health().reopens;
    triggers0 = chain.capture().counters().triggers.load();
    w = measure(chain, warmup, 150, [&] { chain.pump(5ms); });
    triggers = chain.capture().counters().triggers.load() - triggers0;
    const std::uint64_t reopens = rig.camera->health().reopens - reopens0;
    if (reopens == 0) break;
    std::printf("window %d: the camera was reopened %llu time(s) (a starved fake): measuring again\n", attempts,
                (unsigned long long)reopens);
  }
  // The capture thread sends each trigger with arv_camera_software_trigger, and Aravis
  // allocates the command packet (arv_gc_command_execute -> g_malloc): one per trigger, and
  // nothing of ours. The window's triggers bound it (a few more than its frames).
  check_and_print(w, "Aravis, software trigger", triggers);
  const alloc::ThreadDelta* cap = find_thread(w.deltas, "uvdar-cap");
  ASSERT_NE(cap, nullptr);
  std::printf("capture thread: %llu allocations (inside Aravis) for about %llu triggers\n",
              (unsigned long long)cap->allocations, (unsigned long long)triggers);
}

namespace {

// The real daemon under LD_PRELOAD=libuvdar_alloc_counter.so, with a subscriber.
struct DaemonWindow {
  std::vector<alloc::ThreadDelta> deltas;
  std::uint64_t reports = 0, notifications = 0;
  std::uint64_t messages = 0;  // decoded messages (the messages block) received in the window
  double seconds = 0;
  std::string mode;
};

// `beside`, when given, runs on its own thread from the daemon's start until the window has
// been measured (the live view's test polls the page with it), and is told when to stop.
using Beside = std::function<void(test::DaemonProcess&, const std::atomic<bool>& stop)>;

DaemonWindow measure_daemon(const std::string& camera_toml, int warmup_reports, int window_reports,
                            std::optional<protocol::AuthKey> key = std::nullopt, const Beside& beside = {}) {
  DaemonWindow out;
  const std::uint16_t port = test::free_udp_port();
  const std::string snapshot_path = test::temp_path("alloc-snapshot-" + std::to_string(port));
  // A notify socket, as systemd gives the daemon: its once-a-second STATUS= is counted too.
  const std::string notify_path = test::temp_path("alloc-notify-" + std::to_string(port));
  std::filesystem::remove(notify_path);
  const int notify_fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", notify_path.c_str());
  EXPECT_EQ(::bind(notify_fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0) << notify_path;
  std::uint64_t notifications = 0;
  auto drain_notify = [&] {
    char buf[4096];
    while (::recv(notify_fd, buf, sizeof buf, MSG_DONTWAIT) > 0) ++notifications;
  };
  std::vector<std::pair<std::string, std::string>> env = {{"LD_PRELOAD", UVDAR_ALLOC_COUNTER_LIB},
                                                          {"UVDAR_ALLOC_COUNTER_OUT", snapshot_path},
                                                          {"UVDAR_ALLOC_COUNTER_PERIOD_MS", "50"},
                                                          {"NOTIFY_SOCKET", notify_path}};
#if defined(__SANITIZE_ADDRESS__)
  // The daemon is an ASan build too; the preloaded counter (which only installs ASan's
  // malloc hook then) comes before the ASan runtime in the library list, which ASan
  // refuses unless told that the order is fine.
  const char* asan = std::getenv("ASAN_OPTIONS");
  env.emplace_back("ASAN_OPTIONS", std::string(asan ? asan : "") + (asan && *asan ? ":" : "") +
                                       "verify_asan_link_order=0");
#endif
  test::DaemonProcess d("[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) + "\n" + camera_toml, {}, env);
  std::atomic<bool> stop_beside{false};
  std::thread beside_thread;
  if (beside) beside_thread = std::thread([&] { beside(d, stop_beside); });
  protocol::ClientOptions options = test::client_options(port);
  options.key = key;
  protocol::Client client(options);
  EXPECT_EQ(client.open(), "");
  int reports = 0;
  std::uint64_t messages = 0;
  auto receive = [&](int n) {
    const auto deadline = std::chrono::steady_clock::now() + 30s;
    for (int got = 0; got < n && std::chrono::steady_clock::now() < deadline;) {
      auto ev = client.poll(50ms);
      if (ev && std::holds_alternative<protocol::FrameReport>(*ev)) {
        ++got, ++reports;
        messages += std::get<protocol::FrameReport>(*ev).messages.size();
      }
      drain_notify();
    }
  };
  // A snapshot newer than `after` (the counter rewrites the file every 50 ms).
  auto fresh_snapshot = [&](std::uint64_t after) {
    alloc::SnapshotFile f;
    const auto deadline = std::chrono::steady_clock::now() + 10s;
    while (std::chrono::steady_clock::now() < deadline) {
      if (alloc::read_snapshot_file(snapshot_path, f) && f.seq > after) return f;
      client.poll(10ms);
      drain_notify();
    }
    ADD_FAILURE() << "no snapshot in " << snapshot_path << "; daemon log:\n" << d.log();
    return f;
  };
  receive(warmup_reports);
  EXPECT_EQ(reports, warmup_reports) << d.log();
  const alloc::SnapshotFile a = fresh_snapshot(0);
  const int r0 = reports;
  const std::uint64_t n0 = notifications;
  const std::uint64_t m0 = messages;
  receive(window_reports);
  const alloc::SnapshotFile b = fresh_snapshot(a.seq);
  out.notifications = notifications - n0;
  out.messages = messages - m0;
  out.reports = std::uint64_t(reports - r0);
  out.seconds = double(b.mono_ns - a.mono_ns) * 1e-9;
  out.deltas = alloc::difference(a.threads, b.threads);
  out.mode = b.mode;
  stop_beside.store(true);
  if (beside_thread.joinable()) beside_thread.join();
  d.stop();
  ::close(notify_fd);
  std::filesystem::remove(notify_path);
  std::filesystem::remove(snapshot_path);
  return out;
}

void check_daemon(const DaemonWindow& w, const std::string& what) {
  expect_per_frame_threads_allocate_nothing(w.deltas, what);
  const alloc::ThreadDelta* main = nullptr;
  for (const auto& t : w.deltas)
    if (t.main) main = &t;
  ASSERT_NE(main, nullptr) << alloc::describe(w.deltas);
  EXPECT_LT(main->allocations, w.reports) << what << ": the main (network) thread allocates per frame\n"
                                          << alloc::describe(w.deltas);
  EXPECT_GT(w.notifications, 0u) << what << ": the window saw the daemon's sd_notify STATUS";
  std::printf("%s, whole daemon (%s): %llu reports and %llu sd_notify messages in %.1f s; main thread %.1f "
              "allocations/s\n%s",
              what.c_str(), w.mode.c_str(), (unsigned long long)w.reports, (unsigned long long)w.notifications,
              w.seconds, double(main->allocations) / w.seconds, alloc::describe(w.deltas).c_str());
}

// ThreadSanitizer has no way to accept a library preloaded before its runtime.
bool cannot_preload() {
#if defined(__SANITIZE_THREAD__)
  return true;
#else
  return false;
#endif
}

}  // namespace

TEST(Allocation, WholeDaemonWithTheFakeCameraAllocatesNothingPerFrame) {
  if (cannot_preload()) GTEST_SKIP() << "a TSan build cannot LD_PRELOAD the counter into the daemon";
  const DaemonWindow w = measure_daemon("[[camera]]\nid = 0\nbackend = \"fake\"\n[camera.clock]\nbackend = \"fake\"\nrate_hz = 60\n", 120, 300);
  check_daemon(w, "fake camera");
}

// Transmitters of both framings: the messages block is filled and sent in the window too.
TEST(Allocation, WholeDaemonDecodingMessagesAllocatesNothingPerFrame) {
  if (cannot_preload()) GTEST_SKIP() << "a TSan build cannot LD_PRELOAD the counter into the daemon";
  const DaemonWindow w = measure_daemon(
      "[[camera]]\nid = 0\nbackend = \"fake\"\n[camera.clock]\nbackend = \"fake\"\nrate_hz = 60\n"
      "[[camera.fake.transmitter]]\ndistance_m = 6.0\nlateral_m = -1.5\nsignals = [0, 1, 2, 3]\n"
      "message_framing = \"uvdar\"\nmessage_count = 3\n"
      "[[camera.fake.transmitter]]\ndistance_m = 6.0\nlateral_m = 1.0\nsignals = [4, 5, 6, 7]\n"
      "message_framing = \"ours\"\nmessage_count = 3\nmessage_payload_bytes = 2\n",
      240, 600);
  check_daemon(w, "fake camera, messages");
  // 10 s at 60 Hz: UVDAR's (about one a second) and ours (one per 2.8 s once locked) on a
  // quiet machine. One is enough to show the messages path ran inside the window: on a
  // machine loaded eight times over its cores the fake camera's frames came with gaps and
  // only 2 messages decoded in the window (5 were asked for).
  EXPECT_GE(w.messages, 1u) << "the window must carry messages, or it measures nothing new";
  std::printf("messages received in the window: %llu\n", (unsigned long long)w.messages);
}

// With [auth]: every datagram sealed per subscriber (crypto_auth on the daemon's own
// transmit buffer), every request verified.
TEST(Allocation, WholeDaemonAuthenticatingAllocatesNothingPerFrame) {
  if (cannot_preload()) GTEST_SKIP() << "a TSan build cannot LD_PRELOAD the counter into the daemon";
  const std::string key_file = test::temp_path("alloc-swarm.key");
  std::filesystem::remove(key_file);
  ASSERT_EQ(protocol::generate_key_file(key_file), "");
  protocol::AuthKey key;
  ASSERT_EQ(protocol::load_key_file(key_file, key), "");
  const DaemonWindow w = measure_daemon("[auth]\nkey_file = \"" + key_file + "\"\n[[camera]]\nid = 0\nbackend = \"fake\"\n"
                                        "[camera.clock]\nbackend = \"fake\"\nrate_hz = 60\n",
                                        120, 300, key);
  check_daemon(w, "fake camera, authenticated");
  std::filesystem::remove(key_file);
}

TEST(Allocation, WholeDaemonReplayingARecordingAllocatesNothingPerFrame) {
  if (cannot_preload()) GTEST_SKIP() << "a TSan build cannot LD_PRELOAD the counter into the daemon";
  World world;
  const std::string dir = make_recording(world, "alloc-daemon-replay", kDistinctFrames, 20, 60);
  const DaemonWindow w = measure_daemon("[[camera]]\nid = 0\nbackend = \"replay\"\n[camera.clock]\nbackend = \"none\"\n"
                                        "[camera.replay]\npath = \"" + dir + "\"\nspeed = 1.0\n",
                                        120, 300);
  check_daemon(w, "replay camera (speed 1)");
  std::filesystem::remove_all(dir);
}

TEST(Allocation, WholeDaemonOnAnAravisCameraAllocatesNothingPerFrame) {
  if (cannot_preload()) GTEST_SKIP() << "a TSan build cannot LD_PRELOAD the counter into the daemon";
  AravisRig rig;  // only its fake camera: the daemon opens it
  ASSERT_TRUE(rig.fake.running()) << "the in-process fake GigE camera could not bind 127.0.0.1:3956";
  const DaemonWindow w = measure_daemon("[[camera]]\nid = 0\nbackend = \"aravis\"\ntrigger = \"free-run\"\n"
                                        "frame_rate_hz = 60\nroi = [0, 0, 752, 480]\nexposure_us = 1000\n"
                                        "[camera.clock]\nbackend = \"none\"\n[camera.aravis]\ndevice = \"127.0.0.1\"\n",
                                        int(kAravisWarmupFrames), 300);
  check_daemon(w, "Aravis, free-run");
}

// The live view open: a page polling the state and the frames, as the browser does, while
// the window is measured. The per-frame threads still allocate nothing; the page's threads
// (uvdar-web, uvdar-webenc) may, and their figures are printed.
TEST(Allocation, WholeDaemonWithTheLiveViewOpenAllocatesNothingPerFrame) {
  if (cannot_preload()) GTEST_SKIP() << "a TSan build cannot LD_PRELOAD the counter into the daemon";
  std::atomic<int> pngs{0}, states{0};
  const Beside poll_page = [&](test::DaemonProcess& d, const std::atomic<bool>& stop) {
    const std::string key = "live view on http://127.0.0.1:";
    if (!d.wait_for_log(key, 30s)) return;
    const std::string log = d.log();
    const auto port = std::uint16_t(std::stoi(log.substr(log.find(key) + key.size())));
    while (!stop.load()) {
      states += test::http_get(port, "/api/state").status == 200;
      const test::HttpReply f = test::http_get(port, "/api/frame?camera=0");
      pngs += f.status == 200 && f.body.rfind("\x89PNG", 0) == 0;
      std::this_thread::sleep_for(100ms);  // the page's polling period
    }
  };
  const DaemonWindow w = measure_daemon("[web]\nenabled = true\nport = 0\n[[camera]]\nid = 0\nbackend = \"fake\"\n"
                                        "[camera.clock]\nbackend = \"fake\"\nrate_hz = 60\n",
                                        120, 300, std::nullopt, poll_page);
  check_daemon(w, "fake camera, live view open");
  EXPECT_GT(pngs.load(), 10) << "the page got frames during the run (" << states.load() << " states)";
  const alloc::ThreadDelta* enc = find_thread(w.deltas, "uvdar-webenc");
  ASSERT_NE(enc, nullptr) << "the encoder thread ran\n" << alloc::describe(w.deltas);
  ASSERT_NE(find_thread(w.deltas, "uvdar-web"), nullptr) << alloc::describe(w.deltas);
}
