#include "tools/frame_report_json.hpp"

#include <cmath>
#include <cstdio>

namespace uvdar::tools {

void append_json_number(std::string& out, double value, int decimals) {
  if (!std::isfinite(value)) {
    out += "null";
    return;
  }
  char buf[64];
  const int n = std::snprintf(buf, sizeof buf, "%.*f", decimals, value);
  // A float's magnitude is below 3.5e38: 39 digits and the decimals fit; never truncated.
  out.append(buf, std::size_t(n) < sizeof buf ? std::size_t(n) : sizeof buf - 1);
}

namespace {

void append_int(std::string& out, long long v) { out += std::to_string(v); }
void append_id(std::string& out, int id) {
  if (id < 0) out += "null";
  else append_int(out, id);
}
void append_vec(std::string& out, const std::array<float, 3>& v) {
  out += '[';
  for (std::size_t i = 0; i < 3; ++i) {
    if (i) out += ',';
    append_json_number(out, double(v[i]), 6);
  }
  out += ']';
}

}  // namespace

std::string frame_report_json(const protocol::FrameReport& r) {
  const auto& h = r.header;
  std::string out;
  out.reserve(128 + r.targets.size() * 200);
  out += "{\"camera\":";
  append_int(out, h.camera_id);
  out += ",\"seq\":";
  out += std::to_string(h.trigger_seq);
  out += ",\"t_trigger_ns\":";
  append_int(out, h.t_trigger_real_ns);
  out += ",\"t_trigger_mono_ns\":";
  append_int(out, h.t_trigger_mono_ns);
  out += ",\"gap\":";
  out += (h.flags & protocol::kFrameGapBefore) ? "true" : "false";
  out += ",\"targets\":[";
  for (std::size_t i = 0; i < r.targets.size(); ++i) {
    const protocol::TargetRecord& t = r.targets[i];
    if (i) out += ',';
    out += "{\"track\":";
    append_int(out, t.track_id);
    out += ",\"id\":";
    append_id(out, t.signal_id);
    out += ",\"target\":";
    append_id(out, t.target_id);
    out += ",\"x\":";
    append_json_number(out, double(t.x), 3);
    out += ",\"y\":";
    append_json_number(out, double(t.y), 3);
    out += ",\"bearing\":";
    append_vec(out, t.bearing_camera);
    out += ",\"bearing_body\":";
    append_vec(out, t.bearing_body);
    out += ",\"confidence\":";
    append_json_number(out, double(t.confidence), 3);
    out += ",\"peak\":";
    append_int(out, t.peak);
    out += ",\"age\":";
    append_int(out, t.age_frames);
    out += ",\"predicted\":";
    out += (t.flags & protocol::kTargetPredicted) ? "true" : "false";
    out += '}';
  }
  out += "]}";
  return out;
}

}  // namespace uvdar::tools
