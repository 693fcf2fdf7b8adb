#include "drivers/recorder.hpp"

#include "pipeline/thread_setup.hpp"

namespace uvdar::drivers {

std::string Recorder::start(const std::string& dir) {
  if (std::string err = writer_.open(dir); !err.empty()) return err;
  running_ = true;
  thread_ = std::thread([this] { loop(); });
  return {};
}

void Recorder::stop() {
  if (!running_.exchange(false)) return;
  bell_.ring();
  if (thread_.joinable()) thread_.join();
  writer_.close();
}

std::string Recorder::last_error() const { return running_ ? std::string{} : last_error_; }

bool Recorder::try_take(const pipeline::FrameHandle& frame) {
  if (!running_.load(std::memory_order_relaxed)) return false;
  if (!queue_.try_push(frame)) return false;
  bell_.ring();
  return true;
}

void Recorder::loop() {
  pipeline::name_this_thread("uvdar-record");
  while (true) {
    pipeline::FrameHandle* h = queue_.front();
    if (!h) {
      if (!running_.load()) break;
      pipeline::wait_for(bell_, [&] { return !queue_.empty() || !running_.load(); }, 100, 100'000'000);
      continue;
    }
    const pipeline::FrameHandle f = *h;
    queue_.pop();
    const std::string err = writer_.write(f.view, f.meta.trigger_seq, f.meta.t_trigger_real_ns, f.meta.exposure_us);
    f.release();
    if (err.empty()) written_.fetch_add(1, std::memory_order_relaxed);
    else {
      errors_.fetch_add(1, std::memory_order_relaxed);
      last_error_ = err;
    }
  }
  // Frames still queued at shutdown are handed back unwritten.
  while (pipeline::FrameHandle* h = queue_.front()) {
    h->release();
    queue_.pop();
  }
}

}  // namespace uvdar::drivers
