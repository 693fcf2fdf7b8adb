// uvdar_ros_bridge: subscribes to a uvdar-rx daemon and publishes, per camera, what UVDAR's
// blink processor publishes (blinkers_seen, estimated_framerate), so that UVDAR's pose
// calculator and filters run on it unchanged, plus uvdar_rx/NeighbourBearings with the
// daemon's bearings; and, as UVDAR's pose calculator, each neighbour's position
// (measuredPoses) from the daemon's own estimate. Parameters and topics: clients/ros/README.md.
#include <csignal>
#include <cstdio>
#include <set>
#include <sstream>
#include <variant>

#include <ros/ros.h>

#include "clients/ros/bridge_params.hpp"
#include "clients/ros/frame_messages.hpp"
#include "protocol/client.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void request_stop(int) { g_stop = 1; }

using namespace uvdar;

struct CameraOutput {
  ros_bridge::CameraTopics topics;
  ros::Publisher blinkers_seen;
  ros::Publisher estimated_framerate;
  ros::Publisher neighbour_bearings;
  float frame_rate_hz = 0;  // from the daemon's last status (0: not measured yet)
  ros_bridge::BlinkersSeenMsg blinkers_msg;
  ros_bridge::NeighbourBearingsMsg bearings_msg;
};

std::string_view refuse_reason(protocol::RefuseReason r) {
  switch (r) {
    case protocol::RefuseReason::kFull: return "its subscriber table is full (raise [network] max_subscribers)";
    case protocol::RefuseReason::kBadCookie: return "bad cookie (a retry follows)";
    case protocol::RefuseReason::kUnsupportedVersion: return "it speaks another protocol major version";
    case protocol::RefuseReason::kAuthRequired: return "it requires authentication (set ~key_file to the swarm key)";
  }
  return "unknown reason";
}

}  // namespace

int main(int argc, char** argv) {
  // Our own handlers, so that SIGTERM (systemd, the test) also unsubscribes from the daemon.
  ros::init(argc, argv, "uvdar_ros_bridge", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, request_stop);
  std::signal(SIGTERM, request_stop);
  ros::NodeHandle nh;
  ros::NodeHandle private_nh("~");

  ros_bridge::BridgeParamsResult loaded = ros_bridge::load_bridge_params(private_nh);
  if (!loaded.error.empty()) {
    ROS_FATAL("uvdar_ros_bridge: %s", loaded.error.c_str());
    return 2;
  }
  const ros_bridge::BridgeParams& params = loaded.params;

  std::vector<CameraOutput> cameras;
  for (const auto& c : params.cameras) {
    CameraOutput& out = cameras.emplace_back();
    out.topics = c;
    out.blinkers_seen = nh.advertise<ros_bridge::BlinkersSeenMsg>(c.blinkers_seen_topic, 10);
    out.estimated_framerate = nh.advertise<ros_bridge::FramerateMsg>(c.estimated_framerate_topic, 10);
    out.neighbour_bearings = nh.advertise<ros_bridge::NeighbourBearingsMsg>(c.neighbour_bearings_topic, 10);
    ROS_INFO("uvdar_ros_bridge: camera %u (%s) -> %s, %s, %s (frame %s)", c.camera_id, c.name.c_str(),
             out.blinkers_seen.getTopic().c_str(), out.estimated_framerate.getTopic().c_str(),
             out.neighbour_bearings.getTopic().c_str(), c.frame_id.c_str());
  }

  ros::Publisher received_messages = nh.advertise<ros_bridge::ReceivedMessageMsg>(params.received_messages_topic, 10);
  ros_bridge::ReceivedMessageMsg received_msg;
  ROS_INFO("uvdar_ros_bridge: messages (UVDAR-COM's and ours) -> %s", received_messages.getTopic().c_str());
  // One topic for all cameras, as UVDAR's: every camera's report carries the fused estimate.
  ros::Publisher measured_poses = nh.advertise<ros_bridge::MeasuredPosesMsg>(params.measured_poses_topic, 10);
  ros_bridge::MeasuredPosesMsg poses_msg;
  ROS_INFO("uvdar_ros_bridge: neighbour positions (frame %s) -> %s", params.body_frame_id.c_str(),
           measured_poses.getTopic().c_str());

  protocol::Client client(params.client);
  if (std::string err = client.open(); !err.empty()) {
    ROS_FATAL("uvdar_ros_bridge: cannot subscribe to %s:%u: %s", params.client.daemon_host.c_str(),
              params.client.daemon_port, err.c_str());
    return 1;
  }
  ROS_INFO("uvdar_ros_bridge: subscribing to the daemon at %s:%u", params.client.daemon_host.c_str(),
           params.client.daemon_port);

  std::set<std::uint16_t> unknown_cameras_warned;
  bool was_subscribed = false;
  const auto find_camera = [&](std::uint16_t id) -> CameraOutput* {
    for (auto& c : cameras)
      if (c.topics.camera_id == id) return &c;
    if (unknown_cameras_warned.insert(id).second)
      ROS_WARN("uvdar_ros_bridge: the daemon reports camera %u, which is not in ~camera_ids: its frames are not "
               "published (add it to ~camera_ids)", id);
    return nullptr;
  };

  while (!g_stop && ros::ok()) {
    auto event = client.poll(std::chrono::milliseconds(100));
    if (!event) continue;
    if (auto* r = std::get_if<protocol::FrameReport>(&*event)) {
      CameraOutput* cam = find_camera(r->header.camera_id);
      if (!cam) continue;
      ros_bridge::fill_blinkers_seen(*r, cam->topics, cam->blinkers_msg);
      cam->blinkers_seen.publish(cam->blinkers_msg);
      // As UVDAR's blink processor: one framerate per blinkers message, once it is known.
      if (cam->frame_rate_hz > 0) {
        ros_bridge::FramerateMsg rate;
        rate.data = cam->frame_rate_hz;
        cam->estimated_framerate.publish(rate);
      }
      ros_bridge::fill_neighbour_bearings(*r, cam->topics, params.body_frame_id, cam->bearings_msg);
      cam->neighbour_bearings.publish(cam->bearings_msg);
      if (ros_bridge::fill_measured_poses(*r, params.body_frame_id, poses_msg)) measured_poses.publish(poses_msg);
      for (const protocol::MessageRecord& m : r->messages) {
        ros_bridge::fill_received_message(m, received_msg);
        received_messages.publish(received_msg);
      }
    } else if (auto* s = std::get_if<protocol::StatusReport>(&*event)) {
      for (const auto& status : s->cameras)
        if (CameraOutput* cam = find_camera(status.camera_id)) cam->frame_rate_hz = status.frame_rate_hz;
    } else if (auto* sub = std::get_if<protocol::Subscribed>(&*event)) {
      if (!was_subscribed)
        ROS_INFO("uvdar_ros_bridge: subscribed (lease %u ms, %u of %u subscribers)", sub->lease_ms, sub->subscribers,
                 sub->max_subscribers);
      was_subscribed = true;
    } else if (auto* refused = std::get_if<protocol::Refused>(&*event)) {
      ROS_WARN("uvdar_ros_bridge: the daemon refused the subscription: %s",
               std::string(refuse_reason(refused->reason)).c_str());
    } else if (auto* eos = std::get_if<protocol::EndOfStream>(&*event)) {
      ROS_INFO("uvdar_ros_bridge: camera %u's replay ended after %llu frames", eos->camera_id,
               static_cast<unsigned long long>(eos->frames));
    }
  }
  const protocol::ClientStats& st = client.stats();
  ROS_INFO("uvdar_ros_bridge: stopping; %llu datagrams, %llu lost, %llu malformed, %llu incomplete frames",
           static_cast<unsigned long long>(st.datagrams), static_cast<unsigned long long>(st.lost_datagrams),
           static_cast<unsigned long long>(st.malformed), static_cast<unsigned long long>(st.incomplete_frames));
  client.unsubscribe();
  ros::shutdown();
  return 0;
}
