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

void append_matrix(std::string& out, const std::array<float, 9>& m) {
  out += '[';
  for (std::size_t i = 0; i < 9; ++i) {
    if (i) out += ',';
    append_json_number(out, double(m[i]), 6);
  }
  out += ']';
}

const char* bool_text(bool b) { return b ? "true" : "false"; }

void append_message(std::string& out, const protocol::MessageRecord& m) {
  using protocol::MessageFraming;
  using protocol::UvdarFrameKind;
  out += "{\"framing\":";
  out += m.framing == MessageFraming::kUvdar ? "\"uvdar\"" : m.framing == MessageFraming::kOurs ? "\"ours\"" : "null";
  out += ",\"target\":";
  append_id(out, m.target_id);
  out += ",\"sender\":";
  append_int(out, m.sender);
  out += ",\"track\":";
  append_int(out, m.track_id);
  out += ",\"leds\":";
  append_int(out, m.leds);
  out += ",\"x\":";
  append_json_number(out, double(m.x), 3);
  out += ",\"y\":";
  append_json_number(out, double(m.y), 3);
  out += ",\"crc_checked\":";
  out += bool_text(m.flags & protocol::kMessageCrcChecked);
  if (m.framing == MessageFraming::kOurs) {
    out += ",\"type\":";
    append_int(out, m.type);
    out += ",\"payload\":[";
    for (std::size_t i = 0; i < m.length && i < m.payload.size(); ++i) {
      if (i) out += ',';
      append_int(out, m.payload[i]);
    }
    out += ']';
  } else if (m.framing == MessageFraming::kUvdar) {
    out += ",\"kind\":";
    switch (m.uvdar_kind) {
      case UvdarFrameKind::kStatus:
        out += "\"status\",\"enable\":";
        out += bool_text(m.uvdar_enable);
        out += ",\"angle_code\":";
        append_int(out, m.uvdar_angle_code);
        break;
      case UvdarFrameKind::kOnePayload:
        out += "\"one_payload\",\"msg_type\":";
        append_int(out, m.type);
        out += ",\"value\":";
        append_int(out, m.uvdar_value);
        break;
      case UvdarFrameKind::kTwoPayloads:
        out += "\"two_payloads\",\"azimuth\":";
        append_int(out, m.uvdar_azimuth);
        out += ",\"velocity\":";
        append_int(out, m.uvdar_velocity);
        break;
      default:
        out += "null";
        break;
    }
  }
  out += '}';
}

}  // namespace

std::string frame_report_json(const protocol::FrameReport& r) {
  const auto& h = r.header;
  std::string out;
  out.reserve(128 + r.targets.size() * 200 + r.drones.size() * 400 + r.messages.size() * 200);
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
  out += "],\"drones\":[";
  for (std::size_t i = 0; i < r.drones.size(); ++i) {
    const protocol::DroneRecord& d = r.drones[i];
    if (i) out += ',';
    out += "{\"target\":";
    append_id(out, d.target_id);
    out += ",\"position\":";
    append_vec(out, d.position_camera);
    out += ",\"position_body\":";
    append_vec(out, d.position_body);
    out += ",\"distance\":";
    const auto& p = d.position_body;
    append_json_number(out, std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1] + double(p[2]) * p[2]), 3);
    out += ",\"covariance\":";
    append_matrix(out, d.covariance_camera);
    out += ",\"covariance_body\":";
    append_matrix(out, d.covariance_body);
    const bool known = d.flags & protocol::kDroneHeadingKnown;
    out += ",\"heading\":";
    if (known) append_json_number(out, double(d.heading_rad) * 180 / M_PI, 2);
    else out += "null";
    out += ",\"heading_sigma\":";
    if (known) append_json_number(out, double(d.heading_sigma_rad) * 180 / M_PI, 2);
    else out += "null";
    out += ",\"leds\":[";
    bool first = true;
    for (int k = 0; k < 16; ++k) {
      if (!(d.leds & (1u << k))) continue;
      if (!first) out += ',';
      first = false;
      append_int(out, k);
    }
    out += "],\"measured\":";
    out += (d.flags & protocol::kDroneMeasured) ? "true" : "false";
    out += ",\"single_led\":";
    out += (d.flags & protocol::kDroneSingleLed) ? "true" : "false";
    out += '}';
  }
  out += "],\"messages\":[";
  for (std::size_t i = 0; i < r.messages.size(); ++i) {
    if (i) out += ',';
    append_message(out, r.messages[i]);
  }
  out += "]}";
  return out;
}

}  // namespace uvdar::tools
