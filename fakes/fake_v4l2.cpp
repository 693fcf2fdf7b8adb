#include "fakes/fake_v4l2.hpp"

#include <linux/videodev2.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace uvdar::fakes {

namespace {
constexpr std::uint32_t kTriggerControlId = V4L2_CID_CAMERA_CLASS_BASE + 0x1000;  // a driver-private id
}

FakeV4l2Device::FakeV4l2Device(FakeV4l2Config config) : config_(std::move(config)) {
  if (config_.formats.empty()) config_.formats = {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_Y10};
  pixel_format_ = config_.formats.front();
  controls_.push_back({V4L2_CID_EXPOSURE_AUTO, "Auto Exposure", 0, 3, V4L2_EXPOSURE_AUTO});
  controls_.push_back({V4L2_CID_EXPOSURE_ABSOLUTE, "Exposure Time, Absolute", 1, 10000, 100});
  controls_.push_back({V4L2_CID_ANALOGUE_GAIN, "Analogue Gain", 0, 48, 0});
  if (config_.has_trigger_control) controls_.push_back({kTriggerControlId, "Trigger Mode", 0, 1, 0});
}

FakeV4l2Device::~FakeV4l2Device() {
  if (fd_ >= 0) ::close(fd_);
}

int FakeV4l2Device::open(const std::string& path) {
  std::lock_guard lock(mutex_);
  if (path != config_.path || !plugged_) return -ENOENT;
  if (fd_ >= 0) return -EBUSY;
  fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC | EFD_SEMAPHORE);
  ++opens_;
  return fd_;
}

void FakeV4l2Device::close(int fd) {
  std::lock_guard lock(mutex_);
  if (fd != fd_) return;
  ::close(fd_);
  fd_ = -1;
  streaming_ = false;
  // A real driver keeps mappings valid until munmap: so do we (until destruction).
  for (auto& b : buffers_) graveyard_.push_back(std::move(b.data));
  buffers_.clear();
  queued_.clear();
  done_.clear();
}

void* FakeV4l2Device::mmap(std::size_t length, int fd, off_t offset) {
  std::lock_guard lock(mutex_);
  const std::size_t i = std::size_t(offset) / 4096;
  if (fd != fd_ || i >= buffers_.size() || length > buffers_[i].data.size()) return nullptr;
  return buffers_[i].data.data();
}

int FakeV4l2Device::ioctl(int fd, unsigned long request, void* arg) {
  std::lock_guard lock(mutex_);
  if (fd != fd_) return -EBADF;
  if (!plugged_) return -ENODEV;
  return do_ioctl(request, arg);
}

int FakeV4l2Device::do_ioctl(unsigned long request, void* arg) {
  const std::uint32_t bpp = pixel_format_ == V4L2_PIX_FMT_GREY ? 1 : 2;
  switch (request) {
    case VIDIOC_QUERYCAP: {
      auto* c = static_cast<v4l2_capability*>(arg);
      *c = {};
      std::strncpy(reinterpret_cast<char*>(c->driver), "fake-mono", sizeof c->driver - 1);
      std::strncpy(reinterpret_cast<char*>(c->card), "Fake global-shutter UV sensor", sizeof c->card - 1);
      c->capabilities = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING | V4L2_CAP_DEVICE_CAPS;
      c->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
      return 0;
    }
    case VIDIOC_ENUM_FMT: {
      auto* d = static_cast<v4l2_fmtdesc*>(arg);
      if (d->index >= config_.formats.size()) return -EINVAL;
      d->pixelformat = config_.formats[d->index];
      return 0;
    }
    case VIDIOC_G_FMT:
    case VIDIOC_S_FMT: {
      auto* f = static_cast<v4l2_format*>(arg);
      if (request == VIDIOC_S_FMT) {
        if (streaming_ || !buffers_.empty()) return -EBUSY;
        // Like most drivers: an unsupported format is replaced, not refused.
        if (std::find(config_.formats.begin(), config_.formats.end(), f->fmt.pix.pixelformat) != config_.formats.end())
          pixel_format_ = f->fmt.pix.pixelformat;
      }
      const std::uint32_t b = pixel_format_ == V4L2_PIX_FMT_GREY ? 1 : 2;
      f->fmt.pix.width = std::uint32_t(config_.width);  // a fixed-size sensor mode
      f->fmt.pix.height = std::uint32_t(config_.height);
      f->fmt.pix.pixelformat = pixel_format_;
      bytes_per_line_ = std::uint32_t(config_.width) * b;
      f->fmt.pix.bytesperline = bytes_per_line_;
      f->fmt.pix.sizeimage = bytes_per_line_ * std::uint32_t(config_.height);
      return 0;
    }
    case VIDIOC_REQBUFS: {
      auto* r = static_cast<v4l2_requestbuffers*>(arg);
      if (streaming_) return -EBUSY;
      r->count = std::min<std::uint32_t>(r->count, 16);
      for (auto& b : buffers_) graveyard_.push_back(std::move(b.data));
      buffers_.assign(r->count, {});
      const std::size_t size = std::size_t(config_.width) * config_.height * bpp;
      for (auto& b : buffers_) b.data.assign(size, 0);
      bytes_per_line_ = std::uint32_t(config_.width) * bpp;
      queued_.clear();
      done_.clear();
      return 0;
    }
    case VIDIOC_QUERYBUF: {
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (b->index >= buffers_.size()) return -EINVAL;
      b->length = std::uint32_t(buffers_[b->index].data.size());
      b->m.offset = b->index * 4096;
      return 0;
    }
    case VIDIOC_QBUF: {
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (b->index >= buffers_.size()) return -EINVAL;
      if (std::find(queued_.begin(), queued_.end(), b->index) != queued_.end()) return -EINVAL;
      queued_.push_back(b->index);
      return 0;
    }
    case VIDIOC_DQBUF: {
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (done_.empty()) return -EAGAIN;
      std::uint64_t n = 0;
      (void)!::read(fd_, &n, sizeof n);
      const std::uint32_t i = done_.front();
      done_.pop_front();
      const Buffer& buf = buffers_[i];
      b->index = i;
      b->bytesused = buf.bytes_used;
      b->flags = buf.flags | (config_.monotonic_timestamps ? V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC : V4L2_BUF_FLAG_TIMESTAMP_UNKNOWN);
      b->sequence = buf.sequence;
      b->timestamp.tv_sec = buf.t_ns / 1'000'000'000;
      b->timestamp.tv_usec = (buf.t_ns % 1'000'000'000) / 1000;
      return 0;
    }
    case VIDIOC_STREAMON: streaming_ = true; sequence_ = 0; return 0;
    case VIDIOC_STREAMOFF: streaming_ = false; queued_.clear(); done_.clear(); return 0;
    case VIDIOC_QUERYCTRL: {
      auto* q = static_cast<v4l2_queryctrl*>(arg);
      const Control* found = nullptr;
      if (q->id & V4L2_CTRL_FLAG_NEXT_CTRL) {
        const std::uint32_t after = q->id & ~V4L2_CTRL_FLAG_NEXT_CTRL;
        for (const auto& c : controls_)
          if (c.id > after && (!found || c.id < found->id)) found = &c;
      } else {
        for (const auto& c : controls_)
          if (c.id == q->id) found = &c;
      }
      if (!found) return -EINVAL;
      *q = {};
      q->id = found->id;
      std::strncpy(reinterpret_cast<char*>(q->name), found->name.c_str(), sizeof q->name - 1);
      q->minimum = found->min;
      q->maximum = found->max;
      return 0;
    }
    case VIDIOC_S_CTRL:
    case VIDIOC_G_CTRL: {
      auto* c = static_cast<v4l2_control*>(arg);
      for (auto& ctl : controls_)
        if (ctl.id == c->id) {
          if (request == VIDIOC_G_CTRL) c->value = ctl.value;
          else if (c->value < ctl.min || c->value > ctl.max) return -ERANGE;
          else ctl.value = c->value;
          return 0;
        }
      return -EINVAL;
    }
    case VIDIOC_S_PARM: return 0;
    default: return -ENOTTY;
  }
}

bool FakeV4l2Device::produce(const Fill& fill, std::int64_t t_mono_ns, bool error_flag, std::uint32_t bytes_used) {
  std::lock_guard lock(mutex_);
  if (!streaming_ || !plugged_) return false;
  const std::uint32_t seq = sequence_++;
  if (queued_.empty()) return false;
  const std::uint32_t i = queued_.front();
  queued_.pop_front();
  Buffer& b = buffers_[i];
  fill(b.data.data(), std::size_t(bytes_per_line_) * config_.height, bytes_per_line_);
  b.bytes_used = bytes_used ? bytes_used : bytes_per_line_ * std::uint32_t(config_.height);
  b.flags = error_flag ? V4L2_BUF_FLAG_ERROR : 0;
  b.sequence = seq;
  b.t_ns = t_mono_ns;
  done_.push_back(i);
  const std::uint64_t one = 1;
  return ::write(fd_, &one, sizeof one) == sizeof one;
}

void FakeV4l2Device::unplug() {
  std::lock_guard lock(mutex_);
  plugged_ = false;
  if (fd_ >= 0) {
    const std::uint64_t one = 1;  // wake the poller, as POLLERR would
    (void)!::write(fd_, &one, sizeof one);
  }
}
void FakeV4l2Device::replug() {
  std::lock_guard lock(mutex_);
  plugged_ = true;
}

std::int32_t FakeV4l2Device::control(const std::string& name) const {
  std::lock_guard lock(mutex_);
  for (const auto& c : controls_)
    if (c.name == name) return c.value;
  return -1;
}
std::uint32_t FakeV4l2Device::pixel_format() const { std::lock_guard lock(mutex_); return pixel_format_; }
bool FakeV4l2Device::streaming() const { std::lock_guard lock(mutex_); return streaming_; }
std::size_t FakeV4l2Device::queued() const { std::lock_guard lock(mutex_); return queued_.size(); }
int FakeV4l2Device::opens() const { std::lock_guard lock(mutex_); return opens_; }

}  // namespace uvdar::fakes
