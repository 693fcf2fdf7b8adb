#pragma once
// Backends register by name; the daemon creates cameras and clocks from config through
// here and never names a backend type. Registration is explicit (register_*_backends()
// functions called from main) rather than static-initialiser magic that static libraries
// silently drop.
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "drivers/camera.hpp"
#include "drivers/trigger_clock.hpp"

namespace uvdar::drivers {

class BackendRegistry {
 public:
  using CameraFactory = std::function<std::unique_ptr<Camera>(const CameraSpec&, std::string& error)>;
  using ClockFactory = std::function<std::unique_ptr<TriggerClock>(const ClockSpec&, std::string& error)>;

  void add_camera(const std::string& name, std::string summary, CameraFactory f);
  void add_clock(const std::string& name, std::string summary, ClockFactory f);

  std::unique_ptr<Camera> create_camera(const CameraSpec& spec, std::string& error) const;
  std::unique_ptr<TriggerClock> create_clock(const ClockSpec& spec, std::string& error) const;

  [[nodiscard]] bool has_camera(const std::string& name) const { return cameras_.count(name) > 0; }
  [[nodiscard]] bool has_clock(const std::string& name) const { return clocks_.count(name) > 0; }
  // "name: summary" lines, for --list-devices and error messages.
  [[nodiscard]] std::vector<std::string> camera_backends() const;
  [[nodiscard]] std::vector<std::string> clock_backends() const;

 private:
  struct CameraEntry { std::string summary; CameraFactory make; };
  struct ClockEntry { std::string summary; ClockFactory make; };
  std::map<std::string, CameraEntry> cameras_;
  std::map<std::string, ClockEntry> clocks_;
};

// The backends in this folder: camera "replay" and "none", clock "none".
void register_builtin_backends(BackendRegistry& registry);

}  // namespace uvdar::drivers
