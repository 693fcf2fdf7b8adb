#pragma once
// What the bridge publishes where: the daemon to subscribe to, and per camera its topics,
// frame ids and image size. Read from the node's private ROS parameters; every default is
// UVDAR's (its three-sided launch files), so that its downstream nodes find their topics.
#include <cstdint>
#include <string>
#include <vector>

#include <ros/node_handle.h>

#include "protocol/client.hpp"

namespace uvdar::ros_bridge {

struct CameraTopics {
  std::uint16_t camera_id = 0;         // the daemon's camera id
  std::string name;                    // UVDAR's camera name: left, right, back
  std::string blinkers_seen_topic;     // uvdar_core/ImagePointsWithFloatStamped
  std::string estimated_framerate_topic;  // std_msgs/Float32
  std::string neighbour_bearings_topic;   // uvdar_rx/NeighbourBearings
  std::string frame_id;                // the camera's optical frame (NeighbourBearings)
  std::uint32_t image_width = 752;     // the protocol does not carry the image size
  std::uint32_t image_height = 480;
};

struct BridgeParams {
  protocol::ClientOptions client;
  std::string body_frame_id;           // the frame of bearing_body
  std::string received_messages_topic;  // uvdar_core/RecMsg, one per decoded message (UVDAR-COM's)
  std::string measured_poses_topic;     // mrs_msgs/PoseWithCovarianceArrayStamped (UVDAR's measuredPoses)
  std::vector<CameraTopics> cameras;
};

// The parameters, or an error that names the parameter and says what it must be.
struct BridgeParamsResult {
  BridgeParams params;
  std::string error;
};
BridgeParamsResult load_bridge_params(const ros::NodeHandle& private_nh);

}  // namespace uvdar::ros_bridge
