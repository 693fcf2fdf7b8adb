#include "clients/ros/bridge_params.hpp"

#include "protocol/auth.hpp"

#include <cstdlib>
#include <limits>
#include <optional>

namespace uvdar::ros_bridge {
namespace {

// UVDAR's camera names, in the order of its three-sided launch files.
const std::vector<std::string> kUvdarCameraNames = {"left", "right", "back"};

class ParamReader {
 public:
  explicit ParamReader(const ros::NodeHandle& nh) : nh_(nh) {}

  // The parameter's value, the fallback when it is not set, or nullopt (and an error) when
  // it is set to something of another type.
  template <typename T>
  std::optional<T> get(const std::string& name, T fallback, const char* what) {
    if (!nh_.hasParam(name)) return fallback;
    T value{};
    if (nh_.getParam(name, value)) return value;
    fail(name, std::string("must be ") + what);
    return std::nullopt;
  }
  // A per-camera list: empty when not set, else exactly one entry per camera.
  std::vector<std::string> per_camera(const std::string& name, std::size_t cameras) {
    auto v = get<std::vector<std::string>>(name, {}, "a list of strings");
    if (!v) return {};
    if (!v->empty() && v->size() != cameras) {
      fail(name, "has " + std::to_string(v->size()) + " entries for " + std::to_string(cameras) +
                     " cameras: give one per camera (in the order of camera_ids), or none for the defaults");
      return {};
    }
    return *v;
  }
  void fail(const std::string& name, const std::string& why) {
    if (error_.empty()) error_ = "parameter " + nh_.resolveName(name) + " " + why;
  }
  [[nodiscard]] const std::string& error() const { return error_; }

 private:
  const ros::NodeHandle& nh_;
  std::string error_;
};

std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : fallback;
}

}  // namespace

BridgeParamsResult load_bridge_params(const ros::NodeHandle& nh) {
  BridgeParamsResult r;
  ParamReader p(nh);
  BridgeParams& out = r.params;

  out.client.daemon_host = p.get<std::string>("daemon_host", out.client.daemon_host, "a numeric IPv4 address").value_or("");
  const int port = p.get<int>("daemon_port", out.client.daemon_port, "an integer").value_or(0);
  if (port < 1 || port > 65535) p.fail("daemon_port", "must be a UDP port, 1..65535 (got " + std::to_string(port) + ")");
  out.client.daemon_port = static_cast<std::uint16_t>(port);
  const int lease = p.get<int>("lease_ms", static_cast<int>(out.client.lease_ms), "an integer").value_or(0);
  if (lease < 1000) p.fail("lease_ms", "must be at least 1000 (got " + std::to_string(lease) + ")");
  out.client.lease_ms = static_cast<std::uint32_t>(lease);
  // The swarm key, when the daemon authenticates its reports (docs/deployment.md).
  if (const std::string key_file = p.get<std::string>("key_file", "", "a path").value_or(""); !key_file.empty()) {
    protocol::AuthKey key;
    if (const std::string err = protocol::load_key_file(key_file, key); !err.empty()) p.fail("key_file", err);
    else out.client.key = key;
  }

  const std::string uav = p.get<std::string>("uav_name", env_or("UAV_NAME", "uav1"), "a string").value_or("");
  out.body_frame_id = p.get<std::string>("body_frame_id", uav + "/fcu", "a string").value_or("");
  // UVDAR-COM's topic, its spelling included, so that its subscribers find it.
  out.received_messages_topic =
      p.get<std::string>("received_messages_topic", "/" + uav + "/uvdar_communication/recieved_msgs", "a string")
          .value_or("");
  // Where UVDAR's launch files remap its pose calculator's ~measuredPoses, so that its
  // filter (measured_poses_topics) finds ours.
  out.measured_poses_topic =
      p.get<std::string>("measured_poses_topic", "/" + uav + "/uvdar/measuredPoses", "a string").value_or("");

  const auto ids = p.get<std::vector<int>>("camera_ids", {0, 1, 2}, "a list of integers").value_or(std::vector<int>{});
  if (ids.empty()) p.fail("camera_ids", "must list at least one of the daemon's camera ids");
  const std::size_t n = ids.size();
  const auto names = p.per_camera("camera_names", n);
  const auto blinkers = p.per_camera("blinkers_seen_topics", n);
  const auto framerates = p.per_camera("estimated_framerate_topics", n);
  const auto bearings = p.per_camera("neighbour_bearings_topics", n);
  const auto frames = p.per_camera("camera_frame_ids", n);
  const int width = p.get<int>("image_width", 752, "an integer").value_or(0);
  const int height = p.get<int>("image_height", 480, "an integer").value_or(0);
  if (width < 1) p.fail("image_width", "must be positive (pixels)");
  if (height < 1) p.fail("image_height", "must be positive (pixels)");

  for (std::size_t i = 0; i < n && p.error().empty(); ++i) {
    if (ids[i] < 0 || ids[i] > std::numeric_limits<std::uint16_t>::max()) {
      p.fail("camera_ids", "has " + std::to_string(ids[i]) + ": camera ids are 0..65535");
      break;
    }
    for (std::size_t j = 0; j < i; ++j)
      if (ids[j] == ids[i]) p.fail("camera_ids", "lists camera " + std::to_string(ids[i]) + " twice");
    CameraTopics c;
    c.camera_id = static_cast<std::uint16_t>(ids[i]);
    c.name = !names.empty()                ? names[i]
             : i < kUvdarCameraNames.size() ? kUvdarCameraNames[i]
                                            : "camera" + std::to_string(ids[i]);
    const std::string ns = "/" + uav + "/uvdar/";
    c.blinkers_seen_topic = blinkers.empty() ? ns + "blinkers_seen_" + c.name : blinkers[i];
    c.estimated_framerate_topic = framerates.empty() ? ns + "estimated_framerate_" + c.name : framerates[i];
    c.neighbour_bearings_topic = bearings.empty() ? ns + "neighbour_bearings_" + c.name : bearings[i];
    c.frame_id = frames.empty() ? uav + "/uvcam_" + c.name : frames[i];
    c.image_width = static_cast<std::uint32_t>(width);
    c.image_height = static_cast<std::uint32_t>(height);
    out.cameras.push_back(std::move(c));
  }
  r.error = p.error();
  return r;
}

}  // namespace uvdar::ros_bridge
