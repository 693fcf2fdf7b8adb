-- Wireshark dissector for the uvdar-rx UDP protocol, version 1 (every 1.x minor).
-- docs/protocol.md is the byte-by-byte reference; this file follows it and nothing else.
--
--   tshark -X lua_script:clients/wireshark/uvdar.lua -r capture.pcap -Y uvdar
--   (installed: clients/wireshark/install.sh, or cmake --install <build> --component wireshark)
--
-- Registered on UDP port 24900 (preference uvdar.port) and as the heuristic "uvdar_udp"
-- (on by default), so a daemon on another port is recognised too; "Decode As..." offers
-- UVDAR as well. A newer minor version only appends fields to blocks that carry their own
-- size: they are shown as "unknown fields", never as an error. Bytes after the last block
-- (a newer minor's appended fields of a fixed-size body, or bytes beyond the length field)
-- are shown as "unparsed trailer".
--
-- 1.2's authentication trailer (flags bit 1: key id, session, tag; the last 44 bytes inside
-- the length field) is shown as its own subtree and the body ends where it starts. The tag
-- is shown, not checked: Wireshark 4.0's Lua API has no hash or HMAC function, and there
-- is no key preference for the same reason (docs/protocol.md shows how to check a tag in
-- Python).
--
-- 1.3's blocks after a frame report's records: the drones block (each neighbour's position,
-- covariance and heading) as a subtree per drone; unknown block types as "unknown block";
-- a block that does not fit the body as an error (the client library drops the datagram).
-- 1.4's messages block (the data frames the LEDs carried, docs/com.md): a subtree per
-- message, with its framing's fields.

local MAGIC = 0x52445655 -- the bytes 'U' 'V' 'D' 'R'
local HEADER_SIZE = 16
local AUTH_TRAILER_SIZE = 44 -- key_id u32, session u64, tag 32 bytes
local FLAG_AUTHENTICATED = 0x02
local DEFAULT_PORT = 24900

local uvdar = Proto("uvdar", "UVDAR receiver protocol")

local message_types = {
  [1] = "Subscribe", [2] = "Challenge", [3] = "Confirm", [4] = "Subscribed", [5] = "Refused",
  [6] = "Unsubscribe", [16] = "FrameReport", [17] = "Status", [18] = "EndOfStream",
}
local refuse_reasons = {
  [1] = "table full", [2] = "bad or expired cookie", [3] = "unsupported version (reserved)",
  [4] = "authentication required",
}
local camera_states = { [0] = "stopped", [1] = "starting", [2] = "streaming", [3] = "error", [4] = "ended" }

local f = {}
local function field(key, ctor, ...) f[key] = ctor(...) end

-- Header.
field("magic", ProtoField.uint32, "uvdar.magic", "Magic", base.HEX)
field("major", ProtoField.uint8, "uvdar.version.major", "Major version", base.DEC)
field("minor", ProtoField.uint8, "uvdar.version.minor", "Minor version", base.DEC)
field("type", ProtoField.uint8, "uvdar.type", "Message type", base.DEC, message_types)
field("flags", ProtoField.uint8, "uvdar.flags", "Flags", base.HEX)
field("more_parts", ProtoField.bool, "uvdar.flags.more_parts", "More parts of this frame follow", 8, nil, 0x01)
field("authenticated", ProtoField.bool, "uvdar.flags.authenticated", "Ends with an authentication trailer (1.2)", 8, nil,
  FLAG_AUTHENTICATED)
field("length", ProtoField.uint16, "uvdar.length", "Length", base.DEC)
field("header_length", ProtoField.uint16, "uvdar.header_length", "Header length", base.DEC)
field("sequence", ProtoField.uint32, "uvdar.sequence", "Sequence", base.DEC)
field("header_extra", ProtoField.bytes, "uvdar.header.unknown", "Unknown header fields (newer minor)")
field("lost", ProtoField.uint32, "uvdar.lost_before", "Datagrams lost before this one", base.DEC)
field("trailer", ProtoField.bytes, "uvdar.trailer", "Unparsed trailer")

-- Authentication trailer (1.2).
field("auth", ProtoField.none, "uvdar.auth", "Authentication trailer")
field("auth_key_id", ProtoField.uint32, "uvdar.auth.key_id", "Key id", base.HEX)
field("auth_session", ProtoField.uint64, "uvdar.auth.session", "Session", base.DEC)
field("auth_tag", ProtoField.bytes, "uvdar.auth.tag", "Tag (HMAC-SHA-512-256, not checked)")

-- Subscription messages.
field("nonce", ProtoField.uint64, "uvdar.client_nonce", "Client nonce", base.HEX)
field("cookie", ProtoField.uint64, "uvdar.cookie", "Cookie", base.HEX)
field("lease_ms", ProtoField.uint32, "uvdar.lease_ms", "Lease (ms)", base.DEC)
field("cookie_lifetime_ms", ProtoField.uint32, "uvdar.cookie_lifetime_ms", "Cookie lifetime (ms)", base.DEC)
field("padding", ProtoField.bytes, "uvdar.padding", "Padding")
field("subscribers", ProtoField.uint16, "uvdar.subscribers", "Subscribers", base.DEC)
field("max_subscribers", ProtoField.uint16, "uvdar.max_subscribers", "Max subscribers", base.DEC)
field("reason", ProtoField.uint16, "uvdar.refuse_reason", "Reason", base.DEC, refuse_reasons)
field("session", ProtoField.uint64, "uvdar.session", "Stream session (0 without authentication)", base.DEC)
field("challenge_in", ProtoField.framenum, "uvdar.challenge_in", "Cookie from the Challenge in frame", base.NONE)

-- FrameReport.
field("fr_body_header", ProtoField.uint16, "uvdar.frame.body_header_size", "Body header size", base.DEC)
field("fr_camera", ProtoField.uint16, "uvdar.frame.camera_id", "Camera", base.DEC)
field("fr_part_index", ProtoField.uint8, "uvdar.frame.part_index", "Part index", base.DEC)
field("fr_part_count", ProtoField.uint8, "uvdar.frame.part_count", "Part count", base.DEC)
field("fr_targets_in_part", ProtoField.uint16, "uvdar.frame.targets_in_part", "Targets in this part", base.DEC)
field("fr_record_size", ProtoField.uint16, "uvdar.frame.target_record_size", "Target record size", base.DEC)
field("fr_total_targets", ProtoField.uint16, "uvdar.frame.total_targets", "Targets in the frame", base.DEC)
field("fr_flags", ProtoField.uint32, "uvdar.frame.flags", "Frame flags", base.HEX)
field("fr_gap", ProtoField.bool, "uvdar.frame.flags.gap_before", "Trigger sequence numbers skipped before this frame", 32, nil, 0x1)
field("fr_trigger_seq", ProtoField.uint64, "uvdar.frame.trigger_seq", "Trigger sequence", base.DEC)
field("fr_t_trigger_mono", ProtoField.int64, "uvdar.frame.t_trigger_mono_ns", "Trigger edge, CLOCK_MONOTONIC (ns)", base.DEC)
field("fr_t_trigger_real", ProtoField.int64, "uvdar.frame.t_trigger_real_ns", "Trigger edge, CLOCK_REALTIME (ns)", base.DEC)
field("fr_t_trigger_abs", ProtoField.absolute_time, "uvdar.frame.t_trigger_real", "Trigger edge (real time)", base.UTC)
field("fr_t_delivered", ProtoField.int64, "uvdar.frame.t_delivered_mono_ns", "Delivered to the pipeline, CLOCK_MONOTONIC (ns)", base.DEC)
field("fr_t_sent", ProtoField.int64, "uvdar.frame.t_sent_real_ns", "Encoded, CLOCK_REALTIME (ns)", base.DEC)
field("fr_latency", ProtoField.double, "uvdar.frame.latency_ms", "Trigger edge to encoding (ms, real clock)")
field("fr_body_extra", ProtoField.bytes, "uvdar.frame.unknown", "Unknown body header fields (newer minor)")

-- Target record.
field("target", ProtoField.none, "uvdar.target", "Target")
field("t_track", ProtoField.uint32, "uvdar.target.track_id", "Track", base.DEC)
field("t_signal", ProtoField.int16, "uvdar.target.signal_id", "Signal ID (-1 unknown)", base.DEC)
field("t_target", ProtoField.int16, "uvdar.target.target_id", "Target (drone) ID (-1 unknown)", base.DEC)
field("t_confidence", ProtoField.float, "uvdar.target.confidence", "Confidence")
field("t_x", ProtoField.float, "uvdar.target.x", "x (px)")
field("t_y", ProtoField.float, "uvdar.target.y", "y (px)")
field("t_bearing_camera", ProtoField.none, "uvdar.target.bearing_camera", "Bearing, camera frame (x right, y down, z forward)")
field("t_bcx", ProtoField.float, "uvdar.target.bearing_camera.x", "x")
field("t_bcy", ProtoField.float, "uvdar.target.bearing_camera.y", "y")
field("t_bcz", ProtoField.float, "uvdar.target.bearing_camera.z", "z")
field("t_bearing_body", ProtoField.none, "uvdar.target.bearing_body", "Bearing, body frame (x forward, y left, z up)")
field("t_bbx", ProtoField.float, "uvdar.target.bearing_body.x", "x")
field("t_bby", ProtoField.float, "uvdar.target.bearing_body.y", "y")
field("t_bbz", ProtoField.float, "uvdar.target.bearing_body.z", "z")
field("t_azimuth", ProtoField.double, "uvdar.target.azimuth_deg", "Azimuth, body frame (deg)")
field("t_elevation", ProtoField.double, "uvdar.target.elevation_deg", "Elevation, body frame (deg)")
field("t_peak", ProtoField.uint16, "uvdar.target.peak", "Peak", base.DEC)
field("t_flags", ProtoField.uint16, "uvdar.target.flags", "Target flags", base.HEX)
field("t_predicted", ProtoField.bool, "uvdar.target.flags.predicted", "Not detected in this frame (position predicted)", 16, nil, 0x1)
field("t_age", ProtoField.uint32, "uvdar.target.age_frames", "Age (frames)", base.DEC)
field("t_extra", ProtoField.bytes, "uvdar.target.unknown", "Unknown record fields (newer minor)")

-- Blocks after the target records (1.3), and the drones block.
field("block", ProtoField.none, "uvdar.block", "Block")
field("b_type", ProtoField.uint16, "uvdar.block.type", "Block type", base.DEC, { [0] = "padding", [1] = "drones", [2] = "messages" })
field("b_size", ProtoField.uint16, "uvdar.block.size", "Block size", base.DEC)
field("b_unknown", ProtoField.bytes, "uvdar.block.unknown", "Unknown block (newer minor)")
field("b_padding", ProtoField.bytes, "uvdar.block.padding", "Padding")
field("dr_header_size", ProtoField.uint16, "uvdar.drones.header_size", "Drones header size", base.DEC)
field("dr_record_size", ProtoField.uint16, "uvdar.drones.record_size", "Drone record size", base.DEC)
field("dr_in_part", ProtoField.uint16, "uvdar.drones.in_part", "Drones in this part", base.DEC)
field("dr_total", ProtoField.uint16, "uvdar.drones.total", "Drones in the frame", base.DEC)
field("drone", ProtoField.none, "uvdar.drone", "Drone")
field("d_target", ProtoField.int16, "uvdar.drone.target_id", "Target (drone) ID", base.DEC)
field("d_flags", ProtoField.uint16, "uvdar.drone.flags", "Drone flags", base.HEX)
field("d_heading_known", ProtoField.bool, "uvdar.drone.flags.heading_known", "Heading known", 16, nil, 0x1)
field("d_measured", ProtoField.bool, "uvdar.drone.flags.measured", "Measured in this frame by this camera", 16, nil, 0x2)
field("d_single_led", ProtoField.bool, "uvdar.drone.flags.single_led", "One LED: range from its brightness", 16, nil, 0x4)
field("d_leds", ProtoField.uint16, "uvdar.drone.leds", "Local LED ids used (bit k)", base.HEX)
field("d_led_count", ProtoField.uint8, "uvdar.drone.led_count", "LEDs used", base.DEC)
field("d_reserved", ProtoField.uint8, "uvdar.drone.reserved", "Reserved", base.DEC)
field("d_pos_camera", ProtoField.none, "uvdar.drone.position_camera", "Position, camera frame (m; x right, y down, z forward)")
field("d_pcx", ProtoField.float, "uvdar.drone.position_camera.x", "x")
field("d_pcy", ProtoField.float, "uvdar.drone.position_camera.y", "y")
field("d_pcz", ProtoField.float, "uvdar.drone.position_camera.z", "z")
field("d_pos_body", ProtoField.none, "uvdar.drone.position_body", "Position, body frame (m; x forward, y left, z up)")
field("d_pbx", ProtoField.float, "uvdar.drone.position_body.x", "x")
field("d_pby", ProtoField.float, "uvdar.drone.position_body.y", "y")
field("d_pbz", ProtoField.float, "uvdar.drone.position_body.z", "z")
field("d_distance", ProtoField.double, "uvdar.drone.distance_m", "Distance (m)")
field("d_cov_camera", ProtoField.bytes, "uvdar.drone.covariance_camera", "Covariance, camera frame (m^2: xx xy xz yy yz zz)")
field("d_cov_body", ProtoField.bytes, "uvdar.drone.covariance_body", "Covariance, body frame (m^2: xx xy xz yy yz zz)")
field("d_heading", ProtoField.float, "uvdar.drone.heading_rad", "Heading (rad)")
field("d_heading_sigma", ProtoField.float, "uvdar.drone.heading_sigma_rad", "Heading sigma (rad)")
field("d_heading_deg", ProtoField.double, "uvdar.drone.heading_deg", "Heading (deg)")
field("d_extra", ProtoField.bytes, "uvdar.drone.unknown", "Unknown record fields (newer minor)")
-- The messages block (1.4).
field("ms_header_size", ProtoField.uint16, "uvdar.messages.header_size", "Messages header size", base.DEC)
field("ms_record_size", ProtoField.uint16, "uvdar.messages.record_size", "Message record size", base.DEC)
field("ms_in_part", ProtoField.uint16, "uvdar.messages.in_part", "Messages in this part", base.DEC)
field("ms_total", ProtoField.uint16, "uvdar.messages.total", "Messages in the frame", base.DEC)
field("ms_dropped", ProtoField.uint16, "uvdar.messages.dropped", "Messages dropped in the frame (beyond the daemon's cap)", base.DEC)
field("ms_reserved", ProtoField.uint16, "uvdar.messages.reserved", "Reserved", base.DEC)
field("message", ProtoField.none, "uvdar.message", "Message")
field("m_framing", ProtoField.uint8, "uvdar.message.framing", "Framing", base.DEC, { [0] = "UVDAR", [1] = "ours" })
field("m_flags", ProtoField.uint8, "uvdar.message.flags", "Message flags", base.HEX)
field("m_crc_checked", ProtoField.bool, "uvdar.message.flags.crc_checked", "CRC-16 checked (ours)", 8, nil, 0x1)
field("m_parity_checked", ProtoField.bool, "uvdar.message.flags.parity_checked", "Only parity checked (UVDAR's)", 8, nil, 0x2)
field("m_target", ProtoField.int16, "uvdar.message.target_id", "Target (drone) ID (-1 unknown)", base.DEC)
field("m_sender", ProtoField.uint16, "uvdar.message.sender", "Sender id (UVDAR: uav_id mod 4)", base.DEC)
field("m_leds", ProtoField.uint8, "uvdar.message.leds", "LEDs combined", base.DEC)
field("m_kind", ProtoField.uint8, "uvdar.message.uvdar_kind", "UVDAR frame kind", base.DEC,
  { [0] = "status", [1] = "one payload", [2] = "two payloads" })
field("m_track", ProtoField.uint32, "uvdar.message.track_id", "Track", base.DEC)
field("m_x", ProtoField.float, "uvdar.message.x", "x (px)")
field("m_y", ProtoField.float, "uvdar.message.y", "y (px)")
field("m_type", ProtoField.uint8, "uvdar.message.type", "Type (ours) / msg_type (UVDAR one payload)", base.DEC)
field("m_length", ProtoField.uint8, "uvdar.message.length", "Payload bytes", base.DEC)
field("m_enable", ProtoField.uint8, "uvdar.message.uvdar_enable", "UVDAR status: enable", base.DEC)
field("m_angle", ProtoField.uint8, "uvdar.message.uvdar_angle_code", "UVDAR status: angle code", base.DEC)
field("m_value", ProtoField.uint8, "uvdar.message.uvdar_value", "UVDAR one payload: value", base.DEC)
field("m_azimuth", ProtoField.uint8, "uvdar.message.uvdar_azimuth", "UVDAR two payloads: azimuth", base.DEC)
field("m_velocity", ProtoField.uint8, "uvdar.message.uvdar_velocity", "UVDAR two payloads: velocity", base.DEC)
field("m_reserved", ProtoField.uint8, "uvdar.message.reserved", "Reserved", base.DEC)
field("m_payload", ProtoField.bytes, "uvdar.message.payload", "Payload")
field("m_extra", ProtoField.bytes, "uvdar.message.unknown", "Unknown record fields (newer minor)")

-- Reassembly of a frame split over several datagrams.
field("reassembled", ProtoField.none, "uvdar.reassembled", "Reassembled frame report")
field("reassembled_in", ProtoField.framenum, "uvdar.reassembled_in", "Reassembled in frame", base.NONE)
field("r_part", ProtoField.framenum, "uvdar.reassembled.part", "Part in frame", base.NONE)
field("r_targets", ProtoField.uint16, "uvdar.reassembled.targets", "Targets", base.DEC)

-- Status.
field("st_body_header", ProtoField.uint16, "uvdar.status.body_header_size", "Body header size", base.DEC)
field("st_camera_count", ProtoField.uint16, "uvdar.status.camera_count", "Cameras", base.DEC)
field("st_record_size", ProtoField.uint16, "uvdar.status.camera_record_size", "Camera record size", base.DEC)
field("st_reserved", ProtoField.uint16, "uvdar.status.reserved", "Reserved", base.DEC)
field("st_uptime", ProtoField.uint32, "uvdar.status.uptime_s", "Uptime (s)", base.DEC)
field("st_malformed", ProtoField.uint64, "uvdar.status.malformed_datagrams", "Malformed datagrams", base.DEC)
field("st_auth_rejects", ProtoField.uint64, "uvdar.status.auth_rejects", "Requests rejected by authentication", base.DEC)
field("st_body_extra", ProtoField.bytes, "uvdar.status.unknown", "Unknown body header fields (newer minor)")
field("camera", ProtoField.none, "uvdar.camera", "Camera")
field("c_id", ProtoField.uint16, "uvdar.camera.id", "Camera", base.DEC)
field("c_state", ProtoField.uint8, "uvdar.camera.state", "State", base.DEC, camera_states)
field("c_reserved8", ProtoField.uint8, "uvdar.camera.reserved", "Reserved", base.DEC)
field("c_rate", ProtoField.float, "uvdar.camera.frame_rate_hz", "Frame rate (Hz, measured)")
local camera_counters = {
  { "frames", 8, "Frames (reached the pipeline)" },
  { "triggers", 8, "Triggers (clock edges seen)" },
  { "missed_triggers", 8, "Missed triggers" },
  { "drops_capture", 8, "Drops capture to detector" },
  { "drops_detect", 8, "Drops detector to tracker" },
  { "drops_report", 8, "Drops tracker to network" },
  { "bad_frames", 8, "Bad frames" },
  { "points_truncated", 8, "Points truncated" },
  { "active_tracks", 4, "Active tracks" },
}
-- Appended in 1.1 (a 1.0 record ends after active_tracks, at byte 80).
local camera_counters_v11 = {
  { "reopens", 4, "Reopens" },
  { "usb_resets", 4, "USB resets" },
  { "reserved32", 4, "Reserved" },
  { "frames_without_edge", 8, "Frames without a clock edge" },
  { "edges_without_frame", 8, "Clock edges without a frame" },
}
for _, list in ipairs({ camera_counters, camera_counters_v11 }) do
  for _, c in ipairs(list) do
    local ctor = c[2] == 8 and ProtoField.uint64 or ProtoField.uint32
    field("c_" .. c[1], ctor, "uvdar.camera." .. c[1], c[3], base.DEC)
  end
end
field("c_extra", ProtoField.bytes, "uvdar.camera.unknown", "Unknown record fields (newer minor)")

-- EndOfStream.
field("eos_camera", ProtoField.uint16, "uvdar.eos.camera_id", "Camera", base.DEC)
field("eos_reserved", ProtoField.bytes, "uvdar.eos.reserved", "Reserved")
field("eos_last_seq", ProtoField.uint64, "uvdar.eos.last_seq", "Last trigger sequence", base.DEC)
field("eos_frames", ProtoField.uint64, "uvdar.eos.frames", "Frames", base.DEC)

local fields = {}
for _, v in pairs(f) do fields[#fields + 1] = v end
uvdar.fields = fields

local e = {
  truncated = ProtoExpert.new("uvdar.truncated", "Datagram shorter than its declared blocks", expert.group.MALFORMED, expert.severity.ERROR),
  length = ProtoExpert.new("uvdar.length_mismatch", "Length field does not match the datagram (the daemon drops it)", expert.group.MALFORMED, expert.severity.WARN),
  bad_size = ProtoExpert.new("uvdar.bad_size", "Block size smaller than version 1.0's", expert.group.MALFORMED, expert.severity.ERROR),
  too_large = ProtoExpert.new("uvdar.too_large", "Datagram larger than 1200 bytes", expert.group.PROTOCOL, expert.severity.WARN),
  unknown_type = ProtoExpert.new("uvdar.unknown_type", "Unknown message type", expert.group.UNDECODED, expert.severity.WARN),
  newer = ProtoExpert.new("uvdar.newer_minor", "Fields of a newer minor version (skipped)", expert.group.UNDECODED, expert.severity.NOTE),
  trailer = ProtoExpert.new("uvdar.trailer.present", "Bytes after the last block", expert.group.UNDECODED, expert.severity.NOTE),
  short_auth = ProtoExpert.new("uvdar.auth.short", "Authentication flag set but fewer than 44 bytes after the header (the receiver drops it)",
    expert.group.MALFORMED, expert.severity.ERROR),
  lost = ProtoExpert.new("uvdar.lost", "Sequence gap: datagrams lost", expert.group.SEQUENCE, expert.severity.WARN),
  inconsistent = ProtoExpert.new("uvdar.inconsistent", "Part index, part count or target counts inconsistent (the client library drops it)", expert.group.MALFORMED, expert.severity.ERROR),
  incomplete = ProtoExpert.new("uvdar.incomplete", "Frame report part without its siblings (not reassembled)", expert.group.REASSEMBLE, expert.severity.NOTE),
  bad_block = ProtoExpert.new("uvdar.bad_block", "Block does not fit the body (the client library drops the datagram)", expert.group.MALFORMED, expert.severity.ERROR),
}
uvdar.experts = {
  e.truncated, e.length, e.bad_size, e.too_large, e.unknown_type, e.newer, e.trailer, e.short_auth, e.lost, e.inconsistent,
  e.incomplete, e.bad_block,
}

uvdar.prefs.port = Pref.uint("UDP port", DEFAULT_PORT, "The daemon's port (network.port); other ports are found by the heuristic")
uvdar.prefs.reassemble = Pref.bool("Reassemble split frame reports", true, "Show a frame report's targets from all its datagrams in the last one")

-- State built on the first pass over a capture (pinfo.visited false) and read on every pass.
local state
local function reset_state()
  state = {
    next_seq = {},       -- stream (daemon -> subscriber) -> the sequence expected next
    lost = {},           -- frame number -> datagrams lost before it
    challenges = {},     -- client address .. nonce .. cookie -> frame number of the Challenge
    challenge_of = {},   -- frame number of a Confirm/Unsubscribe -> its Challenge's
    pending = {},        -- stream .. camera .. trigger_seq -> parts collected so far
    reassembled = {},    -- frame number of the completing part -> { parts, records }
    reassembled_in = {}, -- frame number of any part -> frame number where it completed
  }
end
reset_state()
uvdar.init = reset_state  -- a new capture file starts afresh

local function u16(tvb, o) return tvb(o, 2):le_uint() end
-- Lua 5.2 (Wireshark 4.0) has math.atan2; 5.3 and 5.4 (newer Wireshark) take math.atan(y, x).
local atan2 = math.atan2 or math.atan

local function stream_key(pinfo, reverse)
  if reverse then
    return tostring(pinfo.dst) .. ":" .. pinfo.dst_port .. ">" .. tostring(pinfo.src) .. ":" .. pinfo.src_port
  end
  return tostring(pinfo.src) .. ":" .. pinfo.src_port .. ">" .. tostring(pinfo.dst) .. ":" .. pinfo.dst_port
end

-- Bytes of a block beyond what this dissector knows: a newer minor appended them.
local function unknown_tail(tree, tvb, offset, len, fld)
  if len > 0 then
    tree:add(fld, tvb(offset, len)):add_proto_expert_info(e.newer)
  end
end

local function truncated(tree, what)
  tree:add_proto_expert_info(e.truncated, "Truncated: " .. what)
  return nil
end

-- Each body dissector returns the offset after its last block, or nil if truncated.

local function dissect_subscribe(tvb, tree, o, len)
  if len < 32 then return truncated(tree, "Subscribe body is 32 bytes") end
  tree:add_le(f.nonce, tvb(o, 8))
  tree:add_le(f.lease_ms, tvb(o + 8, 4)):append_text(tvb(o + 8, 4):le_uint() == 0 and " (daemon default)" or "")
  tree:add(f.padding, tvb(o + 12, 20))
  return o + 32, "lease " .. tvb(o + 8, 4):le_uint() .. " ms"
end

local function dissect_challenge(tvb, pinfo, tree, o, len)
  if len < 20 then return truncated(tree, "Challenge body is 20 bytes") end
  tree:add_le(f.nonce, tvb(o, 8))
  tree:add_le(f.cookie, tvb(o + 8, 8))
  tree:add_le(f.cookie_lifetime_ms, tvb(o + 16, 4))
  if not pinfo.visited then
    local key = tostring(pinfo.dst) .. ":" .. pinfo.dst_port .. "/" .. tostring(tvb(o, 8):le_uint64()) .. "/" ..
        tostring(tvb(o + 8, 8):le_uint64())
    state.challenges[key] = pinfo.number
  end
  return o + 20, "cookie 0x" .. tvb(o + 8, 8):le_uint64():tohex()
end

-- Confirm and Unsubscribe echo a Challenge's cookie: link to it.
local function link_challenge(tvb, pinfo, tree, o)
  if not pinfo.visited then
    local key = tostring(pinfo.src) .. ":" .. pinfo.src_port .. "/" .. tostring(tvb(o, 8):le_uint64()) .. "/" ..
        tostring(tvb(o + 8, 8):le_uint64())
    state.challenge_of[pinfo.number] = state.challenges[key]
  end
  local from = state.challenge_of[pinfo.number]
  if from then tree:add(f.challenge_in, from):set_generated() end
end

local function dissect_confirm(tvb, pinfo, tree, o, len)
  if len < 20 then return truncated(tree, "Confirm body is 20 bytes") end
  tree:add_le(f.nonce, tvb(o, 8))
  tree:add_le(f.cookie, tvb(o + 8, 8))
  tree:add_le(f.lease_ms, tvb(o + 16, 4)):append_text(tvb(o + 16, 4):le_uint() == 0 and " (daemon default)" or "")
  link_challenge(tvb, pinfo, tree, o)
  return o + 20, "cookie 0x" .. tvb(o + 8, 8):le_uint64():tohex() .. ", lease " .. tvb(o + 16, 4):le_uint() .. " ms"
end

local function dissect_subscribed(tvb, tree, o, len)
  if len < 16 then return truncated(tree, "Subscribed body is 16 bytes (24 since 1.2)") end
  tree:add_le(f.nonce, tvb(o, 8))
  tree:add_le(f.lease_ms, tvb(o + 8, 4))
  tree:add_le(f.subscribers, tvb(o + 12, 2))
  tree:add_le(f.max_subscribers, tvb(o + 14, 2))
  local info = "lease " .. tvb(o + 8, 4):le_uint() .. " ms, " .. u16(tvb, o + 12) .. "/" .. u16(tvb, o + 14) ..
      " subscribers"
  -- A 1.0/1.1 body ends at 16 (the reader takes session 0); a cut 1.2 one is shown as trailer.
  if len < 24 then return o + 16, info end
  tree:add_le(f.session, tvb(o + 16, 8))
  local session = tvb(o + 16, 8):le_uint64()
  if session ~= UInt64(0) then info = info .. ", session " .. tostring(session) end
  return o + 24, info
end

local function dissect_refused(tvb, tree, o, len)
  if len < 12 then return truncated(tree, "Refused body is 12 bytes") end
  tree:add_le(f.nonce, tvb(o, 8))
  tree:add_le(f.reason, tvb(o + 8, 2))
  tree:add_le(f.max_subscribers, tvb(o + 10, 2))
  return o + 12, refuse_reasons[u16(tvb, o + 8)] or ("reason " .. u16(tvb, o + 8))
end

local function dissect_unsubscribe(tvb, pinfo, tree, o, len)
  if len < 16 then return truncated(tree, "Unsubscribe body is 16 bytes") end
  tree:add_le(f.nonce, tvb(o, 8))
  tree:add_le(f.cookie, tvb(o + 8, 8))
  link_challenge(tvb, pinfo, tree, o)
  return o + 16, ""
end

local function add_vector(tree, tvb, o, parent, fx, fy, fz)
  local x, y, z = tvb(o, 4):le_float(), tvb(o + 4, 4):le_float(), tvb(o + 8, 4):le_float()
  local t = tree:add(parent, tvb(o, 12))
  t:append_text(string.format(": (%.6f, %.6f, %.6f)", x, y, z))
  t:add_le(fx, tvb(o, 4))
  t:add_le(fy, tvb(o + 4, 4))
  t:add_le(fz, tvb(o + 8, 4))
  return t, x, y, z
end

-- `count` records of `rsize` bytes from `o`; returns the list of signal IDs (for the Info column).
local function dissect_targets(tvb, tree, o, count, rsize, first_index)
  local ids = {}
  for i = 0, count - 1 do
    local r = o + i * rsize
    local signal, target = tvb(r + 4, 2):le_int(), tvb(r + 6, 2):le_int()
    local t = tree:add(f.target, tvb(r, rsize))
    t:append_text(string.format(" %d: track %d, signal %s, drone %s, (%.2f, %.2f) px", first_index + i,
      tvb(r, 4):le_uint(), signal >= 0 and signal or "?", target >= 0 and target or "?",
      tvb(r + 12, 4):le_float(), tvb(r + 16, 4):le_float()))
    t:add_le(f.t_track, tvb(r, 4))
    t:add_le(f.t_signal, tvb(r + 4, 2))
    t:add_le(f.t_target, tvb(r + 6, 2))
    t:add_le(f.t_confidence, tvb(r + 8, 4))
    t:add_le(f.t_x, tvb(r + 12, 4))
    t:add_le(f.t_y, tvb(r + 16, 4))
    add_vector(t, tvb, r + 20, f.t_bearing_camera, f.t_bcx, f.t_bcy, f.t_bcz)
    local _, bx, by, bz = add_vector(t, tvb, r + 32, f.t_bearing_body, f.t_bbx, f.t_bby, f.t_bbz)
    -- What an operator reads (as uvdar-listen's table shows it).
    t:add(f.t_azimuth, tvb(r + 32, 12), math.deg(atan2(by, bx))):set_generated()
    t:add(f.t_elevation, tvb(r + 32, 12), math.deg(math.asin(math.max(-1, math.min(1, bz))))):set_generated()
    t:add_le(f.t_peak, tvb(r + 44, 2))
    local flags = t:add_le(f.t_flags, tvb(r + 46, 2))
    flags:add_le(f.t_predicted, tvb(r + 46, 2))
    t:add_le(f.t_age, tvb(r + 48, 4))
    unknown_tail(t, tvb, r + 52, rsize - 52, f.t_extra)
    if signal >= 0 then ids[#ids + 1] = tostring(signal) end
  end
  return ids
end

-- The 6 floats of a covariance's upper triangle, as text.
local function covariance_text(tvb, o)
  local v = {}
  for i = 0, 5 do v[#v + 1] = string.format("%.6g", tvb(o + 4 * i, 4):le_float()) end
  return table.concat(v, " ")
end

-- The drones block's body (after its 4-byte header) at `o`, `len` bytes; returns a list of
-- "id (distance m)" for the Info column, or nil if it does not add up.
local function dissect_drones(tvb, tree, o, len)
  if len < 8 then
    tree:add_proto_expert_info(e.bad_block, "Drones block shorter than its 8-byte header")
    return nil
  end
  local hsize, rsize, count, total = u16(tvb, o), u16(tvb, o + 2), u16(tvb, o + 4), u16(tvb, o + 6)
  tree:add_le(f.dr_header_size, tvb(o, 2))
  tree:add_le(f.dr_record_size, tvb(o + 2, 2))
  tree:add_le(f.dr_in_part, tvb(o + 4, 2))
  tree:add_le(f.dr_total, tvb(o + 6, 2))
  if hsize < 8 or rsize < 88 or count > total or hsize > len or count * rsize > len - hsize then
    tree:add_proto_expert_info(e.bad_block, string.format("Drones header %d, record %d, %d of %d drones in %d bytes",
      hsize, rsize, count, total, len))
    return nil
  end
  unknown_tail(tree, tvb, o + 8, hsize - 8, f.b_unknown)
  local shown = {}
  for i = 0, count - 1 do
    local r = o + hsize + i * rsize
    local target, dflags = tvb(r, 2):le_int(), u16(tvb, r + 2)
    local px, py, pz = tvb(r + 20, 4):le_float(), tvb(r + 24, 4):le_float(), tvb(r + 28, 4):le_float()
    local distance = math.sqrt(px * px + py * py + pz * pz)
    local known = dflags % 2 == 1
    local heading = tvb(r + 80, 4):le_float()
    local t = tree:add(f.drone, tvb(r, rsize))
    t:append_text(string.format(" %d: drone %d, %.2f m, heading %s", i, target, distance,
      known and string.format("%.1f deg", math.deg(heading)) or "unknown"))
    t:add_le(f.d_target, tvb(r, 2))
    local fl = t:add_le(f.d_flags, tvb(r + 2, 2))
    fl:add_le(f.d_heading_known, tvb(r + 2, 2))
    fl:add_le(f.d_measured, tvb(r + 2, 2))
    fl:add_le(f.d_single_led, tvb(r + 2, 2))
    t:add_le(f.d_leds, tvb(r + 4, 2))
    t:add(f.d_led_count, tvb(r + 6, 1))
    t:add(f.d_reserved, tvb(r + 7, 1))
    add_vector(t, tvb, r + 8, f.d_pos_camera, f.d_pcx, f.d_pcy, f.d_pcz)
    add_vector(t, tvb, r + 20, f.d_pos_body, f.d_pbx, f.d_pby, f.d_pbz)
    t:add(f.d_distance, tvb(r + 20, 12), distance):set_generated()
    t:add(f.d_cov_camera, tvb(r + 32, 24)):append_text(" (" .. covariance_text(tvb, r + 32) .. ")")
    t:add(f.d_cov_body, tvb(r + 56, 24)):append_text(" (" .. covariance_text(tvb, r + 56) .. ")")
    t:add_le(f.d_heading, tvb(r + 80, 4))
    t:add_le(f.d_heading_sigma, tvb(r + 84, 4))
    if known then t:add(f.d_heading_deg, tvb(r + 80, 4), math.deg(heading)):set_generated() end
    unknown_tail(t, tvb, r + 88, rsize - 88, f.d_extra)
    shown[#shown + 1] = string.format("%d (%.1f m)", target, distance)
  end
  return shown
end

-- The messages block's body (after its 4-byte header) at `o`, `len` bytes; returns a list of
-- "sender: what" for the Info column, or nil if it does not add up (as the client rejects it).
local function dissect_messages(tvb, tree, o, len)
  if len < 12 then
    tree:add_proto_expert_info(e.bad_block, "Messages block shorter than its 12-byte header")
    return nil
  end
  local hsize, rsize, count, total = u16(tvb, o), u16(tvb, o + 2), u16(tvb, o + 4), u16(tvb, o + 6)
  tree:add_le(f.ms_header_size, tvb(o, 2))
  tree:add_le(f.ms_record_size, tvb(o + 2, 2))
  tree:add_le(f.ms_in_part, tvb(o + 4, 2))
  tree:add_le(f.ms_total, tvb(o + 6, 2))
  tree:add_le(f.ms_dropped, tvb(o + 8, 2))
  tree:add_le(f.ms_reserved, tvb(o + 10, 2))
  if hsize < 12 or rsize < 36 or count > total or hsize > len or count * rsize > len - hsize then
    tree:add_proto_expert_info(e.bad_block, string.format("Messages header %d, record %d, %d of %d messages in %d bytes",
      hsize, rsize, count, total, len))
    return nil
  end
  unknown_tail(tree, tvb, o + 12, hsize - 12, f.b_unknown)
  local shown = {}
  for i = 0, count - 1 do
    local r = o + hsize + i * rsize
    local framing, sender, kind = tvb(r, 1):uint(), u16(tvb, r + 4), tvb(r + 7, 1):uint()
    local length = tvb(r + 21, 1):uint()
    if length > 8 then
      tree:add_proto_expert_info(e.bad_block, string.format("Message %d: %d payload bytes (8 at most)", i, length))
      return nil
    end
    local t = tree:add(f.message, tvb(r, rsize))
    local what
    if framing == 1 then
      what = string.format("ours, type %d, %d bytes", tvb(r + 20, 1):uint(), length)
    elseif framing == 0 then
      what = "UVDAR " .. (({ [0] = "status", [1] = "one payload", [2] = "two payloads" })[kind] or "kind " .. kind)
    else
      what = "framing " .. framing
    end
    t:append_text(string.format(" %d: sender %d, %s", i, sender, what))
    t:add(f.m_framing, tvb(r, 1))
    local fl = t:add(f.m_flags, tvb(r + 1, 1))
    fl:add(f.m_crc_checked, tvb(r + 1, 1))
    fl:add(f.m_parity_checked, tvb(r + 1, 1))
    t:add_le(f.m_target, tvb(r + 2, 2))
    t:add_le(f.m_sender, tvb(r + 4, 2))
    t:add(f.m_leds, tvb(r + 6, 1))
    t:add(f.m_kind, tvb(r + 7, 1))
    t:add_le(f.m_track, tvb(r + 8, 4))
    t:add_le(f.m_x, tvb(r + 12, 4))
    t:add_le(f.m_y, tvb(r + 16, 4))
    t:add(f.m_type, tvb(r + 20, 1))
    t:add(f.m_length, tvb(r + 21, 1))
    t:add(f.m_enable, tvb(r + 22, 1))
    t:add(f.m_angle, tvb(r + 23, 1))
    t:add(f.m_value, tvb(r + 24, 1))
    t:add(f.m_azimuth, tvb(r + 25, 1))
    t:add(f.m_velocity, tvb(r + 26, 1))
    t:add(f.m_reserved, tvb(r + 27, 1))
    if length > 0 then t:add(f.m_payload, tvb(r + 28, length)) end
    unknown_tail(t, tvb, r + 36, rsize - 36, f.m_extra)
    shown[#shown + 1] = string.format("%d: %s", sender, what)
  end
  return shown
end

-- The blocks from `o` to `stop` (1.3): returns the offset after the last one and the drones
-- and messages for the Info column; the offset is nil where a block does not fit.
local function dissect_blocks(tvb, tree, o, stop, minor)
  local drones, messages = {}, {}
  while o < stop do
    if stop - o < 4 then
      local zero = true
      for i = o, stop - 1 do zero = zero and tvb(i, 1):uint() == 0 end
      if zero then
        tree:add(f.b_padding, tvb(o, stop - o))
        return stop, drones, messages
      end
      tree:add_proto_expert_info(e.bad_block, string.format("%d bytes after the last block", stop - o))
      return nil, drones, messages
    end
    local btype, bsize = u16(tvb, o), u16(tvb, o + 2)
    if btype == 0 then
      tree:add(f.b_padding, tvb(o, stop - o))
      return stop, drones, messages
    end
    if bsize < 4 or bsize > stop - o then
      local b = tree:add(f.block, tvb(o, stop - o))
      b:add_le(f.b_type, tvb(o, 2))
      b:add_le(f.b_size, tvb(o + 2, 2))
      b:add_proto_expert_info(e.bad_block, string.format("Block of %d bytes, %d left in the body", bsize, stop - o))
      return nil, drones, messages
    end
    local b = tree:add(f.block, tvb(o, bsize))
    b:add_le(f.b_type, tvb(o, 2))
    b:add_le(f.b_size, tvb(o + 2, 2))
    if btype == 1 then
      b:append_text(": drones")
      local shown = dissect_drones(tvb, b, o + 4, bsize - 4)
      if not shown then return nil, drones, messages end
      for _, d in ipairs(shown) do drones[#drones + 1] = d end
    elseif btype == 2 and minor >= 4 then -- before 1.4 type 2 meant nothing
      b:append_text(": messages")
      local shown = dissect_messages(tvb, b, o + 4, bsize - 4)
      if not shown then return nil, drones, messages end
      for _, m in ipairs(shown) do messages[#messages + 1] = m end
    else
      b:append_text(string.format(": type %d", btype))
      unknown_tail(b, tvb, o + 4, bsize - 4, f.b_unknown)
    end
    o = o + bsize
  end
  return o, drones, messages
end

-- A split frame's parts are collected on the first pass; the part completing the frame
-- shows every target, from a reassembled buffer of all parts' records.
local function collect_part(tvb, pinfo, o, h)
  local key = stream_key(pinfo) .. "/" .. h.camera .. "/" .. tostring(h.trigger_seq)
  local p = state.pending[key]
  if not p then
    p = { count = h.part_count, parts = {}, have = 0 }
    state.pending[key] = p
  end
  if p.count ~= h.part_count or p.parts[h.part_index] then return end -- inconsistent or duplicate
  p.parts[h.part_index] = {
    frame = pinfo.number, records = tvb(o, h.targets * h.record_size):bytes(), targets = h.targets,
    record_size = h.record_size,
  }
  p.have = p.have + 1
  if p.have < p.count then return end
  state.pending[key] = nil
  state.reassembled[pinfo.number] = p
  for i = 0, p.count - 1 do state.reassembled_in[p.parts[i].frame] = pinfo.number end
end

local function show_reassembled(pinfo, tree, p, total)
  local all = ByteArray.new()
  for i = 0, p.count - 1 do all:append(p.parts[i].records) end
  local rtvb = all:len() > 0 and all:tvb("Reassembled frame report") or nil
  local rt = rtvb and tree:add(f.reassembled, rtvb()) or tree:add(f.reassembled)
  local n = 0
  for i = 0, p.count - 1 do
    rt:add(f.r_part, p.parts[i].frame):set_generated()
    n = n + p.parts[i].targets
  end
  rt:add(f.r_targets, n):set_generated()
  rt:append_text(string.format(": %d parts, %d targets", p.count, n))
  local offset, ids = 0, {}
  for i = 0, p.count - 1 do
    local part = p.parts[i]
    for _, id in ipairs(dissect_targets(rtvb, rt, offset, part.targets, part.record_size, #ids)) do
      ids[#ids + 1] = id
    end
    offset = offset + part.targets * part.record_size
  end
  return ids
end

local function dissect_frame_report(tvb, pinfo, tree, o, len, minor)
  if len < 56 then return truncated(tree, "FrameReport body header is 56 bytes in 1.0") end
  local body_header = u16(tvb, o)
  local h = {
    camera = u16(tvb, o + 2), part_index = tvb(o + 4, 1):uint(), part_count = tvb(o + 5, 1):uint(),
    targets = u16(tvb, o + 6), record_size = u16(tvb, o + 8), total = u16(tvb, o + 10),
    trigger_seq = tvb(o + 16, 8):le_uint64(),
  }
  tree:add_le(f.fr_body_header, tvb(o, 2))
  tree:add_le(f.fr_camera, tvb(o + 2, 2))
  tree:add(f.fr_part_index, tvb(o + 4, 1))
  tree:add(f.fr_part_count, tvb(o + 5, 1))
  tree:add_le(f.fr_targets_in_part, tvb(o + 6, 2))
  tree:add_le(f.fr_record_size, tvb(o + 8, 2))
  tree:add_le(f.fr_total_targets, tvb(o + 10, 2))
  local flags = tree:add_le(f.fr_flags, tvb(o + 12, 4))
  flags:add_le(f.fr_gap, tvb(o + 12, 4))
  tree:add_le(f.fr_trigger_seq, tvb(o + 16, 8))
  tree:add_le(f.fr_t_trigger_mono, tvb(o + 24, 8))
  local real = tvb(o + 32, 8):le_int64()
  tree:add_le(f.fr_t_trigger_real, tvb(o + 32, 8))
  tree:add(f.fr_t_trigger_abs, tvb(o + 32, 8),
    NSTime.new((real / 1000000000):tonumber(), (real % 1000000000):tonumber())):set_generated()
  tree:add_le(f.fr_t_delivered, tvb(o + 40, 8))
  tree:add_le(f.fr_t_sent, tvb(o + 48, 8))
  tree:add(f.fr_latency, tvb(o + 48, 8), (tvb(o + 48, 8):le_int64() - real):tonumber() / 1e6):set_generated()
  local info = string.format("camera %d, trigger %s, part %d/%d, %d of %d targets", h.camera,
    tostring(h.trigger_seq), h.part_index + 1, h.part_count, h.targets, h.total)
  if body_header < 56 or h.record_size < 52 then
    tree:add_proto_expert_info(e.bad_size)
    return nil, info
  end
  if body_header > len then return truncated(tree, "body header size " .. body_header), info end
  unknown_tail(tree, tvb, o + 56, body_header - 56, f.fr_body_extra)
  local records = o + body_header
  local need = h.targets * h.record_size
  local fit = math.min(h.targets, math.floor((len - body_header) / h.record_size))
  local ids = dissect_targets(tvb, tree, records, fit, h.record_size, 0)
  if fit < h.targets then
    return truncated(tree, string.format("%d of %d target records present", fit, h.targets)), info
  end
  -- What protocol::decode_frame_report rejects: shown, never put together with other parts.
  local consistent = h.part_count > 0 and h.part_index < h.part_count and h.targets <= h.total
  if not consistent then
    tree:add_proto_expert_info(e.inconsistent)
  elseif h.part_count > 1 and uvdar.prefs.reassemble then
    if not pinfo.visited then collect_part(tvb, pinfo, records, h) end
    local p = state.reassembled[pinfo.number]
    local done_in = state.reassembled_in[pinfo.number]
    if done_in then tree:add(f.reassembled_in, done_in):set_generated() end
    if p then
      ids = show_reassembled(pinfo, tree, p, h.total)
      info = info .. " [reassembled]"
    elseif not done_in and pinfo.visited then
      tree:add_proto_expert_info(e.incomplete)
    end
  end
  if #ids > 0 then info = info .. ", IDs " .. table.concat(ids, ",") end
  if minor < 3 then return records + need, info end -- before 1.3 nothing defined what follows the records
  local done, drones, messages = dissect_blocks(tvb, tree, records + need, o + len, minor)
  if #drones > 0 then info = info .. ", drones " .. table.concat(drones, ", ") end
  if #messages > 0 then info = info .. ", messages " .. table.concat(messages, "; ") end
  return done, info
end

local function dissect_camera_record(tvb, tree, r, rsize)
  local id, st = u16(tvb, r), tvb(r + 2, 1):uint()
  local t = tree:add(f.camera, tvb(r, rsize))
  t:append_text(string.format(" %d: %s, %.1f Hz", id, camera_states[st] or "?", tvb(r + 4, 4):le_float()))
  t:add_le(f.c_id, tvb(r, 2))
  t:add(f.c_state, tvb(r + 2, 1))
  t:add(f.c_reserved8, tvb(r + 3, 1))
  t:add_le(f.c_rate, tvb(r + 4, 4))
  local at = r + 8
  local lists = { camera_counters }
  if rsize >= 104 then lists[2] = camera_counters_v11 end
  for _, list in ipairs(lists) do
    for _, c in ipairs(list) do
      t:add_le(f["c_" .. c[1]], tvb(at, c[2]))
      at = at + c[2]
    end
  end
  -- A 1.0 record (80 bytes) ends here; a reader takes the 1.1 counters as 0 (not shown).
  -- A record between 80 and 104 bytes cannot come from a conforming sender: shown raw.
  unknown_tail(t, tvb, at, r + rsize - at, f.c_extra)
end

local function dissect_status(tvb, tree, o, len)
  if len < 24 then return truncated(tree, "Status body header is 24 bytes (32 since 1.2)") end
  local body_header, count, rsize = u16(tvb, o), u16(tvb, o + 2), u16(tvb, o + 4)
  tree:add_le(f.st_body_header, tvb(o, 2))
  tree:add_le(f.st_camera_count, tvb(o + 2, 2))
  tree:add_le(f.st_record_size, tvb(o + 4, 2))
  tree:add_le(f.subscribers, tvb(o + 6, 2))
  tree:add_le(f.max_subscribers, tvb(o + 8, 2))
  tree:add_le(f.st_reserved, tvb(o + 10, 2))
  tree:add_le(f.st_uptime, tvb(o + 12, 4))
  tree:add_le(f.st_malformed, tvb(o + 16, 8))
  local info = string.format("%d cameras, %d/%d subscribers, up %d s", count, u16(tvb, o + 6), u16(tvb, o + 8),
    tvb(o + 12, 4):le_uint())
  if body_header < 24 or rsize < 80 then
    tree:add_proto_expert_info(e.bad_size)
    return nil, info
  end
  if body_header > len then return truncated(tree, "body header size " .. body_header), info end
  local known = 24
  if body_header >= 32 then -- 1.2
    tree:add_le(f.st_auth_rejects, tvb(o + 24, 8))
    known = 32
  end
  unknown_tail(tree, tvb, o + known, body_header - known, f.st_body_extra)
  local fit = math.min(count, math.floor((len - body_header) / rsize))
  for i = 0, fit - 1 do dissect_camera_record(tvb, tree, o + body_header + i * rsize, rsize) end
  if fit < count then return truncated(tree, string.format("%d of %d camera records present", fit, count)), info end
  return o + body_header + count * rsize, info
end

local function dissect_end_of_stream(tvb, tree, o, len)
  if len < 24 then return truncated(tree, "EndOfStream body is 24 bytes") end
  tree:add_le(f.eos_camera, tvb(o, 2))
  tree:add(f.eos_reserved, tvb(o + 2, 6))
  tree:add_le(f.eos_last_seq, tvb(o + 8, 8))
  tree:add_le(f.eos_frames, tvb(o + 16, 8))
  return o + 24, string.format("camera %d, last trigger %s, %s frames", u16(tvb, o), tostring(tvb(o + 8, 8):le_uint64()),
    tostring(tvb(o + 16, 8):le_uint64()))
end

-- Streamed datagrams carry the subscriber's own counter: a gap is loss (before the capture
-- point, or in the capture itself).
local function track_sequence(tvb, pinfo, tree)
  if not pinfo.visited then
    local key = stream_key(pinfo)
    local seq = tvb(12, 4):le_uint()
    local want = state.next_seq[key]
    if want and seq > want then state.lost[pinfo.number] = seq - want end
    state.next_seq[key] = seq + 1
  end
  local lost = state.lost[pinfo.number]
  if lost then tree:add(f.lost, lost):set_generated():add_proto_expert_info(e.lost, lost .. " datagrams lost before this one") end
end

local function looks_like_uvdar(tvb)
  return tvb:len() >= HEADER_SIZE and tvb(0, 4):le_uint() == MAGIC and tvb(4, 1):uint() == 1 and
      u16(tvb, 10) >= HEADER_SIZE
end

function uvdar.dissector(tvb, pinfo, tree)
  local captured = tvb:len()
  if captured < HEADER_SIZE or tvb(0, 4):le_uint() ~= MAGIC then return 0 end
  pinfo.cols.protocol = "UVDAR"
  local length, header_length, type = u16(tvb, 8), u16(tvb, 10), tvb(6, 1):uint()
  local major, minor = tvb(4, 1):uint(), tvb(5, 1):uint()
  local name = message_types[type] or ("type " .. type)
  local root = tree:add(uvdar, tvb(), string.format("UVDAR protocol v%d.%d, %s", major, minor, name))
  root:add_le(f.magic, tvb(0, 4))
  root:add(f.major, tvb(4, 1))
  root:add(f.minor, tvb(5, 1))
  root:add(f.type, tvb(6, 1))
  local flags = root:add(f.flags, tvb(7, 1))
  flags:add(f.more_parts, tvb(7, 1))
  flags:add(f.authenticated, tvb(7, 1))
  local sealed = math.floor(tvb(7, 1):uint() / FLAG_AUTHENTICATED) % 2 == 1 -- no bit library needed
  local len_item = root:add_le(f.length, tvb(8, 2))
  root:add_le(f.header_length, tvb(10, 2))
  root:add_le(f.sequence, tvb(12, 4))
  pinfo.cols.info = name
  if major ~= 1 then
    root:add_proto_expert_info(e.unknown_type, "Major version " .. major .. ": not dissected (a v1 receiver drops it)")
    return captured
  end
  if captured > 1200 then root:add_proto_expert_info(e.too_large) end
  -- The datagram is what its length field says; beyond that (or the captured bytes) nothing
  -- is read as a field.
  local dgram = length
  if length ~= captured then
    len_item:add_proto_expert_info(e.length, string.format("Length field %d, datagram %d bytes", length, captured))
    dgram = math.min(length, captured)
  end
  -- The body ends where the authentication trailer (if any) starts.
  local body_end, auth_from = dgram, nil
  if sealed and header_length >= HEADER_SIZE and header_length <= dgram then
    if dgram - header_length < AUTH_TRAILER_SIZE then
      flags:add_proto_expert_info(e.short_auth)
    else
      auth_from = dgram - AUTH_TRAILER_SIZE
      body_end = auth_from
    end
  end
  local trailer_from = body_end
  if header_length < HEADER_SIZE or header_length > dgram then
    root:add_proto_expert_info(e.truncated, "Header length " .. header_length .. " outside the datagram")
  else
    unknown_tail(root, tvb, HEADER_SIZE, header_length - HEADER_SIZE, f.header_extra)
    if type >= 16 then track_sequence(tvb, pinfo, root) end
    local o, len = header_length, body_end - header_length
    local done, info
    if type == 1 then done, info = dissect_subscribe(tvb, root, o, len)
    elseif type == 2 then done, info = dissect_challenge(tvb, pinfo, root, o, len)
    elseif type == 3 then done, info = dissect_confirm(tvb, pinfo, root, o, len)
    elseif type == 4 then done, info = dissect_subscribed(tvb, root, o, len)
    elseif type == 5 then done, info = dissect_refused(tvb, root, o, len)
    elseif type == 6 then done, info = dissect_unsubscribe(tvb, pinfo, root, o, len)
    elseif type == 16 then done, info = dissect_frame_report(tvb, pinfo, root, o, len, minor)
    elseif type == 17 then done, info = dissect_status(tvb, root, o, len)
    elseif type == 18 then done, info = dissect_end_of_stream(tvb, root, o, len)
    else
      root:add_proto_expert_info(e.unknown_type)
      done = o
    end
    if info and info ~= "" then pinfo.cols.info = name .. ": " .. info end
    if done then trailer_from = done end
  end
  -- Whatever follows the last block: a newer minor's fields of a fixed-size body, or bytes
  -- outside the length field; around the authentication trailer if there is one.
  local function unparsed(from, to)
    if from < to then
      root:add(f.trailer, tvb(from, to - from)):add_proto_expert_info(e.trailer,
        string.format("Unparsed trailer: %d bytes", to - from))
    end
  end
  if auth_from then
    unparsed(trailer_from, auth_from)
    local a = root:add(f.auth, tvb(auth_from, AUTH_TRAILER_SIZE))
    local key_id, session = tvb(auth_from, 4):le_uint(), tvb(auth_from + 4, 8):le_uint64()
    a:append_text(string.format(": key id 0x%08x, session %s", key_id, tostring(session)))
    a:add_le(f.auth_key_id, tvb(auth_from, 4))
    a:add_le(f.auth_session, tvb(auth_from + 4, 8))
    a:add(f.auth_tag, tvb(auth_from + 12, 32))
    root:append_text(", sealed")
    pinfo.cols.info:append(string.format(" [sealed, key 0x%08x]", key_id))
    unparsed(dgram, captured)
  else
    unparsed(trailer_from, captured)
  end
  return captured
end

local function heuristic(tvb, pinfo, tree)
  if not looks_like_uvdar(tvb) then return false end
  uvdar.dissector(tvb, pinfo, tree)
  return true
end
uvdar:register_heuristic("udp", heuristic)

local registered_port = DEFAULT_PORT
DissectorTable.get("udp.port"):add(registered_port, uvdar)
function uvdar.prefs_changed()
  if uvdar.prefs.port ~= registered_port then
    DissectorTable.get("udp.port"):remove(registered_port, uvdar)
    registered_port = uvdar.prefs.port
    if registered_port ~= 0 then DissectorTable.get("udp.port"):add(registered_port, uvdar) end
  end
end
