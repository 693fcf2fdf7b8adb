#include "pipeline/camera_pipeline.hpp"

#include <sched.h>

#include <chrono>
#include <cstring>

#include "pipeline/thread_setup.hpp"

namespace uvdar::pipeline {

namespace {
constexpr long kSleepTimeoutNs = 100'000'000;  // consumers re-check `running_` this often

std::string set_priority(std::thread& t, int priority, const char* what) {
  if (priority <= 0) return {};
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(t.native_handle(), SCHED_FIFO, &sp);
  if (rc == 0) return {};
  return std::string(what) + ": SCHED_FIFO " + std::to_string(priority) + " refused: " + std::strerror(rc) +
         (rc == EPERM ? " (grant CAP_SYS_NICE or LimitRTPRIO)" : "") + "; ";
}
// Local mode measures every track's light (probes): its tracker decides bits from them.
TrackerParams tracker_params(const CameraPipelineConfig& c) {
  TrackerParams t = c.tracker;
  t.soft_bits = c.detector_mode == DetectorMode::kLocal;
  return t;
}
ComParams com_params(const CameraPipelineConfig& c) {
  ComParams p = c.com;
  p.ids_per_target = c.ids_per_target;
  return p;
}
}  // namespace

CameraPipeline::CameraPipeline(CameraPipelineConfig config, const CodeBook& codes,
                               std::shared_ptr<const CameraModel> model)
    : config_(std::move(config)),
      model_(std::move(model)),
      detector_(config_.detector, config_.width, config_.height, config_.mask),
      adaptive_(config_.detector_mode, config_.adaptive, config_.width, config_.height),
      discovery_(config_.detector_mode == DetectorMode::kLocal ? config_.adaptive.discovery_snr : 0.0,
                 config_.width, config_.height, config_.mask),
      tracker_(codes, tracker_params(config_), config_.decoder),
      messages_(codes.length(), com_params(config_)),
      frames_(config_.frame_ring),
      detections_(config_.detection_ring),
      results_(config_.result_ring) {}

CameraPipeline::~CameraPipeline() { stop(); }

std::string CameraPipeline::start() {
  if (running_.exchange(true)) return {};
  detector_thread_ = std::thread([this] { detector_loop(); });
  tracker_thread_ = std::thread([this] { tracker_loop(); });
  std::string warnings = set_priority(detector_thread_, config_.realtime_priority, "detector");
  warnings += set_priority(tracker_thread_, config_.realtime_priority, "tracker");
  return warnings;
}

void CameraPipeline::stop() {
  if (!running_.exchange(false)) return;
  frames_bell_.ring();
  detections_bell_.ring();
  feedback_.wake();
  if (detector_thread_.joinable()) detector_thread_.join();
  if (tracker_thread_.joinable()) tracker_thread_.join();
  // Hand back every frame still queued so the camera's buffers are all free again.
  while (FrameHandle* h = frames_.front()) {
    h->release();
    frames_.pop();
  }
}

bool CameraPipeline::submit(const FrameHandle& frame) {
  FrameHandle* slot = frames_.try_reserve();
  if (!slot) {
    if (frame.meta.end_of_stream || config_.lossless) return false;  // caller retries
    counters_.drops_capture.fetch_add(1, std::memory_order_relaxed);
    frame.release();
    return false;
  }
  *slot = frame;
  frames_.commit();
  if (!frame.meta.end_of_stream) counters_.frames_in.fetch_add(1, std::memory_order_relaxed);
  frames_bell_.ring();
  if (!config_.lossless) feedback_.wake();  // a detector waiting for the tracker re-checks the ring
  return true;
}

template <typename T>
T* CameraPipeline::reserve_waiting(SpscRing<T>& ring) {
  T* slot = ring.try_reserve();
  while (!slot && running_.load(std::memory_order_relaxed)) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));
    slot = ring.try_reserve();
  }
  return slot;
}

void CameraPipeline::detector_loop() {
  name_this_thread(("uvdar-det" + std::to_string(config_.camera_id)).c_str());
  while (running_.load(std::memory_order_acquire)) {
    counters_.detector_loops.fetch_add(1, std::memory_order_relaxed);
    FrameHandle* h = frames_.front();
    if (!h) {
      wait_for(frames_bell_, [&] { return !frames_.empty() || !running_.load(std::memory_order_relaxed); },
               config_.spin_iterations, kSleepTimeoutNs);
      continue;
    }
    const FrameHandle frame = *h;
    frames_.pop();
    // The end must arrive after every frame: wait for room rather than drop it.
    const bool wait = frame.meta.end_of_stream || config_.lossless;
    DetectedFrame* out = wait ? reserve_waiting(detections_) : detections_.try_reserve();
    if (frame.meta.end_of_stream) {
      if (!out) return;
      out->meta = frame.meta;
      out->count = 0;
      detections_.commit();
      detections_bell_.ring();
      continue;
    }
    if (!out) {
      if (!running_.load(std::memory_order_relaxed)) {
        frame.release();
        return;
      }
      counters_.drops_detect.fetch_add(1, std::memory_order_relaxed);
      frame.release();
      continue;
    }
    out->meta = frame.meta;
    detector_.detect(frame.view, *out);
    out->probe_count = 0;
    bool rois_this_frame = false;
    if (config_.detector_mode != DetectorMode::kStatic) {
      // This frame meets the predictions from every frame before it, however the threads
      // are scheduled: the detector waits until the tracker has tracked the frame before.
      // Live, only while that costs no frame: once the camera has filled the frame ring, the
      // next frame would be dropped, so this one goes on with whatever the tracker has got
      // to, moved to here. (Without the wait, a tracker late with the first frame, beside
      // stress-ng, left frames 1 and 2 with no predictions at all, so no probes: the fake
      // scene's first ID then came in frame 18 instead of 12, and only in such runs.)
      const auto keep_waiting = [&] {
        return running_.load(std::memory_order_relaxed) && (config_.lossless || frames_.size() < frames_.capacity());
      };
      if (forwarded_any_ &&
          !feedback_.wait_tracked(
              last_forwarded_seq_, keep_waiting,
              [&] { counters_.detector_loops.fetch_add(1, std::memory_order_relaxed); }, config_.spin_iterations,
              kSleepTimeoutNs) &&
          !running_.load(std::memory_order_relaxed)) {
        frame.release();
        return;  // stopping
      }
      const Predictions* p = feedback_.for_frame(frame.meta.trigger_seq);
      if (p) {
        adaptive_.process(frame.view, *p, *out);
        adaptive_.probe(frame.view, *p, *out);
        rois_this_frame = true;
      }
      discovery_.process(frame.view, p, *out);  // after the ROIs: only what they missed
    }
    if (out->truncated) counters_.points_truncated.fetch_add(out->truncated, std::memory_order_relaxed);
    if (!(tap_ && tap_->try_take_detected(frame, {out, rois_this_frame ? adaptive_.last_rois()
                                                                       : std::span<const AdaptiveDetector::Roi>{}}))) {
      if (tap_) counters_.tap_drops.fetch_add(1, std::memory_order_relaxed);
      frame.release();
    }
    forwarded_any_ = true;
    last_forwarded_seq_ = frame.meta.trigger_seq;
    detections_.commit();
    detections_bell_.ring();
  }
}

void CameraPipeline::tracker_loop() {
  name_this_thread(("uvdar-trk" + std::to_string(config_.camera_id)).c_str());
  while (running_.load(std::memory_order_acquire)) {
    counters_.tracker_loops.fetch_add(1, std::memory_order_relaxed);
    DetectedFrame* d = detections_.front();
    if (!d) {
      wait_for(detections_bell_,
               [&] { return !detections_.empty() || !running_.load(std::memory_order_relaxed); },
               config_.spin_iterations, kSleepTimeoutNs);
      continue;
    }
    const bool wait = d->meta.end_of_stream || config_.lossless;
    FrameResult* r = wait ? reserve_waiting(results_) : results_.try_reserve();
    if (d->meta.end_of_stream) {
      if (!r) return;
      r->meta = d->meta;
      r->count = 0;
      r->messages.count = 0;
      r->gap_before = false;
      detections_.pop();
      results_.commit();
      if (notify_) notify_(notify_ctx_);
      continue;
    }
    const std::uint64_t seq = d->meta.trigger_seq;
    const bool gap = tracked_any_ && seq != last_tracked_seq_ + 1;
    if (tracked_any_ && seq <= last_tracked_seq_) {
      detections_.pop();  // out of order or repeated sequence: never rewind the histories
      continue;
    }
    if (gap) counters_.gaps.fetch_add(1, std::memory_order_relaxed);
    tracked_any_ = true;
    last_tracked_seq_ = seq;
    tracker_.update(seq, {d->points.data(), d->count}, {d->probes.data(), d->probe_count});
    messages_.update(seq, tracker_, r ? r->messages : messages_dropped_);
    tracker_.predict(seq + 1, feedback_.write_slot());
    feedback_.publish();
    counters_.frames_tracked.fetch_add(1, std::memory_order_relaxed);
    counters_.active_tracks.store(std::uint32_t(tracker_.tracks().size()), std::memory_order_relaxed);
    if (!r) {
      counters_.drops_report.fetch_add(1, std::memory_order_relaxed);
    } else {
      r->gap_before = gap;
      fill_result(*d, *r);
      results_.commit();
      if (notify_) notify_(notify_ctx_);
    }
    detections_.pop();
  }
}

void CameraPipeline::fill_result(const DetectedFrame& d, FrameResult& r) {
  r.meta = d.meta;
  r.points = d.count;
  r.count = 0;
  const Eigen::Matrix3d& R = config_.body_from_camera;
  for (const Track& t : tracker_.tracks()) {
    TrackReport& o = r.tracks[r.count++];
    o.track_id = t.id;
    o.signal = std::int16_t(t.reported_signal());
    o.target = o.signal >= 0 ? std::int16_t(o.signal / config_.ids_per_target) : std::int16_t(-1);
    o.confidence = t.confidence;
    o.predicted = !t.detected;
    o.x = t.detected ? t.mx : t.predict_x(d.meta.trigger_seq);
    o.y = t.detected ? t.my : t.predict_y(d.meta.trigger_seq);
    const Eigen::Vector3d cam = model_->pixel_to_ray(o.x, o.y);
    const Eigen::Vector3d body = R * cam;
    for (int i = 0; i < 3; ++i) {
      o.bearing_camera[i] = float(cam[i]);
      o.bearing_body[i] = float(body[i]);
    }
    o.peak = t.peak;
    o.age_frames = std::uint32_t(d.meta.trigger_seq - t.born_seq);
    o.probe_amplitude = t.probe_amplitude;
    o.probe_noise = t.probe_noise;
  }
}

}  // namespace uvdar::pipeline
