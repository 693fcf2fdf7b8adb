// The live view ([web]) of the real daemon on the fake camera: its JSON and PNG endpoints
// and bad requests over a raw TCP socket, and the page itself in headless Chromium, which
// must show the IDs the daemon reports to a UDP client in the same test.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include "daemon/live_view_tap.hpp"
#include "daemon_process.hpp"
#include "raw_http.hpp"

using namespace uvdar;
using namespace std::chrono_literals;

namespace {

// The non-negative integers right after each `key` in `text` (no std::regex: GCC 12 warns
// inside it under the asan preset's -O1, and -Werror makes that an error).
std::set<int> numbers_after(const std::string& text, const std::string& key) {
  std::set<int> out;
  for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + 1)) {
    std::size_t i = at + key.size();
    if (i < text.size() && text[i] == '-') continue;  // -1: no ID
    int v = 0, digits = 0;
    for (; i < text.size() && text[i] >= '0' && text[i] <= '9' && digits < 9; ++i, ++digits) v = v * 10 + (text[i] - '0');
    if (digits) out.insert(v);
  }
  return out;
}

std::set<int> signals_in(const std::string& json) { return numbers_after(json, "\"signal\":"); }

std::string join(const std::set<int>& s) {
  std::string o;
  for (int x : s) o += (o.empty() ? "" : ",") + std::to_string(x);
  return "{" + o + "}";
}

// The real daemon on the fake camera (two drones, 60 Hz), with the live view on a port of
// its choosing, which its log names.
struct WebDaemon {
  test::ServingDaemon serving;
  std::uint16_t web_port = 0;
  std::string why;

  WebDaemon() {
    serving = test::start_serving([](std::uint16_t port) {
      return "[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) +
             "\n[web]\nenabled = true\nbind = \"127.0.0.1\"\nport = 0\n"
             "[[camera]]\nid = 0\nbackend = \"fake\"\n[camera.clock]\nbackend = \"fake\"\nrate_hz = 60\n";
    });
    if (!serving) {
      why = serving.why;
      return;
    }
    const std::string key = "live view on http://127.0.0.1:";
    if (!serving.daemon->wait_for_log(key, 30s)) {
      why = "no live view in the log:\n" + serving.daemon->log();
      return;
    }
    const std::string log = serving.daemon->log();
    web_port = std::uint16_t(std::stoi(log.substr(log.find(key) + key.size())));
  }
  test::DaemonProcess& daemon() { return *serving.daemon; }
};

// The IDs every one of 30 consecutive frame reports carries, once the client has had 150
// reports after the first decoded ID: what the page must show too. Beside stress-ng the
// daemon's 60 Hz fake camera drops frames, each gap can cost a track its ID for a few
// reports, and the 30 reports after the 150th once had no ID in common: the window slides
// on, report by report, until 30 in a row share an ID (or the 30 s deadline).
std::set<int> steady_ids_over_udp(std::uint16_t port, std::string& why) {
  protocol::Client client(test::client_options(port));
  if (std::string e = client.open(); !e.empty()) {
    why = "client: " + e;
    return {};
  }
  constexpr std::size_t kWindow = 30;
  std::vector<std::set<int>> frames;
  const auto common = [&] {
    std::set<int> steady = frames.back();
    for (std::size_t i = frames.size() - kWindow; i < frames.size(); ++i) {
      std::set<int> both;
      for (int x : steady)
        if (frames[i].count(x)) both.insert(x);
      steady = both;
    }
    return steady;
  };
  bool decoding = false;
  std::size_t windows = 0;  // windows tried after the 150th report
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (std::chrono::steady_clock::now() < deadline) {
    auto ev = client.poll(50ms);
    if (!ev) continue;
    auto* r = std::get_if<protocol::FrameReport>(&*ev);
    if (!r) continue;
    std::set<int> ids;
    for (const auto& t : r->targets)
      if (t.signal_id >= 0) ids.insert(t.signal_id);
    decoding |= !ids.empty();
    if (!decoding) continue;
    frames.push_back(ids);
    if (frames.size() < 150) continue;
    ++windows;
    if (std::set<int> steady = common(); !steady.empty()) return steady;
  }
  if (frames.size() < 150)
    why = "only " + std::to_string(frames.size()) + " frame reports with IDs within 30 s";
  else
    why = "no ID in every one of 30 consecutive reports (" + std::to_string(windows) + " windows after the 150th report)";
  return {};
}

bool includes(const std::set<int>& big, const std::set<int>& small) {
  for (int x : small)
    if (!big.count(x)) return false;
  return true;
}

// Width and height from a PNG's IHDR, or {0, 0}.
std::pair<int, int> png_size(const std::string& png) {
  if (png.size() < 24 || png.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 || png.compare(12, 4, "IHDR") != 0) return {0, 0};
  auto be32 = [&](std::size_t at) {
    return int((std::uint8_t(png[at]) << 24) | (std::uint8_t(png[at + 1]) << 16) | (std::uint8_t(png[at + 2]) << 8) |
               std::uint8_t(png[at + 3]));
  };
  return {be32(16), be32(20)};
}

}  // namespace

TEST(WebLiveView, JsonShowsTheIdsTheUdpClientGetsAndTheFrameIsADownscaledPng) {
  WebDaemon w;
  ASSERT_TRUE(w.why.empty()) << w.why;
  std::string why;
  const std::set<int> steady = steady_ids_over_udp(w.serving.port, why);
  ASSERT_TRUE(why.empty()) << why << "\n" << w.daemon().log();

  // The page asks for frames only while it polls: poll until the newest result carries
  // those IDs and an encoded frame is there.
  test::HttpReply state;
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  bool ok = false;
  while (!ok && std::chrono::steady_clock::now() < deadline) {
    state = test::http_get(w.web_port, "/api/state");
    ok = state.status == 200 && includes(signals_in(state.body), steady) &&
         state.body.find("\"image\":{\"seq\":") != std::string::npos;
    if (!ok) std::this_thread::sleep_for(100ms);  // a page's polling period, not a wait for a result
  }
  ASSERT_TRUE(ok) << "UDP client saw " << join(steady) << ", the JSON has " << join(signals_in(state.body)) << ":\n"
                  << state.status << " " << state.body << "\n" << w.daemon().log();
  EXPECT_NE(state.headers.find("Content-Type: application/json"), std::string::npos) << state.headers;
  EXPECT_NE(state.body.find("\"state\":\"streaming\""), std::string::npos) << state.body;
  EXPECT_NE(state.body.find("\"history\":{\"period_s\":0.5,\"points\":["), std::string::npos) << state.body;

  const test::HttpReply frame = test::http_get(w.web_port, "/api/frame?camera=0");
  ASSERT_EQ(frame.status, 200) << frame.headers << frame.body;
  EXPECT_NE(frame.headers.find("Content-Type: image/png"), std::string::npos) << frame.headers;
  EXPECT_EQ(png_size(frame.body), (std::pair<int, int>{376, 240})) << "752 x 480 frames shrunk by 2";

  const test::HttpReply page = test::http_get(w.web_port, "/");
  EXPECT_EQ(page.status, 200);
  EXPECT_NE(page.body.find("<title>uvdar-rx live view</title>"), std::string::npos);
  EXPECT_EQ(page.body.find("src=\"http"), std::string::npos) << "the page loads nothing from elsewhere";
}

namespace {
// The live view's neighbours ("drones" of the newest result): target -> distance_m.
std::map<int, double> drones_in(const std::string& json) {
  std::map<int, double> out;
  std::size_t at = json.find("\"drones\":[");
  if (at == std::string::npos) return out;
  const std::size_t end = json.find(']', at);
  while ((at = json.find("{\"target\":", at)) != std::string::npos && at < end) {
    const int target = std::atoi(json.c_str() + at + 10);
    const std::size_t d = json.find("\"distance_m\":", at);
    if (d == std::string::npos || d > end) break;
    if (json.compare(d + 13, 4, "null") != 0) out[target] = std::strtod(json.c_str() + d + 13, nullptr);
    at = d;
  }
  return out;
}
}  // namespace

// Each neighbour's distance on the page is the position the frame reports carry to a UDP
// client: every target the JSON shows, the client got positions for, at a distance within
// what the client saw for it over the same seconds.
TEST(WebLiveView, NeighboursDistancesAreThePositionsTheUdpClientGets) {
  WebDaemon w;
  ASSERT_TRUE(w.why.empty()) << w.why;
  protocol::Client client(test::client_options(w.serving.port));
  ASSERT_EQ(client.open(), "");
  std::map<int, std::pair<double, double>> seen;  // target -> [min, max] distance over UDP
  std::map<int, double> shown;
  std::string body;
  const auto deadline = std::chrono::steady_clock::now() + 40s;
  std::size_t reports_with_drones = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    for (auto ev = client.poll(20ms); ev; ev = client.poll(0ms)) {
      auto* r = std::get_if<protocol::FrameReport>(&*ev);
      if (!r || r->drones.empty()) continue;
      ++reports_with_drones;
      for (const protocol::DroneRecord& d : r->drones) {
        const auto& p = d.position_camera;
        const double dist = std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1] + double(p[2]) * p[2]);
        auto [it, fresh] = seen.try_emplace(d.target_id, dist, dist);
        it->second.first = std::min(it->second.first, dist);
        it->second.second = std::max(it->second.second, dist);
      }
    }
    if (reports_with_drones < 60) continue;  // the filters settle first
    const test::HttpReply state = test::http_get(w.web_port, "/api/state");
    if (state.status != 200) continue;
    body = state.body;
    shown = drones_in(body);
    if (!shown.empty()) break;
  }
  ASSERT_GE(reports_with_drones, 60u) << "the UDP client got too few reports with positions\n" << w.daemon().log();
  ASSERT_FALSE(shown.empty()) << "the live view shows no neighbour:\n" << body;
  for (const auto& [target, dist] : shown) {
    ASSERT_TRUE(seen.count(target)) << "target " << target << " is on the page but not in any frame report:\n" << body;
    const auto [lo, hi] = seen[target];
    EXPECT_GE(dist, lo * 0.95 - 0.05) << "target " << target << ":\n" << body;
    EXPECT_LE(dist, hi * 1.05 + 0.05) << "target " << target << ":\n" << body;
  }
}

TEST(WebLiveView, BadRequestsGetAnErrorAndTheServerKeepsServing) {
  WebDaemon w;
  ASSERT_TRUE(w.why.empty()) << w.why;
  const std::uint16_t p = w.web_port;
  EXPECT_EQ(test::http_get(p, "/nope").status, 404);
  EXPECT_EQ(test::http_get(p, "/api/frame?camera=7").status, 404) << "no such camera";
  EXPECT_EQ(test::http_get(p, "/api/frame?camera=x").status, 404);
  EXPECT_EQ(test::http_raw(p, "POST /api/state HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\nConnection: close\r\n\r\n").status,
            405);
  EXPECT_EQ(test::http_raw(p, "POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\n\r\nhello").status, 413)
      << "no request bodies";
  EXPECT_EQ(test::http_raw(p, "HELLO THERE\r\n\r\n").status, 400);
  const test::HttpReply big =
      test::http_raw(p, "GET / HTTP/1.1\r\nHost: x\r\nX-Filler: " + std::string(64 * 1024, 'a') + "\r\n\r\n");
  EXPECT_EQ(big.status, 431) << "an oversized header is refused, not buffered";
  // Connections beyond the limit are closed at once; the server answers again once the idle ones go.
  std::vector<int> idle;
  for (int i = 0; i < 40; ++i) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(p);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    idle.push_back(fd);
  }
  EXPECT_EQ(test::http_get(p, "/api/state").status, 0) << "connection 41 is closed unanswered (limit 16)";
  for (int fd : idle) ::close(fd);
  test::HttpReply after;
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (after.status != 200 && std::chrono::steady_clock::now() < deadline) after = test::http_get(p, "/api/state");
  EXPECT_EQ(after.status, 200) << "still serving after the bad requests";
  EXPECT_EQ(w.daemon().stop(), 0) << "a clean exit\n" << w.daemon().log();
}

// Headless Chromium (Debian's package) opens the page: its DOM lists the IDs a UDP client
// of the same daemon gets, and a screenshot is saved next to the test binary.
TEST(WebChromium, PageShowsTheDecodedIdsAndIsScreenshotted) {
  std::string chromium;
  for (const char* c : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (::access(c, X_OK) == 0) chromium = c;
  if (chromium.empty())
    GTEST_SKIP() << "chromium is not installed (apt-get install chromium): the page is not tested in a browser";
  WebDaemon w;
  ASSERT_TRUE(w.why.empty()) << w.why;
  std::string why;
  const std::set<int> steady = steady_ids_over_udp(w.serving.port, why);
  ASSERT_TRUE(why.empty()) << why << "\n" << w.daemon().log();

  const std::string profile = test::temp_path("chromium-profile");
  const std::string url = "http://127.0.0.1:" + std::to_string(w.web_port) + "/";
  const std::string common = "timeout 90 " + chromium + (::geteuid() == 0 ? " --no-sandbox" : "") +
                             " --headless --disable-gpu --disable-dev-shm-usage --no-first-run --disable-extensions --user-data-dir=" + profile +
                             " --window-size=1280,760 --virtual-time-budget=4000 ";
  auto run = [](const std::string& cmd) {
    std::string out;
    if (FILE* f = ::popen((cmd + " 2>/dev/null").c_str(), "r")) {
      char buf[65536];
      for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) out.append(buf, n);
      ::pclose(f);
    }
    return out;
  };
  // A slow start of the browser or the page on a loaded machine: try again until the deadline.
  std::string dom;
  std::set<int> shown;
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  while (std::chrono::steady_clock::now() < deadline) {
    dom = run(common + "--dump-dom " + url);
    shown = numbers_after(dom, "data-signal=\"");
    if (!shown.empty() && includes(shown, steady) && dom.find("data-counter=\"state\">streaming") != std::string::npos &&
        dom.find("<tr class=\"drone\" data-target=\"") != std::string::npos)
      break;
  }
  EXPECT_TRUE(!shown.empty() && includes(shown, steady))
      << "UDP client saw " << join(steady) << ", the page shows " << join(shown) << ":\n" << dom;
  EXPECT_NE(dom.find("data-counter=\"state\">streaming"), std::string::npos) << "the status counters are shown";
  // The fake camera's two drones show two LEDs each: their positions are in the reports, and
  // the page lists them with a distance.
  EXPECT_NE(dom.find("<tr class=\"drone\" data-target=\""), std::string::npos) << "the neighbours are shown\n" << dom;
  EXPECT_NE(dom.find("<canvas width=\"752\" height=\"480\" class=\"frame\""), std::string::npos)
      << "the frame canvas, at the frame's size\n" << dom;

  const std::string shot = std::filesystem::absolute("live-view.png").string();
  std::filesystem::remove(shot);
  run(common + "--screenshot=" + shot + " " + url);
  ASSERT_TRUE(std::filesystem::exists(shot)) << "no screenshot from " << chromium;
  std::string bytes(std::filesystem::file_size(shot), '\0');
  std::ifstream(shot, std::ios::binary).read(bytes.data(), std::streamsize(bytes.size()));
  EXPECT_EQ(png_size(bytes), (std::pair<int, int>{1280, 760}));
  std::printf("screenshot: %s (%zu bytes)\n", shot.c_str(), bytes.size());
  std::filesystem::remove_all(profile);
}

namespace {

// Counts releases per buffer, as a camera's pool would see them.
struct CountingReleaser final : pipeline::BufferReleaser {
  std::array<std::atomic<int>, 8> released{};
  void release(std::uint32_t index) override { ++released[index]; }
};

// The next tap (a recorder): takes every frame, or none, and releases when told.
struct HoldingTap final : pipeline::FrameTap {
  bool accept = true;
  std::vector<pipeline::FrameHandle> held;
  bool try_take(const pipeline::FrameHandle& f) override {
    if (accept) held.push_back(f);
    return accept;
  }
};

pipeline::FrameHandle frame(CountingReleaser& r, std::uint32_t index, std::int64_t t_ns) {
  pipeline::FrameHandle h;
  h.releaser = &r;
  h.buffer_index = index;
  h.meta.trigger_seq = index;
  h.meta.t_delivered_mono_ns = t_ns;
  return h;
}

}  // namespace

// A frame both the live view and the recorder hold goes back to its owner exactly once,
// after the later of the two lets go, in either order; frames the live view does not take
// pass on to the recorder untouched.
TEST(WebLiveViewTap, SharedFrameIsReleasedOnceByWhicheverHolderIsLast) {
  CountingReleaser pool;
  HoldingTap recorder;
  pipeline::Doorbell bell;
  daemon::LiveViewTap tap(200'000'000, &recorder, bell);
  pipeline::DetectedFrame det;
  det.count = 2;
  det.points[0] = {10.f, 20.f, 200, 3};
  det.points[1] = {30.f, 40.f, 210, 4};
  const pipeline::AdaptiveDetector::Roi rois[] = {{1, 2, 41, 42}};

  // Nobody watching: nothing taken, the recorder gets the frame as it is.
  EXPECT_TRUE(tap.try_take_detected(frame(pool, 0, 1'000'000'000), {&det, rois}));
  EXPECT_EQ(tap.taken_frame(), nullptr);
  ASSERT_EQ(recorder.held.size(), 1u);
  EXPECT_EQ(recorder.held[0].releaser, &pool) << "not taken: not wrapped";
  recorder.held[0].release();

  tap.want_frames_until(10'000'000'000);
  // Taken: the encoder sees the frame with its detections; the recorder got a lent handle.
  EXPECT_TRUE(tap.try_take_detected(frame(pool, 1, 1'100'000'000), {&det, rois}));
  const daemon::LiveViewTap::Taken* t = tap.taken_frame();
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->frame.meta.trigger_seq, 1u);
  EXPECT_EQ(t->point_count, 2u);
  EXPECT_EQ(t->points[1].x, 30.f);
  EXPECT_EQ(t->roi_count, 1u);
  EXPECT_EQ(t->rois[0].x1, 41);
  ASSERT_EQ(recorder.held.size(), 2u);
  // While the slot is full, frames pass to the recorder only.
  EXPECT_TRUE(tap.try_take_detected(frame(pool, 2, 1'400'000'000), {&det, {}}));
  EXPECT_EQ(tap.taken_frame()->frame.meta.trigger_seq, 1u);
  recorder.held[2].release();
  // Encoder first, recorder last.
  tap.release_taken();
  EXPECT_EQ(pool.released[1].load(), 0) << "the recorder still holds it";
  recorder.held[1].release();
  EXPECT_EQ(pool.released[1].load(), 1);

  // Within min_interval of the last take: not taken.
  EXPECT_TRUE(tap.try_take_detected(frame(pool, 3, 1'250'000'000), {&det, {}}));
  EXPECT_EQ(tap.taken_frame(), nullptr);
  recorder.held[3].release();
  // Recorder first, encoder last.
  EXPECT_TRUE(tap.try_take_detected(frame(pool, 4, 1'400'000'000), {&det, {}}));
  ASSERT_NE(tap.taken_frame(), nullptr);
  recorder.held[4].release();
  EXPECT_EQ(pool.released[4].load(), 0) << "the encoder still holds it";
  tap.release_taken();
  EXPECT_EQ(pool.released[4].load(), 1);

  // The recorder refuses (queue full): the live view alone holds it, and says so.
  recorder.accept = false;
  EXPECT_TRUE(tap.try_take_detected(frame(pool, 5, 1'700'000'000), {&det, {}}));
  EXPECT_EQ(tap.next_refused(), 1u);
  tap.release_taken();
  EXPECT_EQ(pool.released[5].load(), 1);
  // And with no taker at all, the frame stays the pipeline's to release.
  tap.want_frames_until(0);
  EXPECT_FALSE(tap.try_take_detected(frame(pool, 6, 2'000'000'000), {&det, {}}));
  for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(pool.released[i].load(), 1) << "buffer " << i;
  EXPECT_EQ(pool.released[6].load(), 0);
  EXPECT_EQ(tap.taken(), 3u);
}
