#include "bench/shipped_config.hpp"

#include <sstream>

#include "daemon/config.hpp"
#include "daemon/pipeline_config.hpp"

namespace uvdar::bench {

namespace {

// What the daemon gives each camera's pipeline (daemon/pipeline_config.hpp); the camera
// size and lossless mode are the bench's (set where it runs the pipeline), and its
// pipelines run at normal priority (no realtime_priority).
pipeline::CameraPipelineConfig pipeline_config(const daemon::DaemonConfig& cfg, const daemon::CameraConfig& cc) {
  return daemon::pipeline_config_for(cfg, cc);
}

ShippedConfig from_result(const daemon::ConfigResult& r) {
  ShippedConfig out;
  out.source = r.config.source;
  out.errors = r.errors;
  if (!r.ok()) return out;
  out.codes = r.config.codes;
  out.pipeline = pipeline_config(r.config, r.config.cameras.front());
  out.positions = r.config.pose.positions;
  out.mount = {r.config.cameras.front().body_from_camera, r.config.cameras.front().camera_in_body};
  return out;
}

void check_against_loader_defaults(ShippedConfig& shipped) {
  if (!shipped.ok()) return;
  const daemon::ConfigResult d = daemon::load_config("");
  if (!d.ok()) {
    for (const auto& e : d.errors) shipped.errors.push_back("the loader's embedded default: " + e);
    return;
  }
  const std::vector<std::string> want = describe_settings(pipeline_config(d.config, d.config.cameras.front()));
  const std::vector<std::string> have = describe_settings(shipped.pipeline);
  for (std::size_t i = 0; i < want.size() && i < have.size(); ++i)
    if (want[i] != have[i])
      shipped.errors.push_back(shipped.source + ": " + have[i] + ", but the loader's default is " + want[i] +
                               ": the shipped file documents the defaults; change both together");
  bool same_codes = d.config.codes.size() == shipped.codes.size() && d.config.codes.length() == shipped.codes.length();
  for (int i = 0; same_codes && i < shipped.codes.size(); ++i) same_codes = d.config.codes.code(i) == shipped.codes.code(i);
  if (!same_codes)
    shipped.errors.push_back(shipped.source + ": its code book is not the loader's default one (" +
                             d.config.codes_source + ")");
}

template <typename T>
void add(std::vector<std::string>& out, const char* key, const T& v) {
  std::ostringstream s;
  s << key << " = " << v;
  out.push_back(s.str());
}

}  // namespace

ShippedConfig parse_shipped_config(const std::string& text, const std::string& source, bool require_loader_defaults) {
  ShippedConfig s = from_result(daemon::parse_config(text, source));
  if (require_loader_defaults) check_against_loader_defaults(s);
  return s;
}

ShippedConfig load_shipped_config(const std::string& path, bool require_loader_defaults) {
  ShippedConfig s = from_result(daemon::load_config(path));
  if (require_loader_defaults) check_against_loader_defaults(s);
  return s;
}

std::vector<std::string> describe_settings(const pipeline::CameraPipelineConfig& c) {
  std::vector<std::string> o;
  add(o, "detector.mode", pipeline::to_string(c.detector_mode));
  const pipeline::StaticDetectorParams& d = c.detector;
  add(o, "detector.threshold", d.threshold);
  add(o, "detector.threshold_diff", d.threshold_diff);
  add(o, "detector.threshold_sun", d.threshold_sun);
  add(o, "detector.sun_veto_radius", d.sun_veto_radius);
  add(o, "detector.max_points", d.max_points);
  const pipeline::AdaptiveParams& a = c.adaptive;
  add(o, "detector.roi_half", a.roi_half);
  add(o, "detector.max_rois", a.max_rois);
  add(o, "detector.max_roi_side", a.max_roi_side);
  add(o, "detector.unsharp_sigma", a.unsharp_sigma);
  add(o, "detector.unsharp_alpha", a.unsharp_alpha);
  add(o, "detector.unsharp_beta", a.unsharp_beta);
  add(o, "detector.max_contours", a.max_contours);
  add(o, "detector.max_area", a.max_area);
  add(o, "detector.max_roi_points", a.max_points);
  add(o, "detector.static_merge_px", a.static_merge_px);
  add(o, "detector.noise_k", a.noise_k);
  add(o, "detector.min_contrast", a.min_contrast);
  add(o, "detector.min_peak_pixels", a.min_peak_pixels);
  add(o, "detector.probe_sigma_px", a.probe_sigma_px);
  add(o, "detector.probe_link_px", a.probe_link_px);
  add(o, "detector.candidate_k", a.candidate_k);
  add(o, "detector.point_snr", a.point_snr);
  add(o, "detector.discovery_snr", a.discovery_snr);
  add(o, "mask", c.mask.empty() ? "none" : std::to_string(c.mask.size()) + " px");
  const pipeline::TrackerParams& t = c.tracker;
  add(o, "tracker.gate_px", t.gate_px);
  add(o, "tracker.gate_growth_px", t.gate_growth_px);
  add(o, "tracker.max_missed", t.max_missed);
  add(o, "tracker.position_gain", t.position_gain);
  add(o, "tracker.velocity_gain", t.velocity_gain);
  add(o, "tracker.hold_frames", t.hold_frames);
  add(o, "tracker.id_false_alarm", t.id_false_alarm);
  add(o, "tracker.confirm_frames_noisy", t.confirm_frames_noisy);
  add(o, "tracker.noisy_frames", t.noisy_frames);
  add(o, "tracker.noisy_memory_frames", t.noisy_memory_frames);
  add(o, "tracker.hold_mismatches", t.hold_mismatches);
  add(o, "tracker.merge_px", t.merge_px);
  add(o, "tracker.min_level_ratio", t.min_level_ratio);
  add(o, "tracker.soft_snr", t.soft_snr);
  add(o, "tracker.unsure_low", t.unsure_low);
  add(o, "tracker.unsure_high", t.unsure_high);
  add(o, "tracker.echo_px", t.echo_px);
  add(o, "tracker.min_contrast_snr", t.min_contrast_snr);
  const pipeline::DecoderParams& k = c.decoder;
  add(o, "decoder.max_mismatches", k.max_mismatches);
  add(o, "decoder.min_margin", k.min_margin);
  add(o, "decoder.min_known", k.min_known);
  add(o, "decoder.max_window", k.max_window);
  add(o, "codes.ids_per_target", c.ids_per_target);
  return o;
}

}  // namespace uvdar::bench
