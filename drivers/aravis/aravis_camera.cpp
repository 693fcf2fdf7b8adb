#include "drivers/aravis/aravis_camera.hpp"

#include <arv.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <utility>

#include "drivers/aravis/receive_buffer.hpp"
#include "drivers/edge_frame_pairer.hpp"
#include "drivers/time_util.hpp"
#include "drivers/usb/usb_devices.hpp"
#include "pipeline/frame_pool.hpp"

namespace uvdar::drivers::aravis {

namespace {

// Takes a GError's message (and frees it); empty when there was none.
std::string take(GError*& e) {
  if (!e) return {};
  std::string s = e->message ? e->message : "unknown Aravis error";
  g_clear_error(&e);
  return s;
}

struct DiscoveredCamera {
  std::string id, model, serial, address, protocol, vendor;
};

std::vector<DiscoveredCamera> discover() {
  arv_update_device_list();
  std::vector<DiscoveredCamera> out;
  const unsigned n = arv_get_n_devices();
  auto str = [](const char* s) { return std::string(s ? s : ""); };
  for (unsigned i = 0; i < n; ++i)
    out.push_back({str(arv_get_device_id(i)), str(arv_get_device_model(i)), str(arv_get_device_serial_nbr(i)),
                   str(arv_get_device_address(i)), str(arv_get_device_protocol(i)), str(arv_get_device_vendor(i))});
  return out;
}

std::string describe_list(const std::vector<DiscoveredCamera>& cams) {
  if (cams.empty()) return "Aravis discovered no camera (check the cable, the interface's IP address, or the udev rule)";
  std::string s = "Aravis discovered:";
  for (const auto& c : cams) s += " '" + c.id + "' (serial " + c.serial + ", " + c.address + ");";
  return s;
}

int bits_of(ArvPixelFormat f) {
  switch (f) {
    case ARV_PIXEL_FORMAT_MONO_8: return 8;
    case ARV_PIXEL_FORMAT_MONO_10: return 10;
    case ARV_PIXEL_FORMAT_MONO_12: return 12;
    case ARV_PIXEL_FORMAT_MONO_16: return 16;
    default: return 0;
  }
}

constexpr std::size_t kGenerations = 8;  // stream generations kept alive for late releases
constexpr std::uint32_t kIndexBits = 16;

class AravisCamera final : public Camera, public pipeline::BufferReleaser {
 public:
  AravisCamera(const CameraSpec& spec, AravisOptions options) : spec_(spec), options_(std::move(options)) {
    event_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  }

  ~AravisCamera() override {
    hotplug_.stop();
    stop();
    stop_reopen_thread();
    for (Generation& g : gens_) retire(g);
    close_camera();
    if (event_fd_ >= 0) ::close(event_fd_);
  }

  std::string describe() const override {
    return "Aravis " + model_ + " '" + device_id_ + "' (serial " + serial_ + (is_usb_ ? ", USB3 Vision" : ", GigE Vision") +
           ") " + std::to_string(width_) + "x" + std::to_string(height_) + " " + settings_.pixel_format +
           (hotplug_note_.empty() ? std::string() : "; " + hotplug_note_);
  }

  Validation validate(CameraSettings& s) const override {
    Validation v;
    auto* self = const_cast<AravisCamera*>(this);  // opening the device to read its bounds
    if (std::string e = self->open_camera(); !e.empty()) {
      v.invalid(e);
      return v;
    }
    GError* err = nullptr;
    guint n = 0;
    const char** formats = arv_camera_dup_available_pixel_formats_as_strings(camera_, &n, &err);
    take(err);
    bool offered = false;
    std::string list;
    for (guint i = 0; formats && i < n; ++i) {
      list += (list.empty() ? "" : ", ") + std::string(formats[i]);
      offered |= s.pixel_format == formats[i];
    }
    g_free(formats);
    if (s.pixel_format != "Mono8" && s.pixel_format != "Mono10" && s.pixel_format != "Mono12" && s.pixel_format != "Mono16")
      v.invalid("pixel_format '" + s.pixel_format + "': the pipeline takes Mono8, Mono10, Mono12 or Mono16 (unpacked)");
    else if (!offered && n > 0)
      v.invalid("the camera does not offer pixel_format '" + s.pixel_format + "' (it offers " + list + ")");
    int sw = 0, sh = 0;
    arv_camera_get_sensor_size(camera_, &sw, &sh, &err);
    take(err);
    if (s.roi.width == 0 || s.roi.height == 0) {
      s.roi = {0, 0, sw, sh};
    } else if (s.roi.x < 0 || s.roi.y < 0 || s.roi.x + s.roi.width > sw || s.roi.y + s.roi.height > sh) {
      v.adjusted("roi clipped to the " + std::to_string(sw) + "x" + std::to_string(sh) + " sensor");
      s.roi.x = std::clamp(s.roi.x, 0, sw - 1);
      s.roi.y = std::clamp(s.roi.y, 0, sh - 1);
      s.roi.width = std::min(s.roi.width, sw - s.roi.x);
      s.roi.height = std::min(s.roi.height, sh - s.roi.y);
    }
    double lo = 0, hi = 0;
    arv_camera_get_exposure_time_bounds(camera_, &lo, &hi, &err);
    if (take(err).empty() && hi > lo && (s.exposure_us < lo || s.exposure_us > hi)) {
      v.adjusted("exposure_us " + std::to_string(s.exposure_us) + " clamped to the camera's " + std::to_string(lo) +
                 ".." + std::to_string(hi));
      s.exposure_us = std::clamp(s.exposure_us, lo, hi);
    }
    arv_camera_get_gain_bounds(camera_, &lo, &hi, &err);
    if (take(err).empty() && hi > lo && (s.gain_db < lo || s.gain_db > hi)) {
      v.adjusted("gain_db clamped to the camera's " + std::to_string(lo) + ".." + std::to_string(hi));
      s.gain_db = std::clamp(s.gain_db, lo, hi);
    }
    if (s.trigger == TriggerMode::kFreeRun) {
      arv_camera_get_frame_rate_bounds(camera_, &lo, &hi, &err);
      if (take(err).empty() && hi > lo && (s.frame_rate_hz < lo || s.frame_rate_hz > hi)) {
        v.adjusted("frame_rate_hz clamped to the camera's " + std::to_string(lo) + ".." + std::to_string(hi));
        s.frame_rate_hz = std::clamp(s.frame_rate_hz, lo, hi);
      }
    }
    if (s.trigger != TriggerMode::kFreeRun && !arv_camera_is_feature_available(camera_, "TriggerMode", &err)) {
      take(err);
      v.invalid("the camera has no TriggerMode feature: use trigger = \"free-run\"");
    }
    if (arv_camera_is_gv_device(camera_)) {
      const std::size_t frame_bytes = std::size_t(s.roi.width) * std::size_t(s.roi.height) * (s.pixel_format == "Mono8" ? 1 : 2);
      const std::string w = receive_buffer_warning(read_receive_buffer_facts(frame_bytes, std::size_t(options_.socket_buffer_bytes)));
      if (!w.empty()) v.notes.push_back(w);  // a warning: the settings stand
    }
    return v;
  }

  std::string configure(const CameraSettings& s) override {
    settings_ = s;
    if (std::string e = open_camera(); !e.empty()) return e;
    return apply_settings();
  }

  std::string start() override {
    if (!camera_) return "camera not configured";
    stop_requested_ = false;
    pool_.reset();
    if (bits_ > 8) pool_ = std::make_unique<pipeline::FramePool>(spec_.buffers, width_, height_);
    reset_pairing();
    if (std::string e = start_stream(); !e.empty()) return e;
    state_.store(State::kStreaming, std::memory_order_release);
    return {};
  }

  void stop() override {
    stop_requested_ = true;
    stop_reopen_thread();
    if (camera_ && state_.load() == State::kStreaming) {
      GError* err = nullptr;
      arv_camera_stop_acquisition(camera_, &err);
      take(err);
    }
    state_.store(State::kStopped);
  }

  bool wants_clock() const override { return settings_.trigger != TriggerMode::kFreeRun; }
  int event_fd() const override { return event_fd_; }
  int width() const override { return width_; }
  int height() const override { return height_; }

  void trigger(const ClockEdge& edge) override {
    if (settings_.trigger == TriggerMode::kFreeRun) return;
    if (state_.load(std::memory_order_acquire) != State::kStreaming) return;
    if (settings_.trigger == TriggerMode::kSoftware) {
      // The camera exposes when the command reaches it, not at the clock edge: a capture
      // thread that read two edges late sends their triggers back to back, and the frames
      // are taken then. Pair by when the command went out; the sequence number is the edge's,
      // and a command sent too late after its edge makes the frame a gap (EdgeFramePairer).
      pairer_.on_trigger_sent(edge, mono_ns());
      GError* err = nullptr;
      arv_camera_software_trigger(camera_, &err);
      if (err) {
        // The camera did not take a control command: it is gone (a GigE command that
        // times out has already cost its retries; do not pay that on every edge).
        ++trigger_errors_;
        begin_reopen("software trigger failed: " + take(err));
        return;
      }
    }
    if (settings_.trigger != TriggerMode::kSoftware) pairer_.on_edge(edge);
    if (last_frame_ns_ == 0) last_frame_ns_ = edge.t_mono_ns;  // the stall clock starts with the first trigger
    check_stall(edge.t_mono_ns);
  }

  AcquireResult acquire(pipeline::FrameHandle& frame, CameraEvent& event) override {
    std::uint64_t n = 0;
    (void)!::read(event_fd_, &n, sizeof n);
    State st = state_.load(std::memory_order_acquire);
    if (st == State::kStreaming && lost_.exchange(false)) {
      begin_reopen("control of the camera was lost (Aravis control-lost)");
      st = State::kLost;
    }
    if (!pending_event_.empty()) {
      event.kind = pending_event_kind_;
      event.message = std::exchange(pending_event_, {});
      return AcquireResult::kEvent;
    }
    if (st == State::kLost && reopen_failed_.exchange(false)) {
      std::lock_guard lock(reopen_mutex_);  // only while the camera is lost
      event.kind = CameraEventKind::kError;
      event.message = last_reopen_error_;
      return AcquireResult::kEvent;
    }
    if (st == State::kReopened) {
      reset_pairing();
      state_.store(State::kStreaming, std::memory_order_release);
      event.kind = CameraEventKind::kReconnected;
      event.message = "camera reopened (" + std::to_string(reopens_.load()) + " reopen(s) so far)";
      return AcquireResult::kEvent;
    }
    if (st != State::kStreaming) return AcquireResult::kNothing;
    Generation& g = gens_[gen_];
    ArvBuffer* b = arv_stream_try_pop_buffer(g.stream.load(std::memory_order_relaxed));
    if (!b) {
      if (settings_.trigger == TriggerMode::kFreeRun) check_stall(mono_ns());
      return AcquireResult::kNothing;
    }
    return deliver(g, b, frame);
  }

  // From any pipeline stage: the buffer goes back into its stream, or, when that stream
  // was dropped after a loss, its popped reference is given up.
  void release(std::uint32_t index) override {
    Generation& g = gens_[index >> kIndexBits];
    const std::uint32_t i = index & ((1u << kIndexBits) - 1);
    g.users.fetch_add(1, std::memory_order_acq_rel);
    if (ArvStream* st = g.stream.load(std::memory_order_acquire)) arv_stream_push_buffer(st, g.buffers[i]);
    else g_object_unref(g.buffers[i]);
    g.users.fetch_sub(1, std::memory_order_release);
    g.outstanding.fetch_sub(1, std::memory_order_release);
  }

  CameraHealth health() const override {
    return {reopens_.load(), usb_resets_.load(), pairer_.frames_without_edge(), pairer_.edges_without_frame()};
  }

 private:
  enum class State : std::uint8_t { kStopped, kStreaming, kLost, kReopened };

  // One stream with its buffers. Buffers carry their index as user data, and we hold our
  // own reference on each, so a buffer still in the pipeline outlives a lost stream.
  struct Generation {
    std::atomic<ArvStream*> stream{nullptr};
    std::atomic<int> users{0};  // release() calls inside the stream pointer right now
    std::vector<ArvBuffer*> buffers;
    std::vector<std::atomic<std::int64_t>> arrival_ns;  // written by the stream thread
    std::atomic<int> outstanding{0};
  };

  static void on_stream_event(void* user, ArvStreamCallbackType type, ArvBuffer* buffer) {
    auto* self = static_cast<AravisCamera*>(user);
    if (type != ARV_STREAM_CALLBACK_TYPE_BUFFER_DONE || !buffer) return;
    // The arrival time, taken on the stream thread the moment the buffer completes: the
    // pairing clock for hardware-triggered frames.
    const auto idx = std::uintptr_t(arv_buffer_get_user_data(buffer));
    Generation& g = self->gens_[idx >> kIndexBits];
    const std::size_t i = idx & ((1u << kIndexBits) - 1);
    if (i < g.arrival_ns.size()) g.arrival_ns[i].store(mono_ns(), std::memory_order_release);
    const std::uint64_t one = 1;
    (void)!::write(self->event_fd_, &one, sizeof one);
  }

  static void on_control_lost(ArvDevice*, gpointer user) {
    auto* self = static_cast<AravisCamera*>(user);
    self->lost_.store(true);
    const std::uint64_t one = 1;
    (void)!::write(self->event_fd_, &one, sizeof one);
  }

  AcquireResult deliver(Generation& g, ArvBuffer* b, pipeline::FrameHandle& frame) {
    const auto idx = std::uint32_t(std::uintptr_t(arv_buffer_get_user_data(b)));
    const std::size_t i = idx & ((1u << kIndexBits) - 1);
    const std::int64_t arrival = i < g.arrival_ns.size() ? g.arrival_ns[i].load(std::memory_order_acquire) : mono_ns();
    last_frame_ns_ = arrival;
    // When the frame was taken: the camera's own timestamp on the host clock, free of the
    // delivery jitter that arrival carries (a camera that stamps nothing, or a broken
    // buffer whose leader may be missing: arrival).
    const ArvBufferStatus status = arv_buffer_get_status(b);
    const std::uint64_t device_ns = status == ARV_BUFFER_STATUS_SUCCESS ? arv_buffer_get_timestamp(b) : 0;
    const std::int64_t taken = device_ns != 0 ? pairer_.map_device_time(std::int64_t(device_ns), arrival) : arrival;
    frame = {};
    frame.meta.camera_id = spec_.id;
    frame.meta.exposure_us = std::uint32_t(settings_.exposure_us);
    // The sequence number: the camera's frame counter in free-run, the paired edge otherwise.
    bool have_seq = false;
    if (settings_.trigger == TriggerMode::kFreeRun) {
      frame.meta.trigger_seq = unwrap_frame_id(arv_buffer_get_frame_id(b));
      frame.meta.t_trigger_mono_ns = taken - std::int64_t(settings_.exposure_us * 1e3);
      have_seq = true;
    } else {
      ClockEdge edge;
      // A stamped frame mapped before the clock map settled (the first frames after a
      // start, a reopen or a device clock jump; see EdgeFramePairer::last_mapping_estimated)
      // only teaches the map: start-up deliveries are the slowest, and a frame mapped from
      // them takes a later edge's number. It becomes a gap, its edge an edge without frame.
      // A broken buffer is not paired at all: it has no timestamp, and its arrival time is
      // in another domain than the mapped times the latency is learned in. Its edge expires
      // (an edge without frame), which is what a lost frame is.
      if (status == ARV_BUFFER_STATUS_SUCCESS) {
        if (device_ns != 0 && !pairer_.last_mapping_estimated()) pairer_.skip_frame();
        else have_seq = pairer_.pair(taken, edge, device_ns != 0 ? EdgeFramePairer::FrameTime::kTaken
                                                                : EdgeFramePairer::FrameTime::kArrival);
      }
      frame.meta.trigger_seq = edge.seq;
      frame.meta.t_trigger_mono_ns = edge.t_mono_ns;
    }
    frame.meta.t_trigger_real_ns = mono_to_real_ns(frame.meta.t_trigger_mono_ns);
    const void* data = nullptr;
    std::size_t size = 0;
    if (status == ARV_BUFFER_STATUS_SUCCESS) data = arv_buffer_get_data(b, &size);
    const std::size_t need = std::size_t(width_) * height_ * (bits_ > 8 ? 2 : 1);
    if (status != ARV_BUFFER_STATUS_SUCCESS || !have_seq || !data || size < need) {
      // Incomplete, timed out or unpaired: a gap downstream, never a dark frame.
      frame.meta.status = status == ARV_BUFFER_STATUS_SUCCESS ? pipeline::BufferStatus::kLost : pipeline::BufferStatus::kIncomplete;
      arv_stream_push_buffer(g.stream.load(std::memory_order_relaxed), b);
      return AcquireResult::kBadFrame;
    }
    frame.view = {static_cast<const std::uint8_t*>(data), width_, height_, width_};
    if (bits_ > 8) {
      // The pipeline is 8-bit: keep the top bits of each unpacked little-endian sample.
      const int slot = pool_->acquire();
      if (slot < 0) {
        frame.meta.status = pipeline::BufferStatus::kLost;
        arv_stream_push_buffer(g.stream.load(std::memory_order_relaxed), b);
        return AcquireResult::kBadFrame;
      }
      const auto* src = static_cast<const std::uint16_t*>(data);
      std::uint8_t* dst = pool_->data(std::size_t(slot));
      const int shift = bits_ - 8;
      for (std::size_t p = 0, n = std::size_t(width_) * height_; p < n; ++p)
        dst[p] = std::uint8_t(std::min<unsigned>(src[p] >> shift, 255u));
      arv_stream_push_buffer(g.stream.load(std::memory_order_relaxed), b);
      frame.view = pool_->view(std::size_t(slot));
      frame.releaser = pool_.get();
      frame.buffer_index = std::uint32_t(slot);
      return AcquireResult::kFrame;
    }
    g.outstanding.fetch_add(1, std::memory_order_relaxed);
    frame.releaser = this;
    frame.buffer_index = idx;
    return AcquireResult::kFrame;
  }

  // GigE Vision block ids are 16 bits (0 is never used); USB3 Vision's are 64.
  std::uint64_t unwrap_frame_id(std::uint64_t raw) {
    if (!have_frame_id_) {
      have_frame_id_ = true;
      frame_id_base_ = 0;
    } else if (raw < last_frame_id_ && last_frame_id_ - raw > 30000 && last_frame_id_ <= 0xffff) {
      frame_id_base_ += 0xffff;  // wrapped past 65535 (skipping 0)
    }
    last_frame_id_ = raw;
    return frame_id_base_ + raw;
  }

  void reset_pairing() {
    const double rate = settings_.trigger == TriggerMode::kFreeRun ? settings_.frame_rate_hz : clock_rate_hz();
    const std::int64_t period = std::int64_t(1e9 / std::max(rate, 0.1));
    // Default: exposure, plus the frame's transfer at 100 MB/s (a GigE link's payload rate;
    // USB3 is faster). Not a share of the period: at 10 Hz a quarter period is 25 ms, which
    // sits at the edge of the pairing window for a camera that delivers in 2 ms.
    const double payload_bytes = double(width_) * height_ * (bits_ > 8 ? 2 : 1);
    const double latency_us = options_.expected_latency_us > 0 ? options_.expected_latency_us
                                                               : settings_.exposure_us + payload_bytes / 100.0;
    pairer_.reset(period, std::int64_t(latency_us * 1e3));
    last_frame_ns_ = 0;
    have_frame_id_ = false;
  }
  double clock_rate_hz() const { return settings_.trigger_rate_hz > 0 ? settings_.trigger_rate_hz : 60.0; }

  void check_stall(std::int64_t now) {
    if (last_frame_ns_ == 0 || options_.stall_timeout_ms <= 0) return;
    if (now - last_frame_ns_ > std::int64_t(options_.stall_timeout_ms * 1e6))
      begin_reopen("no frame for " + std::to_string(int(options_.stall_timeout_ms)) + " ms");
  }

  // Capture thread: hand the camera to the reopen thread. The capture loop keeps polling
  // (the clock, the stop fd); acquire() reports kReconnected when the camera is back.
  void begin_reopen(const std::string& why) {
    if (state_.load() != State::kStreaming) return;
    state_.store(State::kLost, std::memory_order_release);
    pending_event_kind_ = CameraEventKind::kDisconnected;
    pending_event_ = why + "; reopening with back-off";
    const std::uint64_t one = 1;
    (void)!::write(event_fd_, &one, sizeof one);
    stop_reopen_thread();
    reopen_stop_ = false;
    reopen_thread_ = std::thread([this] { reopen_loop(); });
  }

  void reopen_loop() {
    double wait_ms = options_.reopen_min_ms;
    {
      GError* err = nullptr;
      if (camera_) arv_camera_stop_acquisition(camera_, &err);
      take(err);
    }
    // The stream holds the device: drop it, or the old connection keeps the camera's
    // control channel and the new one cannot write a register.
    drop_stream(gens_[gen_]);
    close_camera();
    lost_.store(false);
    while (true) {
      {
        std::unique_lock lock(reopen_mutex_);
        if (reopen_cv_.wait_for(lock, std::chrono::duration<double, std::milli>(wait_ms), [this] { return reopen_stop_ || reopen_wake_; }) &&
            reopen_stop_)
          return;
        reopen_wake_ = false;
      }
      if (is_usb_ && options_.usb_reset_on_stall && !serial_.empty()) {
        if (usb::reset_usb_camera(serial_).empty()) ++usb_resets_;
      }
      close_camera();
      lost_.store(false);  // a control-lost from the connection just closed is stale
      std::string err = open_camera();
      if (err.empty()) err = apply_settings();
      if (err.empty()) err = start_stream();
      if (!err.empty()) drop_stream(gens_[gen_]);
      if (err.empty()) {
        ++reopens_;
        state_.store(State::kReopened, std::memory_order_release);
        const std::uint64_t one = 1;
        (void)!::write(event_fd_, &one, sizeof one);
        return;
      }
      {
        std::lock_guard lock(reopen_mutex_);
        last_reopen_error_ = "reopen attempt failed: " + err;
      }
      reopen_failed_.store(true, std::memory_order_release);
      const std::uint64_t one = 1;
      (void)!::write(event_fd_, &one, sizeof one);
      wait_ms = std::min(wait_ms * 2, options_.reopen_max_ms);
    }
  }

  void stop_reopen_thread() {
    {
      std::lock_guard lock(reopen_mutex_);
      reopen_stop_ = true;
    }
    reopen_cv_.notify_all();
    if (reopen_thread_.joinable()) reopen_thread_.join();
  }

  // Finds the device the options name; empty on success.
  std::string resolve(std::string& id) {
    const std::string& want = options_.device;
    if (!want.empty()) {
      // Ids and addresses open directly (no discovery round trip).
      GError* err = nullptr;
      ArvCamera* c = arv_camera_new(want.c_str(), &err);
      take(err);
      if (c) {
        camera_ = c;
        id = want;
        return {};
      }
    }
    const std::vector<DiscoveredCamera> cams = discover();
    for (const auto& c : cams)
      if (want.empty() || c.serial == want || c.id == want || c.address == want) {
        id = c.id;
        return {};
      }
    return "no camera matches device '" + want + "': " + describe_list(cams);
  }

  std::string open_camera() {
    if (camera_) return {};
    std::string id;
    if (std::string e = resolve(id); !e.empty()) return e;
    if (!camera_) {
      GError* err = nullptr;
      camera_ = arv_camera_new(id.c_str(), &err);
      if (!camera_) return "cannot open camera '" + id + "': " + take(err);
    }
    GError* err = nullptr;
    const char* model = arv_camera_get_model_name(camera_, &err);
    take(err);
    const char* serial = arv_camera_get_device_serial_number(camera_, &err);
    take(err);
    model_ = model ? model : "?";
    serial_ = serial ? serial : "";
    device_id_ = id;
    is_usb_ = arv_camera_is_uv_device(camera_);
    if (is_usb_ && !hotplug_started_) start_hotplug();
    ArvDevice* dev = arv_camera_get_device(camera_);
    if (dev) lost_handler_ = g_signal_connect(dev, "control-lost", G_CALLBACK(on_control_lost), this);
    return {};
  }

  // A USB camera that comes back on the bus is reopened at once, not at the next back-off
  // step. Without hotplug support the back-off alone does it.
  void start_hotplug() {
    hotplug_started_ = true;
    hotplug_note_ = hotplug_.start([this](bool arrived, const usb::UsbCameraInfo& info) {
      if (!arrived || (!serial_.empty() && !info.serial.empty() && info.serial != serial_)) return;
      {
        std::lock_guard lock(reopen_mutex_);
        reopen_wake_ = true;
      }
      reopen_cv_.notify_all();
    });
  }

  void close_camera() {
    if (!camera_) return;
    if (ArvDevice* dev = arv_camera_get_device(camera_); dev && lost_handler_) g_signal_handler_disconnect(dev, lost_handler_);
    lost_handler_ = 0;
    g_object_unref(camera_);
    camera_ = nullptr;
  }

  std::string apply_settings() {
    GError* err = nullptr;
    const CameraSettings& s = settings_;
    auto fail = [&](const std::string& what) { return what + ": " + take(err); };
    arv_camera_set_pixel_format_from_string(camera_, s.pixel_format.c_str(), &err);
    if (err) return fail("pixel_format " + s.pixel_format);
    int w = s.roi.width, h = s.roi.height;
    if (w == 0 || h == 0) arv_camera_get_sensor_size(camera_, &w, &h, &err);
    take(err);
    arv_camera_set_region(camera_, s.roi.x, s.roi.y, w, h, &err);
    if (err) return fail("roi");
    int x = 0, y = 0;
    arv_camera_get_region(camera_, &x, &y, &width_, &height_, &err);
    if (err) return fail("reading back the region");
    bits_ = bits_of(arv_camera_get_pixel_format(camera_, &err));
    take(err);
    if (bits_ == 0) return "the camera did not switch to " + s.pixel_format;
    arv_camera_set_acquisition_mode(camera_, ARV_ACQUISITION_MODE_CONTINUOUS, &err);
    if (err) return fail("acquisition mode");
    // Frame rate first: setting it clears the trigger configuration.
    if (s.trigger == TriggerMode::kFreeRun) {
      arv_camera_clear_triggers(camera_, &err);
      take(err);
      arv_camera_set_frame_rate(camera_, s.frame_rate_hz, &err);
      if (err) return fail("frame_rate_hz");
    } else {
      arv_camera_set_string(camera_, "TriggerSelector", "FrameStart", &err);
      if (err) return fail("TriggerSelector=FrameStart");
      arv_camera_set_string(camera_, "TriggerMode", "On", &err);
      if (err) return fail("TriggerMode=On");
      const std::string source = s.trigger == TriggerMode::kSoftware ? "Software" : s.trigger_source;
      arv_camera_set_string(camera_, "TriggerSource", source.c_str(), &err);
      if (err) return fail("TriggerSource=" + source);
      if (s.trigger != TriggerMode::kSoftware && arv_camera_is_feature_available(camera_, "TriggerActivation", nullptr)) {
        arv_camera_set_string(camera_, "TriggerActivation", s.trigger_activation.c_str(), &err);
        if (err) return fail("TriggerActivation=" + s.trigger_activation);
      }
    }
    arv_camera_set_exposure_time(camera_, s.exposure_us, &err);
    if (err) return fail("exposure_us");
    if (arv_camera_is_gain_available(camera_, nullptr)) {
      arv_camera_set_gain(camera_, s.gain_db, &err);
      if (err) return fail("gain_db");
    }
    if (arv_camera_is_gv_device(camera_)) {
      if (options_.packet_size > 0) arv_camera_gv_set_packet_size(camera_, options_.packet_size, &err);
      else arv_camera_gv_auto_packet_size(camera_, &err);
      if (err) return fail("packet_size");
    }
    return {};
  }

  std::string start_stream() {
    GError* err = nullptr;
    const std::size_t next = stream_started_ ? (gen_ + 1) % kGenerations : gen_;
    Generation& g = gens_[next];
    retire(g);
    const guint payload = arv_camera_get_payload(camera_, &err);
    if (err) return "payload size: " + take(err);
    // Before the stream exists: its thread calls on_stream_event, which reads arrival_ns,
    // and creating the thread is what orders this write before those reads (TSan found the
    // assignment after arv_camera_create_stream racing with the callback).
    g.buffers.clear();
    g.arrival_ns = std::vector<std::atomic<std::int64_t>>(spec_.buffers);
    ArvStream* stream = arv_camera_create_stream(camera_, on_stream_event, this, &err);
    if (!stream) return "cannot create the stream: " + take(err);
    if (ARV_IS_GV_STREAM(stream))
      g_object_set(stream, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_FIXED, "socket-buffer-size",
                   options_.socket_buffer_bytes, nullptr);
    for (std::size_t i = 0; i < spec_.buffers; ++i) {
      const auto tag = (std::uintptr_t(next) << kIndexBits) | i;
      ArvBuffer* b = arv_buffer_new_full(payload, nullptr, reinterpret_cast<void*>(tag), nullptr);
      g_object_ref(b);  // ours: survives the stream
      g.buffers.push_back(b);
      arv_stream_push_buffer(stream, b);
    }
    g.stream.store(stream, std::memory_order_release);
    gen_ = next;
    stream_started_ = true;
    arv_camera_start_acquisition(camera_, &err);
    if (err) return "cannot start acquisition: " + take(err);
    return {};
  }

  // Frees a generation whose buffers are all back (a buffer the pipeline still holds
  // keeps its memory: we hold a reference until then).
  void retire(Generation& g) {
    if (g.outstanding.load(std::memory_order_acquire) > 0) return;
    drop_stream(g);
    for (ArvBuffer* b : g.buffers) g_object_unref(b);
    g.buffers.clear();
  }

  // Ends a stream (its thread and its hold on the device). A release() racing with this
  // either pushed before the pointer went or sees null; we wait out the ones inside.
  void drop_stream(Generation& g) {
    ArvStream* st = g.stream.exchange(nullptr, std::memory_order_acq_rel);
    while (g.users.load(std::memory_order_acquire) > 0) std::this_thread::yield();
    if (st) g_object_unref(st);
  }

  CameraSpec spec_;
  AravisOptions options_;
  CameraSettings settings_;
  ArvCamera* camera_ = nullptr;
  gulong lost_handler_ = 0;
  std::string model_, serial_, device_id_;
  bool is_usb_ = false;
  int width_ = 0, height_ = 0, bits_ = 8;
  int event_fd_ = -1;
  std::array<Generation, kGenerations> gens_;
  std::size_t gen_ = 0;
  bool stream_started_ = false;
  std::unique_ptr<pipeline::FramePool> pool_;
  EdgeFramePairer pairer_;  // and the camera's clock mapped onto the host's
  std::int64_t last_frame_ns_ = 0;
  bool have_frame_id_ = false;
  std::uint64_t last_frame_id_ = 0, frame_id_base_ = 0;
  std::uint64_t trigger_errors_ = 0;
  std::atomic<State> state_{State::kStopped};
  std::atomic<bool> lost_{false};
  bool stop_requested_ = false;
  std::string pending_event_;
  CameraEventKind pending_event_kind_ = CameraEventKind::kError;
  std::thread reopen_thread_;
  std::mutex reopen_mutex_;  // the reopen thread's wake-up only; never taken per frame
  std::condition_variable reopen_cv_;
  bool reopen_stop_ = false, reopen_wake_ = false;
  std::atomic<std::uint64_t> reopens_{0}, usb_resets_{0};
  std::string last_reopen_error_;  // guarded by reopen_mutex_
  usb::HotplugMonitor hotplug_;
  bool hotplug_started_ = false;
  std::string hotplug_note_;  // why hotplug is unavailable, if it is
  std::atomic<bool> reopen_failed_{false};
};

}  // namespace

std::unique_ptr<Camera> make_aravis_camera(const CameraSpec& spec, std::string& error) {
  const auto* opt = std::any_cast<AravisOptions>(&spec.options);
  if (!opt) {
    error = "aravis camera: no [camera.aravis] options";
    return nullptr;
  }
  return std::make_unique<AravisCamera>(spec, *opt);
}

std::vector<std::string> list_aravis_cameras() {
  std::vector<std::string> out;
  for (const auto& c : discover())
    out.push_back(c.id + ": " + c.vendor + " " + c.model + ", serial " + c.serial + ", " + c.protocol + " at " + c.address);
  if (out.empty()) out.push_back("no GenICam camera discovered (GigE Vision on any interface, USB3 Vision on the bus)");
  return out;
}

void register_aravis_backend(BackendRegistry& registry) {
  registry.add_camera("aravis", "GenICam cameras (GigE Vision, USB3 Vision) through Aravis 0.8",
                      [](const CameraSpec& spec, std::string& error) { return make_aravis_camera(spec, error); });
}

}  // namespace uvdar::drivers::aravis
