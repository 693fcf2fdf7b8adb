#pragma once
// The live view ([web], docs/deployment.md): a web page showing, per camera, the latest
// frame (downscaled, PNG, at most web.max_fps <= 5 per second and only while a page asks),
// the detected points and ROIs of that frame, the newest tracks with their IDs, the status
// counters, and a strip chart of points, tracks and presence over the last minute.
//
// Where each part runs, and why:
// - Frames: each camera's LiveViewTap (detector thread) lends one frame at a time to the
//   encoder thread ("uvdar-webenc", SCHED_OTHER, nice 10), which downscales it, returns
//   the buffer, and encodes the PNG. The detector never waits for it (live_view_tap.hpp).
// - Tracks: the UdpServer hands every result it sends to on_result() (network thread);
//   it copies the tracks into a latest-value mailbox, no lock, nothing allocated.
// - HTTP: its own io_context on its own thread ("uvdar-web", SCHED_OTHER, nice 10), not
//   the daemon's main io_context: that thread sends the reports, may run SCHED_FIFO
//   (daemon.realtime_priority), and must never queue a report behind a page, a JSON
//   document or a PNG copy; and an HTTP handler may allocate, which that thread must not
//   do per frame. The web thread reads only atomics, the mailboxes, and the encoder's
//   latest image under a mutex that only the two live-view threads take.
// - Neighbours: the same hand-over gives each result's neighbour positions (what its frame
//   report carried); the page boxes each target's tracks and labels the box with the
//   distance, and lists distance and heading.
#include <atomic>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "daemon/config.hpp"
#include "daemon/http_server.hpp"
#include "daemon/live_view_tap.hpp"
#include "daemon/udp_server.hpp"
#include "pipeline/latest_mailbox.hpp"

namespace uvdar::daemon {

struct LiveViewCamera {
  CameraChannel channel;                   // pipeline and capture loop (counters)
  pipeline::FrameTap* next_tap = nullptr;  // the camera's other tap (recorder), or null
};

// Encoder figures, for docs/performance.md and the tests.
struct LiveViewStats {
  std::uint64_t frames_encoded = 0;
  std::uint64_t encoder_cpu_ns = 0;  // encoder thread CPU over those frames (downscale + PNG)
  std::uint64_t png_bytes = 0;       // last PNG's size
};

class LiveView final : public ResultObserver {
 public:
  LiveView(const WebConfig& config, std::vector<LiveViewCamera> cameras);
  ~LiveView() override;
  LiveView(const LiveView&) = delete;
  LiveView& operator=(const LiveView&) = delete;

  // The tap to install on camera `index`'s pipeline (it passes frames on to next_tap).
  pipeline::FrameTap* tap(std::size_t index);
  // Listens on web.bind:web.port and starts the threads; an error, or empty.
  std::string start();
  void stop();
  [[nodiscard]] std::uint16_t port() const { return http_.port(); }
  [[nodiscard]] LiveViewStats stats() const;

  // Network thread.
  void on_result(const pipeline::FrameResult& result, std::span<const pipeline::NeighbourPosition> drones) override;

  // The response to a GET of `target` (the web thread; public for tests).
  HttpResponse handle(const std::string& target);

 private:
  struct LiveTrack {
    std::uint32_t id = 0;
    std::int16_t signal = -1, target = -1;
    float x = 0, y = 0, confidence = 0;
    bool predicted = false;
  };
  struct LiveDrone {
    std::int16_t target = -1;
    float distance_m = 0;
    float heading_deg = 0;  // valid when heading_known
    bool heading_known = false, from_brightness = false;
    std::uint8_t leds = 0;  // image points used this frame
  };
  struct LiveResult {
    std::uint64_t seq = 0;
    std::uint32_t points = 0, count = 0, drone_count = 0;
    std::array<LiveTrack, pipeline::kMaxTracks> tracks{};
    std::array<LiveDrone, pipeline::kMaxTracks> drones{};
    // Since start (the network thread's running sums): the strip chart's source.
    std::uint64_t frames = 0, sum_points = 0, sum_tracks = 0, sum_ids = 0;
  };
  struct EncodedFrame {
    std::uint64_t seq = 0;
    int scale = 1, width = 0, height = 0;  // image size = frame size / scale
    std::shared_ptr<const std::string> png;
    std::vector<pipeline::DetectedPoint> points;
    std::vector<pipeline::AdaptiveDetector::Roi> rois;
  };
  struct Bin {
    double points = 0, tracks = 0, presence = 0;
    bool valid = false;
  };
  struct Camera {
    LiveViewCamera info;
    std::unique_ptr<LiveViewTap> tap;
    pipeline::LatestMailbox<LiveResult> results;  // network thread -> web thread
    LiveResult sums;                              // network thread only
    std::mutex frame_mutex;                       // encoder <-> web thread
    std::shared_ptr<const EncodedFrame> frame;
    std::vector<std::uint8_t> scaled, png;        // encoder thread only
    // Web thread only.
    std::deque<Bin> history;
    LiveResult last_sample;
    std::uint64_t last_seq_sample = 0, last_frames_sample = 0;
    float frame_rate_hz = 0;
    bool have_sample = false;
  };

  void encoder_loop();
  void encode(Camera& cam, const LiveViewTap::Taken& taken);
  void sample_tick();
  std::string state_json();

  WebConfig config_;
  std::vector<std::unique_ptr<Camera>> cams_;
  boost::asio::io_context io_;
  HttpServer http_;
  boost::asio::steady_timer sample_timer_;
  pipeline::Doorbell bell_;
  std::atomic<bool> running_{false};
  std::thread web_thread_, encoder_thread_;
  std::atomic<std::uint64_t> frames_encoded_{0}, encoder_cpu_ns_{0}, png_bytes_{0};
  std::chrono::steady_clock::time_point last_sample_time_{};
  const std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
};

// The page itself (daemon/web/live_view.html, embedded at build time).
const char* live_view_page();

}  // namespace uvdar::daemon
