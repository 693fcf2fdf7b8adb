#include "drivers/v4l2/v4l2_camera.hpp"

#include <linux/videodev2.h>
#include <sys/epoll.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <glob.h>
#include <utility>

#include "drivers/edge_frame_pairer.hpp"
#include "drivers/time_util.hpp"
#include "pipeline/frame_pool.hpp"

namespace uvdar::drivers::v4l2 {

namespace {

struct MonoFormat {
  std::uint32_t fourcc;
  const char* name;  // as in CameraSettings::pixel_format
  int bits;
};
constexpr MonoFormat kFormats[] = {
    {V4L2_PIX_FMT_GREY, "Mono8", 8},
    {V4L2_PIX_FMT_Y10, "Mono10", 10},
    {V4L2_PIX_FMT_Y12, "Mono12", 12},
    {V4L2_PIX_FMT_Y16, "Mono16", 16},
};

const MonoFormat* format_by_name(const std::string& n) {
  for (const auto& f : kFormats)
    if (n == f.name) return &f;
  return nullptr;
}

std::string fourcc_text(std::uint32_t f) {
  return {char(f & 0xff), char((f >> 8) & 0xff), char((f >> 16) & 0xff), char((f >> 24) & 0xff)};
}

std::string errno_hint(int err) {
  std::string s = std::strerror(err);
  if (err == EACCES) s += " (add the service user to group `video`)";
  if (err == ENOENT) s += " (no such device: `uvdar-rx --list-devices` lists them)";
  if (err == EBUSY) s += " (another program is streaming from it)";
  return s;
}

constexpr std::uint32_t kIndexBits = 16;

class V4l2Camera final : public Camera, public pipeline::BufferReleaser {
 public:
  V4l2Camera(const CameraSpec& spec, V4l2Options options)
      : spec_(spec), options_(std::move(options)), io_(options_.io ? options_.io : make_kernel_v4l2_io()) {
    epoll_fd_ = epoll_create1(EPOLL_CLOEXEC);
    timer_fd_ = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = timer_fd_;
    epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, timer_fd_, &ev);
  }

  ~V4l2Camera() override {
    stop();
    close_device();
    for (auto& m : maps_) unmap(m);
    ::close(timer_fd_);
    ::close(epoll_fd_);
  }

  std::string describe() const override {
    return "V4L2 " + card_ + " (" + driver_ + ") at " + options_.device + " " + std::to_string(width_) + "x" +
           std::to_string(height_) + " " + settings_.pixel_format;
  }

  Validation validate(CameraSettings& s) const override {
    Validation v;
    auto* self = const_cast<V4l2Camera*>(this);  // opening the device to read what it offers
    if (std::string e = self->open_device(); !e.empty()) {
      v.invalid(e);
      return v;
    }
    const MonoFormat* f = format_by_name(s.pixel_format);
    if (!f) {
      v.invalid("pixel_format '" + s.pixel_format + "': V4L2 capture takes Mono8 (GREY), Mono10 (Y10), Mono12 (Y12), Mono16 (Y16)");
    } else if (std::find(offered_.begin(), offered_.end(), f->fourcc) == offered_.end()) {
      std::string list;
      for (std::uint32_t o : offered_) list += (list.empty() ? "" : ", ") + fourcc_text(o);
      v.invalid(options_.device + " does not offer " + fourcc_text(f->fourcc) + " (" + s.pixel_format + "); it offers " +
                (list.empty() ? std::string("nothing") : list));
    }
    if (s.trigger == TriggerMode::kSoftware)
      v.invalid("V4L2 has no software trigger: use trigger = \"hardware\", \"output\" or \"free-run\"");
    if (externally_triggered(s.trigger) && self->find_control(options_.trigger_control) == 0)
      v.invalid(options_.trigger_control.empty()
                    ? "hardware trigger on V4L2 needs the sensor driver's trigger control: name it in "
                      "[camera.v4l2] trigger_control (`v4l2-ctl -l` lists the controls)"
                    : options_.device + " has no control named '" + options_.trigger_control + "'");
    if (s.roi.x != 0 || s.roi.y != 0) {
      v.adjusted("V4L2 capture: ROI offsets are not applied (the frame size is set, the crop is the driver's)");
      s.roi.x = s.roi.y = 0;
    }
    if (std::abs(s.gain_db) > 0 && self->find_control_id(V4L2_CID_ANALOGUE_GAIN) == 0 && self->find_control_id(V4L2_CID_GAIN) == 0)
      v.adjusted("the driver has no gain control: gain_db ignored");
    return v;
  }

  std::string configure(const CameraSettings& s) override {
    settings_ = s;
    if (std::string e = open_device(); !e.empty()) return e;
    return apply_settings();
  }

  std::string start() override {
    if (fd_ < 0) return "camera not configured";
    if (std::string e = start_streaming(); !e.empty()) return e;
    const double rate = settings_.trigger == TriggerMode::kFreeRun ? settings_.frame_rate_hz : settings_.trigger_rate_hz;
    pairer_.reset(std::int64_t(1e9 / std::max(rate, 0.1)),
                  std::int64_t((settings_.exposure_us + 0.25e6 / std::max(rate, 0.1)) * 1e3));
    return {};
  }

  void stop() override {
    if (streaming_) {
      int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      io_->ioctl(fd_, VIDIOC_STREAMOFF, &type);
      streaming_ = false;
    }
    disarm_timer();
  }

  bool wants_clock() const override { return settings_.trigger != TriggerMode::kFreeRun; }
  int event_fd() const override { return epoll_fd_; }
  int width() const override { return width_; }
  int height() const override { return height_; }

  void trigger(const ClockEdge& edge) override {
    if (externally_triggered(settings_.trigger) && streaming_) pairer_.on_edge(edge);
  }

  AcquireResult acquire(pipeline::FrameHandle& frame, CameraEvent& event) override {
    epoll_event evs[4];
    (void)epoll_wait(epoll_fd_, evs, 4, 0);  // level-triggered: only clears nothing; the fds drain below
    free_released_generations();
    if (!pending_event_.empty()) {
      event.kind = pending_kind_;
      event.message = std::exchange(pending_event_, {});
      return AcquireResult::kEvent;
    }
    if (lost_) return try_reopen(event);
    if (!streaming_) return AcquireResult::kNothing;
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    const int rc = io_->ioctl(fd_, VIDIOC_DQBUF, &b);
    if (rc == -EAGAIN) return AcquireResult::kNothing;
    if (rc < 0) {
      device_lost("VIDIOC_DQBUF: " + errno_hint(-rc));
      event.kind = CameraEventKind::kDisconnected;
      event.message = std::exchange(pending_event_, {});
      return AcquireResult::kEvent;
    }
    return deliver(b, frame);
  }

  // From any pipeline stage. A buffer of an older generation (the device was lost since)
  // is not queued: its mapping is freed by the capture thread once all are back.
  void release(std::uint32_t index) override {
    const std::uint32_t gen = index >> kIndexBits;
    const std::uint32_t i = index & ((1u << kIndexBits) - 1);
    if (gen == generation_.load(std::memory_order_acquire) && !lost_.load()) queue(i);
    maps_[gen % kGenerations].outstanding.fetch_sub(1, std::memory_order_release);
  }

  CameraHealth health() const override {
    return {reopens_.load(), 0, pairer_.frames_without_edge(), pairer_.edges_without_frame()};
  }

 private:
  // The mmap'd buffers of one streaming session; a lost device's stay mapped until the
  // pipeline has handed every one back. Only the capture thread changes `buffers`.
  struct Mapping {
    std::vector<std::pair<void*, std::size_t>> buffers;
    std::atomic<int> outstanding{0};
  };
  static constexpr std::uint32_t kGenerations = 8;
  Mapping& current() { return maps_[generation_.load() % kGenerations]; }

  AcquireResult deliver(const v4l2_buffer& b, pipeline::FrameHandle& frame) {
    frame = {};
    frame.meta.camera_id = spec_.id;
    frame.meta.exposure_us = std::uint32_t(settings_.exposure_us);
    const bool mono_ts = (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
    const std::int64_t t = mono_ts ? std::int64_t(b.timestamp.tv_sec) * 1'000'000'000 + b.timestamp.tv_usec * 1000 : mono_ns();
    // Driver sequence numbers that jump are frames the driver dropped: gaps downstream.
    if (have_seq_ && b.sequence > last_driver_seq_ + 1) driver_dropped_ += b.sequence - last_driver_seq_ - 1;
    if (have_seq_ && b.sequence < last_driver_seq_) seq_base_ += std::uint64_t(last_driver_seq_) + 1;  // 32-bit wrap
    have_seq_ = true;
    last_driver_seq_ = b.sequence;
    bool paired = true;
    if (settings_.trigger == TriggerMode::kFreeRun) {
      frame.meta.trigger_seq = seq_base_ + b.sequence;
      frame.meta.t_trigger_mono_ns = t;
    } else {
      ClockEdge edge;
      paired = pairer_.pair(t, edge);
      frame.meta.trigger_seq = edge.seq;
      frame.meta.t_trigger_mono_ns = edge.t_mono_ns;
    }
    frame.meta.t_trigger_real_ns = mono_to_real_ns(frame.meta.t_trigger_mono_ns);
    const std::size_t need = std::size_t(bytes_per_line_) * height_;
    if ((b.flags & V4L2_BUF_FLAG_ERROR) || b.bytesused < need || !paired || b.index >= current().buffers.size()) {
      frame.meta.status = paired ? pipeline::BufferStatus::kIncomplete : pipeline::BufferStatus::kLost;
      queue(b.index);
      return AcquireResult::kBadFrame;
    }
    const auto* data = static_cast<const std::uint8_t*>(current().buffers[b.index].first);
    if (bits_ == 8) {
      frame.view = {data, width_, height_, bytes_per_line_};
      frame.releaser = this;
      frame.buffer_index = (generation_.load() << kIndexBits) | b.index;
      current().outstanding.fetch_add(1, std::memory_order_relaxed);
      return AcquireResult::kFrame;
    }
    const int slot = pool_->acquire();
    if (slot < 0) {
      frame.meta.status = pipeline::BufferStatus::kLost;
      queue(b.index);
      return AcquireResult::kBadFrame;
    }
    // Y10/Y12/Y16: little-endian 16-bit samples; keep the top 8 significant bits.
    const int shift = bits_ - 8;
    std::uint8_t* dst = pool_->data(std::size_t(slot));
    for (int y = 0; y < height_; ++y) {
      const auto* src = reinterpret_cast<const std::uint16_t*>(data + std::size_t(y) * bytes_per_line_);
      for (int x = 0; x < width_; ++x) dst[std::size_t(y) * width_ + x] = std::uint8_t(std::min<unsigned>(src[x] >> shift, 255u));
    }
    queue(b.index);
    frame.view = pool_->view(std::size_t(slot));
    frame.releaser = pool_.get();
    frame.buffer_index = std::uint32_t(slot);
    return AcquireResult::kFrame;
  }

  void queue(std::uint32_t index) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = index;
    io_->ioctl(fd_, VIDIOC_QBUF, &b);
  }

  std::uint32_t find_control(const std::string& name) {
    if (name.empty() || fd_ < 0) return 0;
    v4l2_queryctrl q{};
    q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
    while (io_->ioctl(fd_, VIDIOC_QUERYCTRL, &q) == 0) {
      std::string n(reinterpret_cast<const char*>(q.name));
      std::string norm;  // "Trigger Mode" and "trigger_mode" both match
      for (char c : n) norm += c == ' ' ? '_' : char(std::tolower(static_cast<unsigned char>(c)));
      std::string want;
      for (char c : name) want += c == ' ' ? '_' : char(std::tolower(static_cast<unsigned char>(c)));
      if (!(q.flags & V4L2_CTRL_FLAG_DISABLED) && norm == want) return q.id;
      q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
    }
    return 0;
  }
  std::uint32_t find_control_id(std::uint32_t id) {
    v4l2_queryctrl q{};
    q.id = id;
    return fd_ >= 0 && io_->ioctl(fd_, VIDIOC_QUERYCTRL, &q) == 0 && !(q.flags & V4L2_CTRL_FLAG_DISABLED) ? id : 0;
  }
  int set_control(std::uint32_t id, std::int32_t value) {
    v4l2_control c{};
    c.id = id;
    c.value = value;
    return io_->ioctl(fd_, VIDIOC_S_CTRL, &c);
  }

  std::string open_device() {
    if (fd_ >= 0) return {};
    const int fd = io_->open(options_.device);
    if (fd < 0) return "cannot open " + options_.device + ": " + errno_hint(-fd);
    v4l2_capability cap{};
    if (const int rc = io_->ioctl(fd, VIDIOC_QUERYCAP, &cap); rc < 0) {
      io_->close(fd);
      return options_.device + " is not a V4L2 device: " + errno_hint(-rc);
    }
    const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
      io_->close(fd);
      return options_.device + " cannot stream video capture (is it the sensor's capture node? `v4l2-ctl --list-devices`)";
    }
    fd_ = fd;
    card_ = reinterpret_cast<const char*>(cap.card);
    driver_ = reinterpret_cast<const char*>(cap.driver);
    offered_.clear();
    v4l2_fmtdesc d{};
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    while (io_->ioctl(fd_, VIDIOC_ENUM_FMT, &d) == 0) {
      offered_.push_back(d.pixelformat);
      ++d.index;
    }
    epoll_event ev{};
    ev.events = EPOLLIN | EPOLLERR;
    ev.data.fd = fd_;
    epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd_, &ev);
    return {};
  }

  std::string apply_settings() {
    const MonoFormat* f = format_by_name(settings_.pixel_format);
    if (!f) return "unsupported pixel_format " + settings_.pixel_format;
    v4l2_format fmt{};
    fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (const int rc = io_->ioctl(fd_, VIDIOC_G_FMT, &fmt); rc < 0) return "VIDIOC_G_FMT: " + errno_hint(-rc);
    if (settings_.roi.width > 0) fmt.fmt.pix.width = std::uint32_t(settings_.roi.width);
    if (settings_.roi.height > 0) fmt.fmt.pix.height = std::uint32_t(settings_.roi.height);
    fmt.fmt.pix.pixelformat = f->fourcc;
    fmt.fmt.pix.field = V4L2_FIELD_NONE;
    if (const int rc = io_->ioctl(fd_, VIDIOC_S_FMT, &fmt); rc < 0) return "VIDIOC_S_FMT: " + errno_hint(-rc);
    if (fmt.fmt.pix.pixelformat != f->fourcc)
      return "the driver chose " + fourcc_text(fmt.fmt.pix.pixelformat) + " instead of " + fourcc_text(f->fourcc);
    width_ = int(fmt.fmt.pix.width);
    height_ = int(fmt.fmt.pix.height);
    bits_ = f->bits;
    bytes_per_line_ = int(fmt.fmt.pix.bytesperline ? fmt.fmt.pix.bytesperline : fmt.fmt.pix.width * (bits_ > 8 ? 2u : 1u));
    // Exposure: the absolute control is in 100 us units; manual mode first.
    if (find_control_id(V4L2_CID_EXPOSURE_AUTO)) set_control(V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL);
    if (find_control_id(V4L2_CID_EXPOSURE_ABSOLUTE)) {
      if (const int rc = set_control(V4L2_CID_EXPOSURE_ABSOLUTE, std::int32_t(std::lround(settings_.exposure_us / 100.0))); rc < 0)
        return "exposure: " + errno_hint(-rc);
    }
    const std::uint32_t gain = find_control_id(V4L2_CID_ANALOGUE_GAIN) ? V4L2_CID_ANALOGUE_GAIN : find_control_id(V4L2_CID_GAIN);
    if (gain && settings_.gain_db != 0) set_control(gain, std::int32_t(std::lround(settings_.gain_db)));
    if (!options_.trigger_control.empty()) {
      if (const std::uint32_t id = find_control(options_.trigger_control)) {
        const int value = externally_triggered(settings_.trigger) ? options_.trigger_control_on : options_.trigger_control_off;
        if (const int rc = set_control(id, value); rc < 0) return options_.trigger_control + ": " + errno_hint(-rc);
      }
    }
    if (settings_.trigger == TriggerMode::kFreeRun) {
      v4l2_streamparm p{};
      p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      p.parm.capture.timeperframe = {1000, std::uint32_t(std::lround(settings_.frame_rate_hz * 1000))};
      io_->ioctl(fd_, VIDIOC_S_PARM, &p);  // drivers without frame-rate control refuse: not fatal
    }
    if (bits_ > 8) pool_ = std::make_unique<pipeline::FramePool>(spec_.buffers, width_, height_);
    return {};
  }

  std::string start_streaming() {
    v4l2_requestbuffers req{};
    req.count = std::uint32_t(spec_.buffers);
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    if (const int rc = io_->ioctl(fd_, VIDIOC_REQBUFS, &req); rc < 0) return "VIDIOC_REQBUFS: " + errno_hint(-rc);
    if (req.count < 2) return "the driver granted " + std::to_string(req.count) + " buffer(s); at least 2 are needed";
    Mapping& m = current();
    unmap(m);
    for (std::uint32_t i = 0; i < req.count; ++i) {
      v4l2_buffer b{};
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = V4L2_MEMORY_MMAP;
      b.index = i;
      if (const int rc = io_->ioctl(fd_, VIDIOC_QUERYBUF, &b); rc < 0) return "VIDIOC_QUERYBUF: " + errno_hint(-rc);
      void* p = io_->mmap(b.length, fd_, off_t(b.m.offset));
      if (!p) return "cannot mmap buffer " + std::to_string(i);
      m.buffers.emplace_back(p, b.length);
      queue(i);
    }
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (const int rc = io_->ioctl(fd_, VIDIOC_STREAMON, &type); rc < 0) return "VIDIOC_STREAMON: " + errno_hint(-rc);
    streaming_ = true;
    have_seq_ = false;
    return {};
  }

  void unmap(Mapping& m) {
    for (auto& [p, len] : m.buffers) io_->munmap(p, len);
    m.buffers.clear();
  }

  void free_released_generations() {
    const std::uint32_t cur = generation_.load() % kGenerations;
    for (std::uint32_t g = 0; g < kGenerations; ++g)
      if (g != cur && !maps_[g].buffers.empty() && maps_[g].outstanding.load(std::memory_order_acquire) == 0) unmap(maps_[g]);
  }

  void close_device() {
    if (fd_ < 0) return;
    epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd_, nullptr);
    io_->close(fd_);
    fd_ = -1;
  }

  // The device is gone: keep its buffers mapped until the pipeline has released them
  // (they may still be read), close it, and retry opening on the back-off timer.
  void device_lost(const std::string& why) {
    lost_ = true;
    streaming_ = false;
    generation_.fetch_add(1, std::memory_order_acq_rel);
    close_device();
    backoff_ms_ = options_.reopen_min_ms;
    arm_timer(backoff_ms_);
    pending_kind_ = CameraEventKind::kDisconnected;
    pending_event_ = options_.device + " lost (" + why + "); reopening with back-off";
  }

  AcquireResult try_reopen(CameraEvent& event) {
    std::uint64_t n = 0;
    if (::read(timer_fd_, &n, sizeof n) != sizeof n) return AcquireResult::kNothing;
    std::string err = open_device();
    if (err.empty()) err = apply_settings();
    if (err.empty()) err = start_streaming();
    if (!err.empty()) {
      close_device();
      backoff_ms_ = std::min(backoff_ms_ * 2, options_.reopen_max_ms);
      arm_timer(backoff_ms_);
      return AcquireResult::kNothing;
    }
    lost_ = false;
    reopens_.fetch_add(1);
    const double rate = settings_.trigger == TriggerMode::kFreeRun ? settings_.frame_rate_hz : settings_.trigger_rate_hz;
    pairer_.reset(std::int64_t(1e9 / std::max(rate, 0.1)),
                  std::int64_t((settings_.exposure_us + 0.25e6 / std::max(rate, 0.1)) * 1e3));
    event.kind = CameraEventKind::kReconnected;
    event.message = options_.device + " reopened";
    return AcquireResult::kEvent;
  }

  void arm_timer(double ms) {
    itimerspec t{};
    const auto ns = std::int64_t(ms * 1e6);
    t.it_value.tv_sec = ns / 1'000'000'000;
    t.it_value.tv_nsec = std::max<std::int64_t>(ns % 1'000'000'000, 1);
    timerfd_settime(timer_fd_, 0, &t, nullptr);
  }
  void disarm_timer() {
    itimerspec off{};
    timerfd_settime(timer_fd_, 0, &off, nullptr);
  }

  CameraSpec spec_;
  V4l2Options options_;
  std::shared_ptr<V4l2Io> io_;
  CameraSettings settings_;
  int fd_ = -1, epoll_fd_ = -1, timer_fd_ = -1;
  std::string card_ = "?", driver_ = "?";
  std::vector<std::uint32_t> offered_;
  int width_ = 0, height_ = 0, bits_ = 8, bytes_per_line_ = 0;
  bool streaming_ = false;
  std::atomic<bool> lost_{false};
  std::atomic<std::uint32_t> generation_{0};
  std::array<Mapping, kGenerations> maps_;
  std::unique_ptr<pipeline::FramePool> pool_;
  EdgeFramePairer pairer_;
  bool have_seq_ = false;
  std::uint32_t last_driver_seq_ = 0;
  std::uint64_t seq_base_ = 0, driver_dropped_ = 0;
  double backoff_ms_ = 250;
  std::atomic<std::uint64_t> reopens_{0};
  std::string pending_event_;
  CameraEventKind pending_kind_ = CameraEventKind::kError;
};

}  // namespace

std::unique_ptr<Camera> make_v4l2_camera(const CameraSpec& spec, std::string& error) {
  const auto* opt = std::any_cast<V4l2Options>(&spec.options);
  if (!opt) {
    error = "v4l2 camera: no [camera.v4l2] options";
    return nullptr;
  }
  return std::make_unique<V4l2Camera>(spec, *opt);
}

std::vector<std::string> list_v4l2_devices(V4l2Io& io) {
  glob_t g{};
  if (::glob("/dev/video*", 0, nullptr, &g) != 0) {
    globfree(&g);
    return {"no V4L2 devices (/dev/video* does not exist on this machine)"};
  }
  const std::vector<std::string> paths(g.gl_pathv, g.gl_pathv + g.gl_pathc);
  globfree(&g);
  return list_v4l2_devices(io, paths);
}

std::vector<std::string> list_v4l2_devices(V4l2Io& io, const std::vector<std::string>& paths) {
  std::vector<std::string> out;
  for (const std::string& path : paths) {
    const int fd = io.open(path);
    if (fd < 0) {
      out.push_back(path + ": cannot open: " + errno_hint(-fd));
      continue;
    }
    v4l2_capability cap{};
    std::string line = path;
    if (io.ioctl(fd, VIDIOC_QUERYCAP, &cap) == 0) {
      line += std::string(": ") + reinterpret_cast<const char*>(cap.card) + " (" + reinterpret_cast<const char*>(cap.driver) + ")";
      std::string mono;
      v4l2_fmtdesc d{};
      d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      while (io.ioctl(fd, VIDIOC_ENUM_FMT, &d) == 0) {
        for (const auto& f : kFormats)
          if (f.fourcc == d.pixelformat) mono += std::string(mono.empty() ? "" : ", ") + f.name;
        ++d.index;
      }
      line += mono.empty() ? ", no mono format" : ", " + mono;
    }
    io.close(fd);
    out.push_back(line);
  }
  return out;
}

void register_v4l2_backend(BackendRegistry& registry) {
  registry.add_camera("v4l2", "V4L2 mono sensors (GREY, Y10, Y12, Y16) with mmap streaming",
                      [](const CameraSpec& spec, std::string& error) { return make_v4l2_camera(spec, error); });
}

}  // namespace uvdar::drivers::v4l2
