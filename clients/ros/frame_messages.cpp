#include "clients/ros/frame_messages.hpp"

#include <cmath>

namespace uvdar::ros_bridge {
namespace {

NeighbourBearingsMsg::_neighbours_type::value_type::_bearing_camera_type vector3(const std::array<float, 3>& v) {
  NeighbourBearingsMsg::_neighbours_type::value_type::_bearing_camera_type out;
  out.x = v[0];
  out.y = v[1];
  out.z = v[2];
  return out;
}

}  // namespace

ros::Time frame_stamp(const protocol::FrameReportHeader& h) {
  const std::int64_t ns = h.t_trigger_real_ns > 0 ? h.t_trigger_real_ns : h.t_sent_real_ns;
  ros::Time t;
  t.fromNSec(static_cast<std::uint64_t>(ns > 0 ? ns : 0));
  return t;
}

void fill_blinkers_seen(const protocol::FrameReport& report, const CameraTopics& camera,
                        BlinkersSeenMsg& out) {
  out.stamp = frame_stamp(report.header);
  out.image_width = camera.image_width;
  out.image_height = camera.image_height;
  out.points.resize(report.targets.size());
  for (std::size_t i = 0; i < report.targets.size(); ++i) {
    const protocol::TargetRecord& t = report.targets[i];
    auto& p = out.points[i];
    p.x = t.x;
    p.y = t.y;
    p.value = t.signal_id >= 0 ? static_cast<double>(t.signal_id) : kUvdarUnmatchedValue;
  }
}

void fill_neighbour_bearings(const protocol::FrameReport& report, const CameraTopics& camera,
                             const std::string& body_frame_id, NeighbourBearingsMsg& out) {
  const protocol::FrameReportHeader& h = report.header;
  out.header.stamp = frame_stamp(h);
  out.header.frame_id = camera.frame_id.c_str();
  out.body_frame_id = body_frame_id.c_str();
  out.camera_id = h.camera_id;
  out.trigger_seq = h.trigger_seq;
  out.gap_before = (h.flags & protocol::kFrameGapBefore) != 0;
  out.neighbours.resize(report.targets.size());
  for (std::size_t i = 0; i < report.targets.size(); ++i) {
    const protocol::TargetRecord& t = report.targets[i];
    auto& n = out.neighbours[i];
    n.track_id = t.track_id;
    n.signal_id = t.signal_id;
    n.target_id = t.target_id;
    n.confidence = t.confidence;
    n.x = t.x;
    n.y = t.y;
    n.bearing_camera = vector3(t.bearing_camera);
    n.bearing_body = vector3(t.bearing_body);
    n.peak = t.peak;
    n.predicted = (t.flags & protocol::kTargetPredicted) != 0;
    n.age_frames = t.age_frames;
  }
}

bool fill_measured_poses(const protocol::FrameReport& report, const std::string& body_frame_id,
                         MeasuredPosesMsg& out) {
  out.header.stamp = frame_stamp(report.header);
  out.header.frame_id = body_frame_id.c_str();
  out.poses.resize(report.drones.size());
  std::size_t n = 0;
  for (const protocol::DroneRecord& d : report.drones) {
    // The id is unsigned in the message; a drone record always has a decoded target, so a
    // negative one is a sender's error: left out rather than published as 2^64 - 1.
    if (d.target_id < 0) continue;
    auto& p = out.poses[n++];
    p.id = static_cast<std::uint64_t>(d.target_id);
    p.pose.position.x = d.position_body[0];
    p.pose.position.y = d.position_body[1];
    p.pose.position.z = d.position_body[2];
    // The heading is the yaw about the common up axis (z of the body frame, FLU).
    const bool heading_known = (d.flags & protocol::kDroneHeadingKnown) != 0;
    const double yaw = heading_known ? double(d.heading_rad) : 0.0;
    p.pose.orientation.x = 0;
    p.pose.orientation.y = 0;
    p.pose.orientation.z = std::sin(yaw / 2);
    p.pose.orientation.w = std::cos(yaw / 2);
    p.covariance.fill(0);
    for (std::size_t r = 0; r < 3; ++r)
      for (std::size_t c = 0; c < 3; ++c) p.covariance[6 * r + c] = d.covariance_body[3 * r + c];
    p.covariance[6 * 3 + 3] = kUnestimatedAngleVariance;  // roll
    p.covariance[6 * 4 + 4] = kUnestimatedAngleVariance;  // pitch
    p.covariance[6 * 5 + 5] = heading_known ? double(d.heading_sigma_rad) * double(d.heading_sigma_rad)
                                            : kUnestimatedAngleVariance;
  }
  out.poses.resize(n);
  return n > 0;
}

void fill_received_message(const protocol::MessageRecord& m, ReceivedMessageMsg& out) {
  out.uav_id = m.sender;
  out.heading = 0;
  out.msg_type = 0;
  out.pl_carrying = false;
  out.payload.clear();
  if (m.framing == protocol::MessageFraming::kOurs) {
    out.msg_type = m.type;
    out.pl_carrying = m.length > 0;
    for (std::size_t i = 0; i < m.length && i < m.payload.size(); ++i) out.payload.push_back(float(m.payload[i]));
    return;
  }
  switch (m.uvdar_kind) {
    case protocol::UvdarFrameKind::kStatus:
      out.heading = 22.5f * float(m.uvdar_angle_code);
      out.msg_type = m.uvdar_enable ? 1 : 0;
      break;
    case protocol::UvdarFrameKind::kOnePayload:
      out.pl_carrying = true;
      out.msg_type = m.type;
      out.payload.push_back(float(m.uvdar_value));
      break;
    case protocol::UvdarFrameKind::kTwoPayloads:
      out.pl_carrying = true;
      out.payload.push_back(22.5f * float(m.uvdar_azimuth));
      out.payload.push_back(0.1f * float(m.uvdar_velocity));
      break;
  }
}

}  // namespace uvdar::ros_bridge
