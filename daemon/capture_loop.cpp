#include "daemon/capture_loop.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <chrono>
#include <utility>

#include "drivers/time_util.hpp"
#include "pipeline/thread_setup.hpp"

namespace uvdar::daemon {

CaptureLoop::CaptureLoop(drivers::Camera& camera, drivers::TriggerClock* clock, pipeline::CameraPipeline& pipeline,
                         int realtime_priority, drivers::gpio::TriggerOutput* output)
    : camera_(camera), clock_(clock), pipeline_(pipeline), output_(output), realtime_priority_(realtime_priority) {
  stop_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  gate_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
}

CaptureLoop::~CaptureLoop() {
  stop();
  ::close(stop_fd_);
  ::close(gate_fd_);
}

void CaptureLoop::start(bool gated) {
  running_ = true;
  thread_ = std::thread([this, gated] { run(gated); });
}

void CaptureLoop::open_gate() {
  const std::uint64_t one = 1;
  (void)!::write(gate_fd_, &one, sizeof one);
}

void CaptureLoop::stop() {
  if (!running_.exchange(false)) return;
  const std::uint64_t one = 1;
  (void)!::write(stop_fd_, &one, sizeof one);
  if (thread_.joinable()) thread_.join();
}

std::string CaptureLoop::take_event_message() {
  std::lock_guard lock(event_mutex_);
  return std::exchange(event_message_, {});
}

void CaptureLoop::note_event(const std::string& msg) {
  std::lock_guard lock(event_mutex_);
  event_message_ = msg;
}

bool CaptureLoop::submit(const pipeline::FrameHandle& h) {
  // Accepted, dropped-and-counted, or (end-of-stream / lossless replay) refused: retry.
  while (running_.load(std::memory_order_relaxed)) {
    if (pipeline_.submit(h)) return true;
    if (!h.meta.end_of_stream && !pipeline_.lossless()) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  if (!h.meta.end_of_stream) h.release();
  return false;
}

void CaptureLoop::drain_camera() {
  pipeline::FrameHandle frame;
  drivers::CameraEvent event;
  while (!ended_) {
    const drivers::AcquireResult r = camera_.acquire(frame, event);
    if (r == drivers::AcquireResult::kNothing) return;
    if (r == drivers::AcquireResult::kFrame) {
      frame.meta.t_delivered_mono_ns = drivers::mono_ns();
      counters_.frames.fetch_add(1, std::memory_order_relaxed);
      counters_.last_seq.store(frame.meta.trigger_seq, std::memory_order_relaxed);
      submit(frame);
    } else if (r == drivers::AcquireResult::kBadFrame) {
      counters_.bad_frames.fetch_add(1, std::memory_order_relaxed);  // a gap downstream
    } else if (event.kind == drivers::CameraEventKind::kEndOfStream) {
      pipeline::FrameHandle eos;
      eos.meta.camera_id = pipeline_.camera_id();
      eos.meta.trigger_seq = counters_.last_seq.load();
      eos.meta.end_of_stream = true;
      submit(eos);
      counters_.state = protocol::CameraState::kEnded;
      ended_ = true;
      note_event(event.message);
    } else {
      counters_.state = event.kind == drivers::CameraEventKind::kReconnected ? protocol::CameraState::kStreaming
                                                                              : protocol::CameraState::kError;
      note_event(event.message);
    }
  }
}

void CaptureLoop::read_edges() {
  drivers::ClockEdge edge;
  // running_ too: a camera slower than the clock (the fake rendering under TSan, a period or
  // more per frame) leaves an edge pending after every one, and this loop would never return
  // to the stop fd (a SIGTERM'd daemon under TSan hung in it).
  while (running_.load(std::memory_order_relaxed) && clock_->read(edge)) {
    counters_.triggers.fetch_add(1, std::memory_order_relaxed);
    if (have_edge_ && edge.seq > last_edge_seq_ + 1)
      counters_.missed_triggers.fetch_add(edge.seq - last_edge_seq_ - 1, std::memory_order_relaxed);
    have_edge_ = true;
    last_edge_seq_ = edge.seq;
    if (output_) {
      // The pulse's own timer, between edges: a camera slower than the clock keeps this loop
      // from returning to poll, and the pulse would rise and fall only after the whole
      // backlog (a non-blocking read: nothing happens unless it expired).
      output_->on_timer();
      output_->on_edge(edge);
    }
    camera_.trigger(edge);
    // Hand each frame on before the next edge: a camera that makes its frame inside
    // trigger() (the fake renders it, several ms on a loaded machine) would otherwise render
    // every edge that came in meanwhile first, and a late start turned into a spiral of 74
    // frames rendered in 1.1 s into 16 ready slots and 8 buffers, 58 of them lost, before
    // the pipeline saw one. For the others this costs one empty acquire.
    drain_camera();
  }
}

void CaptureLoop::run(bool gated) {
  pipeline::name_this_thread(("uvdar-cap" + std::to_string(pipeline_.camera_id())).c_str());
  if (const std::string err = pipeline::make_this_thread_realtime(realtime_priority_, -1); !err.empty())
    note_event("capture thread: " + err);
  if (gated) {
    pollfd fds[2] = {{stop_fd_, POLLIN, 0}, {gate_fd_, POLLIN, 0}};
    counters_.polling = true;
    while (running_ && !(fds[1].revents & POLLIN)) {
      counters_.loops.fetch_add(1, std::memory_order_relaxed);
      if (::poll(fds, 2, 200) > 0 && (fds[0].revents & POLLIN)) {
        counters_.polling = false;
        return;
      }
    }
    counters_.polling = false;
  }
  counters_.state = protocol::CameraState::kStarting;
  if (std::string err = camera_.start(); !err.empty()) {
    counters_.state = protocol::CameraState::kError;
    note_event("camera start failed: " + err);
    return;
  }
  const bool use_clock = clock_ && camera_.wants_clock();
  if (use_clock) {
    if (std::string err = clock_->start(); !err.empty()) {
      counters_.state = protocol::CameraState::kError;
      note_event("trigger clock start failed: " + err);
      camera_.stop();
      return;
    }
  }
  if (output_ && use_clock) {
    if (std::string err = output_->start(); !err.empty()) {
      counters_.state = protocol::CameraState::kError;
      note_event("trigger output start failed: " + err);
      clock_->stop();
      camera_.stop();
      return;
    }
  }
  counters_.state = protocol::CameraState::kStreaming;
  pollfd fds[4] = {{stop_fd_, POLLIN, 0},
                   {camera_.event_fd(), POLLIN, 0},
                   {use_clock ? clock_->fd() : -1, POLLIN, 0},
                   {output_ && use_clock ? output_->fd() : -1, POLLIN, 0}};
  counters_.polling = true;
  while (running_.load(std::memory_order_relaxed) && !ended_) {
    counters_.loops.fetch_add(1, std::memory_order_relaxed);
    if (::poll(fds, 4, 500) <= 0) continue;
    if (fds[0].revents & POLLIN) break;
    if (fds[3].revents & POLLIN) output_->on_timer();
    // The clock before the camera, whatever poll() saw: an edge that came in after poll()
    // returned for its frame is read now, and the driver pairs the frame with it (taken
    // first, the frame found no edge: a gap, counted as a frame without edge). With nothing
    // in, this is one read that returns EAGAIN.
    if (use_clock) read_edges();
    drain_camera();
  }
  counters_.polling = false;
  if (output_ && use_clock) output_->stop();
  if (use_clock) clock_->stop();
  camera_.stop();
  if (!ended_) counters_.state = protocol::CameraState::kStopped;
}

}  // namespace uvdar::daemon
