#include "daemon/live_view.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <ctime>

#include "daemon/png_writer.hpp"
#include "drivers/time_util.hpp"
#include "pipeline/thread_setup.hpp"
#include "protocol/wire.hpp"

namespace uvdar::daemon {
namespace {

constexpr auto kSamplePeriod = std::chrono::milliseconds(500);
constexpr std::size_t kHistoryBins = 120;               // one minute of 0.5 s bins
constexpr std::int64_t kWatchedFor_ns = 5'000'000'000;  // a page that stopped asking: stop encoding
constexpr int kMaxImageWidth = 400;                     // frames wider are shrunk by an integer factor

// Below everything the daemon does per frame: the live view is for a human, and may lag.
void make_this_thread_background(const char* name) {
  pipeline::name_this_thread(name);
  sched_param p{};
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &p);  // not the RT policy of a creator
  setpriority(PRIO_PROCESS, pid_t(gettid()), 10);
}

std::uint64_t thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return std::uint64_t(ts.tv_sec) * 1'000'000'000ull + std::uint64_t(ts.tv_nsec);
}

// Each output pixel is the brightest of its scale x scale block, so a one-pixel LED spot
// survives the shrink.
void downscale_max(const pipeline::FrameView& v, int scale, int out_w, int out_h, std::vector<std::uint8_t>& out) {
  out.resize(std::size_t(out_w) * std::size_t(out_h));
  for (int oy = 0; oy < out_h; ++oy) {
    std::uint8_t* o = out.data() + std::size_t(oy) * std::size_t(out_w);
    std::fill(o, o + out_w, std::uint8_t(0));
    for (int dy = 0; dy < scale; ++dy) {
      const int y = oy * scale + dy;
      if (y >= v.height) break;
      const std::uint8_t* row = v.row(y);
      for (int ox = 0; ox < out_w; ++ox) {
        const int x0 = ox * scale;
        const int x1 = std::min(v.width, x0 + scale);
        std::uint8_t m = o[ox];
        for (int x = x0; x < x1; ++x) m = std::max(m, row[x]);
        o[ox] = m;
      }
    }
  }
}

template <typename... Args>
void append(std::string& s, const char* fmt, Args... args) {
  char buf[512];
  const int n = std::snprintf(buf, sizeof buf, fmt, args...);
  if (n > 0) s.append(buf, std::size_t(std::min<int>(n, int(sizeof buf) - 1)));
}

template <typename Bin, typename Member>
void append_series(std::string& s, const char* name, const std::deque<Bin>& bins, Member member) {
  s += "\"";
  s += name;
  s += "\":[";
  bool first = true;
  for (const auto& b : bins) {
    if (!first) s += ",";
    first = false;
    if (b.valid) append(s, "%.3f", b.*member);
    else s += "null";
  }
  s += "]";
}

int query_int(const std::string& target, const char* key, int fallback) {
  const std::size_t q = target.find('?');
  if (q == std::string::npos) return fallback;
  const std::string k = std::string(key) + "=";
  std::size_t at = q + 1;
  while (at < target.size()) {
    const std::size_t end = std::min(target.find('&', at), target.size());
    if (target.compare(at, k.size(), k) == 0) {
      int v = 0;
      bool digits = end > at + k.size();
      for (std::size_t i = at + k.size(); i < end && digits; ++i) {
        if (target[i] < '0' || target[i] > '9' || v > 100000) digits = false;
        else v = v * 10 + (target[i] - '0');
      }
      return digits ? v : fallback;
    }
    at = end + 1;
  }
  return fallback;
}

HttpResponse text(int status, std::string body) {
  return {status, "text/plain; charset=utf-8", std::make_shared<const std::string>(std::move(body))};
}

}  // namespace

LiveView::LiveView(const WebConfig& config, std::vector<LiveViewCamera> cameras)
    : config_(config), http_(io_, [this](const std::string& target) { return handle(target); }), sample_timer_(io_) {
  const auto interval_ns = std::int64_t(1e9 / std::clamp(config.max_fps, 0.1, 5.0));
  for (auto& c : cameras) {
    auto cam = std::make_unique<Camera>();
    cam->info = c;
    cam->tap = std::make_unique<LiveViewTap>(interval_ns, c.next_tap, bell_);
    cams_.push_back(std::move(cam));
  }
}

LiveView::~LiveView() { stop(); }

pipeline::FrameTap* LiveView::tap(std::size_t index) { return cams_.at(index)->tap.get(); }

std::string LiveView::start() {
  if (std::string e = http_.open(config_.bind, config_.port); !e.empty()) return e;
  running_.store(true);
  sample_tick();
  encoder_thread_ = std::thread([this] {
    make_this_thread_background("uvdar-webenc");
    encoder_loop();
  });
  web_thread_ = std::thread([this] {
    make_this_thread_background("uvdar-web");
    io_.run();
  });
  return {};
}

void LiveView::stop() {
  if (!running_.exchange(false)) return;
  io_.stop();
  bell_.ring();
  if (web_thread_.joinable()) web_thread_.join();
  if (encoder_thread_.joinable()) encoder_thread_.join();
  http_.close();
}

LiveViewStats LiveView::stats() const {
  return {frames_encoded_.load(), encoder_cpu_ns_.load(), png_bytes_.load()};
}

void LiveView::on_result(const pipeline::FrameResult& r, std::span<const pipeline::NeighbourPosition> drones) {
  for (auto& cam : cams_) {
    if (cam->info.channel.pipeline->camera_id() != r.meta.camera_id) continue;
    LiveResult& sums = cam->sums;
    std::uint32_t ids = 0;
    for (std::uint32_t i = 0; i < r.count; ++i) ids += r.tracks[i].signal >= 0;
    ++sums.frames;
    sums.sum_points += r.points;
    sums.sum_tracks += r.count;
    sums.sum_ids += ids;
    LiveResult& out = cam->results.write_slot();
    out.seq = r.meta.trigger_seq;
    out.points = r.points;
    out.count = std::min<std::uint32_t>(r.count, std::uint32_t(out.tracks.size()));
    for (std::uint32_t i = 0; i < out.count; ++i) {
      const pipeline::TrackReport& t = r.tracks[i];
      out.tracks[i] = {t.track_id, t.signal, t.target, t.x, t.y, t.confidence, t.predicted};
    }
    out.drone_count = std::uint32_t(std::min(drones.size(), out.drones.size()));
    for (std::uint32_t i = 0; i < out.drone_count; ++i) {
      const pipeline::NeighbourPosition& n = drones[i];
      out.drones[i] = {std::int16_t(n.target), float(n.position_camera.norm()), float(n.heading_rad * 180.0 / M_PI),
                       n.heading_known, n.from_brightness, std::uint8_t(std::min(n.led_count, 255))};
    }
    out.frames = sums.frames;
    out.sum_points = sums.sum_points;
    out.sum_tracks = sums.sum_tracks;
    out.sum_ids = sums.sum_ids;
    cam->results.publish();
    return;
  }
}

void LiveView::encoder_loop() {
  while (running_.load(std::memory_order_acquire)) {
    const std::uint32_t seen = bell_.epoch();
    bool any = false;
    for (auto& cam : cams_) {
      if (const LiveViewTap::Taken* t = cam->tap->taken_frame()) {
        encode(*cam, *t);
        any = true;
      }
    }
    if (!any) bell_.wait(seen, 200'000'000);
  }
  for (auto& cam : cams_)
    if (cam->tap->taken_frame()) cam->tap->release_taken();  // nothing held past stop()
}

void LiveView::encode(Camera& cam, const LiveViewTap::Taken& t) {
  const std::uint64_t cpu0 = thread_cpu_ns();
  auto f = std::make_shared<EncodedFrame>();
  const pipeline::FrameView& v = t.frame.view;
  f->seq = t.frame.meta.trigger_seq;
  f->scale = std::max(1, (v.width + kMaxImageWidth - 1) / kMaxImageWidth);
  f->width = (v.width + f->scale - 1) / f->scale;
  f->height = (v.height + f->scale - 1) / f->scale;
  downscale_max(v, f->scale, f->width, f->height, cam.scaled);
  f->points.assign(t.points.begin(), t.points.begin() + t.point_count);
  f->rois.assign(t.rois.begin(), t.rois.begin() + t.roi_count);
  cam.tap->release_taken();  // the buffer goes back before the slow part
  const std::string err = encode_grey_png(cam.scaled.data(), f->width, f->height, f->width, cam.png);
  if (!err.empty()) return;
  f->png = std::make_shared<const std::string>(reinterpret_cast<const char*>(cam.png.data()), cam.png.size());
  png_bytes_.store(cam.png.size(), std::memory_order_relaxed);
  {
    std::lock_guard lock(cam.frame_mutex);
    cam.frame = std::move(f);
  }
  encoder_cpu_ns_.fetch_add(thread_cpu_ns() - cpu0, std::memory_order_relaxed);
  frames_encoded_.fetch_add(1, std::memory_order_relaxed);
}

void LiveView::sample_tick() {
  const auto now = std::chrono::steady_clock::now();
  const double dt = last_sample_time_ == std::chrono::steady_clock::time_point{}
                        ? 0
                        : std::chrono::duration<double>(now - last_sample_time_).count();
  last_sample_time_ = now;
  for (auto& cam : cams_) {
    const std::uint64_t frames = cam->info.channel.capture->counters().frames.load();
    if (dt > 0.05) cam->frame_rate_hz = float(double(frames - cam->last_frames_sample) / dt);
    cam->last_frames_sample = frames;
    const LiveResult* r = cam->results.latest();
    Bin b;
    if (r && cam->have_sample && r->frames > cam->last_sample.frames) {
      const double df = double(r->frames - cam->last_sample.frames);
      b.points = double(r->sum_points - cam->last_sample.sum_points) / df;
      b.tracks = double(r->sum_tracks - cam->last_sample.sum_tracks) / df;
      // Per trigger period, as the bench counts presence: a dropped frame is an absence.
      const double periods = double(std::max<std::uint64_t>(r->seq - cam->last_seq_sample, r->frames - cam->last_sample.frames));
      b.presence = double(r->sum_ids - cam->last_sample.sum_ids) / periods;
      b.valid = true;
    }
    if (r) {
      cam->last_sample.frames = r->frames;
      cam->last_sample.sum_points = r->sum_points;
      cam->last_sample.sum_tracks = r->sum_tracks;
      cam->last_sample.sum_ids = r->sum_ids;
      cam->last_seq_sample = r->seq;
      cam->have_sample = true;
    }
    if (dt > 0) {
      cam->history.push_back(b);
      while (cam->history.size() > kHistoryBins) cam->history.pop_front();
    }
  }
  sample_timer_.expires_after(kSamplePeriod);
  sample_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec) sample_tick();
  });
}

HttpResponse LiveView::handle(const std::string& target) {
  const std::string path = target.substr(0, target.find('?'));
  if (path == "/" || path == "/index.html")
    return {200, "text/html; charset=utf-8", std::make_shared<const std::string>(live_view_page())};
  const bool api = path == "/api/state" || path == "/api/frame";
  if (api) {
    const std::int64_t until = drivers::mono_ns() + kWatchedFor_ns;
    for (auto& cam : cams_) cam->tap->want_frames_until(until);
  }
  if (path == "/api/state") return {200, "application/json", std::make_shared<const std::string>(state_json())};
  if (path == "/api/frame") {
    const int id = query_int(target, "camera", -1);
    for (auto& cam : cams_) {
      if (cam->info.channel.pipeline->camera_id() != id) continue;
      std::shared_ptr<const EncodedFrame> f;
      {
        std::lock_guard lock(cam->frame_mutex);
        f = cam->frame;
      }
      if (!f) return text(404, "no frame of camera " + std::to_string(id) + " yet: try again in a moment\n");
      return {200, "image/png", f->png};
    }
    return text(404, "no camera " + std::to_string(id) + " (GET /api/state lists them)\n");
  }
  return text(404, "not found: " + path + " (the live view is at /)\n");
}

std::string LiveView::state_json() {
  std::string s;
  s.reserve(4096);
  append(s, "{\"uptime_s\":%.1f,\"cameras\":[",
         std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count());
  for (std::size_t c = 0; c < cams_.size(); ++c) {
    Camera& cam = *cams_[c];
    if (c) s += ",";
    const protocol::CameraStatus st = camera_status_of(cam.info.channel, cam.frame_rate_hz);
    const std::string_view state = protocol::to_string(st.state);
    append(s, "{\"id\":%u,\"status\":{\"state\":\"%.*s\",\"frame_rate_hz\":%.1f,\"frames\":%" PRIu64
              ",\"triggers\":%" PRIu64 ",\"missed_triggers\":%" PRIu64 ",\"drops_capture\":%" PRIu64,
           unsigned(st.camera_id), int(state.size()), state.data(), double(st.frame_rate_hz), st.frames, st.triggers,
           st.missed_triggers, st.drops_capture);
    append(s, ",\"drops_detect\":%" PRIu64 ",\"drops_report\":%" PRIu64 ",\"bad_frames\":%" PRIu64
              ",\"points_truncated\":%" PRIu64 ",\"active_tracks\":%u,\"reopens\":%u,\"usb_resets\":%u}",
           st.drops_detect, st.drops_report, st.bad_frames, st.points_truncated, st.active_tracks, st.reopens,
           st.usb_resets);
    if (const LiveResult* r = cam.results.latest()) {
      append(s, ",\"result\":{\"seq\":%" PRIu64 ",\"points\":%u,\"tracks\":[", r->seq, r->points);
      for (std::uint32_t i = 0; i < r->count; ++i) {
        const LiveTrack& t = r->tracks[i];
        append(s, "%s{\"id\":%u,\"signal\":%d,\"target\":%d,\"x\":%.1f,\"y\":%.1f,\"confidence\":%.2f,\"predicted\":%s}",
               i ? "," : "", t.id, int(t.signal), int(t.target), double(t.x), double(t.y), double(t.confidence),
               t.predicted ? "true" : "false");
      }
      s += "],\"drones\":[";
      for (std::uint32_t i = 0; i < r->drone_count; ++i) {
        const LiveDrone& d = r->drones[i];
        // Never a bare nan in JSON (the filter's state is finite, but a page must parse).
        append(s, "%s{\"target\":%d,\"leds\":%u,\"from_brightness\":%s,\"distance_m\":", i ? "," : "",
               int(d.target), unsigned(d.leds), d.from_brightness ? "true" : "false");
        if (std::isfinite(d.distance_m)) append(s, "%.2f", double(d.distance_m));
        else s += "null";
        s += ",\"heading_deg\":";
        if (d.heading_known && std::isfinite(d.heading_deg)) append(s, "%.1f}", double(d.heading_deg));
        else s += "null}";
      }
      s += "]}";
    } else {
      s += ",\"result\":null";
    }
    std::shared_ptr<const EncodedFrame> f;
    {
      std::lock_guard lock(cam.frame_mutex);
      f = cam.frame;
    }
    if (f) {
      append(s, ",\"image\":{\"seq\":%" PRIu64 ",\"scale\":%d,\"width\":%d,\"height\":%d,\"points\":[", f->seq, f->scale,
             f->width, f->height);
      for (std::size_t i = 0; i < f->points.size(); ++i)
        append(s, "%s[%.1f,%.1f]", i ? "," : "", double(f->points[i].x), double(f->points[i].y));
      s += "],\"rois\":[";
      for (std::size_t i = 0; i < f->rois.size(); ++i)
        append(s, "%s[%d,%d,%d,%d]", i ? "," : "", f->rois[i].x0, f->rois[i].y0, f->rois[i].x1, f->rois[i].y1);
      s += "]}";
    } else {
      s += ",\"image\":null";
    }
    append(s, ",\"history\":{\"period_s\":%.1f,", std::chrono::duration<double>(kSamplePeriod).count());
    append_series(s, "points", cam.history, &Bin::points);
    s += ",";
    append_series(s, "tracks", cam.history, &Bin::tracks);
    s += ",";
    append_series(s, "presence", cam.history, &Bin::presence);
    s += "}}";
  }
  const LiveViewStats st = stats();
  append(s, "],\"encoder\":{\"frames\":%" PRIu64 ",\"cpu_ms_per_frame\":%.3f,\"png_bytes\":%" PRIu64 "}}\n",
         st.frames_encoded, st.frames_encoded ? double(st.encoder_cpu_ns) * 1e-6 / double(st.frames_encoded) : 0.0,
         st.png_bytes);
  return s;
}

}  // namespace uvdar::daemon
