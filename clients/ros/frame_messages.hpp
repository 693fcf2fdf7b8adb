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

// The variance (rad^2) of an angle the daemon does not estimate: roll and pitch always (its
// estimator assumes level flight, docs/pose.md), the yaw when the heading is not known.
// (2 pi)^2: wider than any angle; UVDAR's filter (UVDARKalman) reads every orientation
// variance above (pi/3)^2 as "no knowledge" and lets it not move its state.
inline constexpr double kUnestimatedAngleVariance = 4.0 * 3.14159265358979323846 * 3.14159265358979323846;

// UVDAR's measuredPoses message from the frame's drones block: one pose per target, id =
// the target id, in the body frame (position_body, covariance_body), orientation the yaw
// quaternion of the heading (identity when it is not known). Covariance: 6x6 row-major, the
// position block the daemon's, then roll, pitch, yaw variances (kUnestimatedAngleVariance
// where not estimated, else the heading sigma squared), no cross terms (as UVDAR). Returns
// whether there is a pose: a frame without one is not published.
bool fill_measured_poses(const protocol::FrameReport& report, const std::string& body_frame_id,
                         MeasuredPosesMsg& out);

// One decoded message in UVDAR-COM's received-message layout (uvdar_core/RecMsg, as UVDAR's
// legacy receiver fills it; docs/com.md): UVDAR's status: heading = 22.5 deg x the angle
// code, msg_type = the enable flag; one payload: msg_type, payload [value]; two payloads:
// msg_type 0, payload [22.5 deg x azimuth, 0.1 x velocity]; pl_carrying for the payload
// kinds. Ours: uav_id = the 16-bit sender, msg_type = its type, payload = its bytes.
void fill_received_message(const protocol::MessageRecord& m, ReceivedMessageMsg& out);

}  // namespace uvdar::ros_bridge
