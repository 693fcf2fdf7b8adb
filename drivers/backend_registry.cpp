#include "drivers/backend_registry.hpp"

#include "drivers/none_backend.hpp"
#include "drivers/replay_camera.hpp"

namespace uvdar::drivers {

void BackendRegistry::add_camera(const std::string& name, std::string summary, CameraFactory f) {
  cameras_[name] = {std::move(summary), std::move(f)};
}
void BackendRegistry::add_clock(const std::string& name, std::string summary, ClockFactory f) {
  clocks_[name] = {std::move(summary), std::move(f)};
}

namespace {
template <typename Map>
std::string names(const Map& m) {
  std::string s;
  for (const auto& [name, entry] : m) s += (s.empty() ? "" : ", ") + name;
  return s;
}
}  // namespace

std::unique_ptr<Camera> BackendRegistry::create_camera(const CameraSpec& spec, std::string& error) const {
  const auto it = cameras_.find(spec.backend);
  if (it == cameras_.end()) {
    error = "unknown camera backend '" + spec.backend + "' (available: " + names(cameras_) + ")";
    return nullptr;
  }
  return it->second.make(spec, error);
}

std::unique_ptr<TriggerClock> BackendRegistry::create_clock(const ClockSpec& spec, std::string& error) const {
  const auto it = clocks_.find(spec.backend);
  if (it == clocks_.end()) {
    error = "unknown clock backend '" + spec.backend + "' (available: " + names(clocks_) + ")";
    return nullptr;
  }
  return it->second.make(spec, error);
}

std::vector<std::string> BackendRegistry::camera_backends() const {
  std::vector<std::string> out;
  for (const auto& [name, e] : cameras_) out.push_back(name + ": " + e.summary);
  return out;
}
std::vector<std::string> BackendRegistry::clock_backends() const {
  std::vector<std::string> out;
  for (const auto& [name, e] : clocks_) out.push_back(name + ": " + e.summary);
  return out;
}

void register_builtin_backends(BackendRegistry& r) {
  r.add_camera("replay", "plays a recording directory (frames.csv + PGM frames)",
               [](const CameraSpec& spec, std::string& error) -> std::unique_ptr<Camera> {
                 return make_replay_camera(spec, error);
               });
  r.add_camera("none", "no camera: the slot is configured but delivers nothing",
               [](const CameraSpec& spec, std::string&) -> std::unique_ptr<Camera> {
                 return std::make_unique<NoneCamera>(spec);
               });
  r.add_clock("none", "no trigger clock: the camera free-runs or paces itself",
              [](const ClockSpec&, std::string&) -> std::unique_ptr<TriggerClock> {
                return std::make_unique<NoneClock>();
              });
}

}  // namespace uvdar::drivers
