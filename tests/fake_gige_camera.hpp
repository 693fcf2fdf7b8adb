#pragma once
// GigE Vision cameras on loopback for the Aravis tests: the real arv-fake-gv-camera-0.8
// process (aravis-tools), or Aravis' fake GigE camera inside the test process with a fill
// callback that draws each frame. Both bind 127.0.0.1:3956, so tests using either run one
// at a time (ctest RESOURCE_LOCK gige_fake_camera).
#include <arv.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <string>
#include <thread>
#include <vector>

namespace uvdar::test {

// True when a GigE Vision camera answers on 127.0.0.1 (open and close it).
inline bool gige_camera_answers() {
  GError* err = nullptr;
  ArvCamera* c = arv_camera_new("127.0.0.1", &err);
  g_clear_error(&err);
  if (!c) return false;
  g_object_unref(c);
  return true;
}

class ExternalFakeGigECamera {
 public:
  // drop_per_1000: stream packets the fake drops (its -r option).
  explicit ExternalFakeGigECamera(int drop_per_1000 = 0) { start(drop_per_1000); }
  ~ExternalFakeGigECamera() { kill(); }
  bool start(int drop_per_1000 = 0) {
    pid_ = ::fork();
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      std::vector<std::string> args = {"arv-fake-gv-camera-0.8", "-i", "127.0.0.1"};
      if (drop_per_1000 > 0) args.insert(args.end(), {"-r", std::to_string(drop_per_1000)});
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execvp(argv[0], argv.data());
      std::_Exit(127);
    }
    for (int i = 0; i < 50; ++i) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return false;  // exited: not installed (127) or the port is taken
      }
      if (gige_camera_answers()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }
  void kill() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  [[nodiscard]] bool running() const { return pid_ > 0; }

 private:
  pid_t pid_ = -1;
};

// The in-process fake: `fill(data, width, height, frame_index)` draws every Mono8 frame.
class InProcessFakeGigECamera {
 public:
  using Fill = std::function<void(std::uint8_t* data, int width, int height, std::uint64_t frame_index)>;
  InProcessFakeGigECamera(const std::string& serial, Fill fill) : fill_(std::move(fill)) {
    gv_ = arv_gv_fake_camera_new("127.0.0.1", serial.c_str());
    if (!gv_ || !arv_gv_fake_camera_is_running(gv_)) return;
    ArvFakeCamera* fc = arv_gv_fake_camera_get_fake_camera(gv_);
    arv_fake_camera_set_fill_pattern(fc, &InProcessFakeGigECamera::on_fill, this);
    arv_fake_camera_set_trigger_frequency(fc, 1000);  // poll software triggers at 1 kHz
    running_ = true;
  }
  ~InProcessFakeGigECamera() {
    if (gv_) g_object_unref(gv_);
  }
  [[nodiscard]] bool running() const { return running_; }
  [[nodiscard]] std::uint64_t frames() const { return frames_.load(); }

 private:
  static void on_fill(ArvBuffer* buffer, void* self_ptr, guint32, guint32, ArvPixelFormat format) {
    auto* self = static_cast<InProcessFakeGigECamera*>(self_ptr);
    // The fake sizes every buffer from its payload (width x height x 1 for Mono8); the
    // size arv_buffer_get_data reports is the received size, still 0 while filling.
    std::size_t size = 0;
    auto* data = static_cast<std::uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &size)));
    const int w = arv_buffer_get_image_width(buffer), h = arv_buffer_get_image_height(buffer);
    if (format != ARV_PIXEL_FORMAT_MONO_8 || !data || w <= 0 || h <= 0) return;
    self->fill_(data, w, h, self->frames_.fetch_add(1));
  }
  ArvGvFakeCamera* gv_ = nullptr;
  Fill fill_;
  std::atomic<std::uint64_t> frames_{0};
  bool running_ = false;
};

}  // namespace uvdar::test
