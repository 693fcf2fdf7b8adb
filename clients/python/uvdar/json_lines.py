"""The JSON line `uvdar-listen --json` prints for one frame report, character for character
(tools/frame_report_json.cpp): the same keys in the same order, floats with the same fixed
number of decimals (C's "%.*f", which Python's "%.*f" matches: both round the exact binary
value correctly), unknown IDs and non-finite numbers as null.
"""

from __future__ import annotations

import math

from .wire import (DRONE_HEADING_KNOWN, DRONE_MEASURED, DRONE_SINGLE_LED, FRAME_GAP_BEFORE, FRAMING_OURS,
                   FRAMING_UVDAR, MESSAGE_CRC_CHECKED, TARGET_PREDICTED, UVDAR_ONE_PAYLOAD, UVDAR_STATUS,
                   UVDAR_TWO_PAYLOADS, DroneRecord, FrameReport, MessageRecord, Vec3)


def json_number(value: float, decimals: int) -> str:
    """`value` with `decimals` digits after the point, or null if it is NaN or infinite (JSON
    has no spelling for them)."""
    if not math.isfinite(value):
        return "null"
    return "%.*f" % (decimals, value)


def _id(value: int) -> str:
    return "null" if value < 0 else str(value)


def _vec(v: Vec3) -> str:
    return "[" + ",".join(json_number(c, 6) for c in v) + "]"


def _bool(flag: int) -> str:
    return "true" if flag else "false"


def _matrix(m) -> str:
    return "[" + ",".join(json_number(c, 6) for c in m) + "]"


def _drone(d: DroneRecord) -> str:
    p = d.position_body
    distance = math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
    known = d.flags & DRONE_HEADING_KNOWN
    heading = json_number(d.heading_rad * 180 / math.pi, 2) if known else "null"
    heading_sigma = json_number(d.heading_sigma_rad * 180 / math.pi, 2) if known else "null"
    leds = ",".join(str(k) for k in range(16) if d.leds & (1 << k))
    return ('{"target":%s,"position":%s,"position_body":%s,"distance":%s,"covariance":%s,"covariance_body":%s,'
            '"heading":%s,"heading_sigma":%s,"leds":[%s],"measured":%s,"single_led":%s}' % (
                _id(d.target_id), _vec(d.position_camera), _vec(d.position_body), json_number(distance, 3),
                _matrix(d.covariance_camera), _matrix(d.covariance_body), heading, heading_sigma, leds,
                _bool(d.flags & DRONE_MEASURED), _bool(d.flags & DRONE_SINGLE_LED)))


def _message(m: MessageRecord) -> str:
    framing = {FRAMING_UVDAR: '"uvdar"', FRAMING_OURS: '"ours"'}.get(m.framing, "null")
    out = '{"framing":%s,"target":%s,"sender":%d,"track":%d,"leds":%d,"x":%s,"y":%s,"crc_checked":%s' % (
        framing, _id(m.target_id), m.sender, m.track_id, m.leds, json_number(m.x, 3), json_number(m.y, 3),
        _bool(m.flags & MESSAGE_CRC_CHECKED))
    if m.framing == FRAMING_OURS:
        out += ',"type":%d,"payload":[%s]' % (m.type, ",".join(str(b) for b in m.payload))
    elif m.framing == FRAMING_UVDAR:
        if m.uvdar_kind == UVDAR_STATUS:
            out += ',"kind":"status","enable":%s,"angle_code":%d' % (_bool(m.uvdar_enable), m.uvdar_angle_code)
        elif m.uvdar_kind == UVDAR_ONE_PAYLOAD:
            out += ',"kind":"one_payload","msg_type":%d,"value":%d' % (m.type, m.uvdar_value)
        elif m.uvdar_kind == UVDAR_TWO_PAYLOADS:
            out += ',"kind":"two_payloads","azimuth":%d,"velocity":%d' % (m.uvdar_azimuth, m.uvdar_velocity)
        else:
            out += ',"kind":null'
    return out + "}"


def frame_report_json(report: FrameReport) -> str:
    """One JSON object, no trailing newline. Keys: camera, seq, t_trigger_ns,
    t_trigger_mono_ns, gap, targets[{track, id, target, x, y, bearing, bearing_body,
    confidence, peak, age, predicted}], drones[{target, position, position_body, distance,
    covariance, covariance_body, heading, heading_sigma, leds, measured, single_led}],
    messages[{framing, target, sender, track, leds, x, y, crc_checked, then ours: type,
    payload; UVDAR's: kind and its fields}]."""
    h = report.header
    targets = ",".join(
        '{"track":%d,"id":%s,"target":%s,"x":%s,"y":%s,"bearing":%s,"bearing_body":%s,"confidence":%s,'
        '"peak":%d,"age":%d,"predicted":%s}' % (
            t.track_id, _id(t.signal_id), _id(t.target_id), json_number(t.x, 3), json_number(t.y, 3),
            _vec(t.bearing_camera), _vec(t.bearing_body), json_number(t.confidence, 3), t.peak, t.age_frames,
            _bool(t.flags & TARGET_PREDICTED))
        for t in report.targets)
    drones = ",".join(_drone(d) for d in report.drones)
    messages = ",".join(_message(m) for m in report.messages)
    return ('{"camera":%d,"seq":%d,"t_trigger_ns":%d,"t_trigger_mono_ns":%d,"gap":%s,"targets":[%s],'
            '"drones":[%s],"messages":[%s]}' % (h.camera_id, h.trigger_seq, h.t_trigger_real_ns, h.t_trigger_mono_ns,
                                                _bool(h.flags & FRAME_GAP_BEFORE), targets, drones, messages))


__all__ = ["frame_report_json", "json_number"]
