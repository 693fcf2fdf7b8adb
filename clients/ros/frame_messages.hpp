#pragma once
// A daemon frame report as the ROS messages the bridge publishes. The messages are filled
// in place: the bridge keeps one of each per camera, so their vectors keep their capacity.
#include <cstdint>

#include <ros/time.h>

#include "clients/ros/bridge_params.hpp"
#include "clients/ros/ros_messages.hpp"
#include "protocol/client.hpp"

namespace uvdar::ros_bridge {

// UVDAR's blink processor writes this value for a blinker whose sequence is not (yet)
// matched; its pose calculator ignores values below 0.
inline constexpr double kUvdarUnmatchedValue = -2.0;

// The trigger edge's CLOCK_REALTIME stamp (the sent stamp if a sender left it 0).
ros::Time frame_stamp(const protocol::FrameReportHeader& h);

// UVDAR's blinkers_seen message: one point per tracked LED at its latest image position,
// value = the signal ID (kUvdarUnmatchedValue until decoded).
void fill_blinkers_seen(const protocol::FrameReport& report, const CameraTopics& camera,
                        BlinkersSeenMsg& out);

// Our richer message: every field the daemon reports per target, with both bearings.
void fill_neighbour_bearings(const protocol::FrameReport& report, const CameraTopics& camera,
                             const std::string& body_frame_id, NeighbourBearingsMsg& out);

// One decoded message in UVDAR-COM's received-message layout (uvdar_core/RecMsg, as UVDAR's
// legacy receiver fills it; docs/com.md): UVDAR's status: heading = 22.5 deg x the angle
// code, msg_type = the enable flag; one payload: msg_type, payload [value]; two payloads:
// msg_type 0, payload [22.5 deg x azimuth, 0.1 x velocity]; pl_carrying for the payload
// kinds. Ours: uav_id = the 16-bit sender, msg_type = its type, payload = its bytes.
void fill_received_message(const protocol::MessageRecord& m, ReceivedMessageMsg& out);

}  // namespace uvdar::ros_bridge
