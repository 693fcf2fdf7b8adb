#pragma once
// The JSON line `uvdar-listen --json` prints for one frame report. A datagram's floats
// come off the network as they are: NaN or infinity (a bad calibration, a forged or broken
// sender) has no JSON spelling, so a non-finite number is written as null, never as a bare
// `nan` that would make the whole line unparseable.
#include <string>

#include "protocol/client.hpp"

namespace uvdar::tools {

// One JSON object, no trailing newline. Keys: camera, seq, t_trigger_ns, t_trigger_mono_ns,
// gap, targets[{track, id, target, x, y, bearing, bearing_body, confidence, peak, age,
// predicted}]; id and target are null when unknown; drones[{target, position (m, camera
// optical frame), position_body (m, body FLU), distance (m), covariance (9 numbers,
// row-major, m^2, camera frame), covariance_body, heading (deg, null when unknown),
// heading_sigma (deg), leds (local LED ids used this frame), measured, single_led}]
// (protocol 1.3; empty from a 1.2 daemon); messages[{framing ("uvdar", "ours"; null for a
// newer framing), target (null when unknown), sender, track, leds, x, y, crc_checked, then
// ours: type, payload (bytes); UVDAR's: kind ("status": enable, angle_code; "one_payload":
// msg_type, value; "two_payloads": azimuth, velocity)}] (protocol 1.4; empty from a 1.3 daemon).
std::string frame_report_json(const protocol::FrameReport& report);

// `value` with `decimals` digits after the point, or null if it is NaN or infinite.
void append_json_number(std::string& out, double value, int decimals);

}  // namespace uvdar::tools
