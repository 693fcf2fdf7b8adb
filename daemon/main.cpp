// uvdar-rx: the UVDAR optical-camera-communication receiver daemon.
#include <spdlog/async.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>

#include <utility>  // before Asio: Boost 1.74 uses std::exchange without including it

#include <boost/asio.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "daemon/capture_loop.hpp"
#include "daemon/config.hpp"
#include "daemon/pipeline_config.hpp"
#include "daemon/detector_freeze_hook.hpp"
#include "daemon/live_view.hpp"
#include "daemon/udp_server.hpp"
#include "drivers/aravis/aravis_camera.hpp"
#include "drivers/backend_registry.hpp"
#include "drivers/gpio/gpio_backend.hpp"
#include "drivers/gpio/gpiod_v1.hpp"
#include "drivers/usb/usb_devices.hpp"
#include "drivers/v4l2/v4l2_camera.hpp"
#include "drivers/recorder.hpp"
#include "fakes/fake_camera.hpp"
#include "pipeline/frame_limits.hpp"
#include "pipeline/static_detector.hpp"
#include "pipeline/thread_setup.hpp"
#include "protocol/auth.hpp"
#include "protocol/wire.hpp"

namespace {

using namespace uvdar;

constexpr const char* kUsage = R"(usage: uvdar-rx [options]

Receives UVDAR blink codes from the configured cameras, decodes LED IDs and bearings, and
streams them over UDP (protocol v1, docs/protocol.md) to subscribed clients.

options:
  --config FILE          configuration (TOML; see config/uvdar-rx.toml). Without it the
                         embedded default runs: a fake camera and clock watching two drones.
  --check-config         validate the configuration and exit (0 = usable, 2 = errors)
  --print-default-config print the embedded default configuration
  --list-devices         list camera and clock backends and the devices they can see
  --generate-key PATH    write a new random swarm key (64 hex digits, mode 0600) to PATH
                         for [auth] key_file; copy the same file to every drone
  --log-level LEVEL      override daemon.log_level (trace, debug, info, warn, error)
  --version              print the daemon and protocol versions
  --help                 this text
)";

struct Options {
  std::string config;
  std::string log_level;
  std::string generate_key;
  bool check = false, list = false, version = false, help = false, print_default = false;
};

bool parse_args(int argc, char** argv, Options& o, std::string& err) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string& out) {
      if (i + 1 >= argc) {
        err = a + " needs a value";
        return false;
      }
      out = argv[++i];
      return true;
    };
    if (a == "--config") { if (!value(o.config)) return false; }
    else if (a.rfind("--config=", 0) == 0) o.config = a.substr(9);
    else if (a == "--log-level") { if (!value(o.log_level)) return false; }
    else if (a == "--generate-key") { if (!value(o.generate_key)) return false; }
    else if (a == "--check-config") o.check = true;
    else if (a == "--list-devices") o.list = true;
    else if (a == "--version") o.version = true;
    else if (a == "--print-default-config") o.print_default = true;
    else if (a == "--help" || a == "-h") o.help = true;
    else {
      err = "unknown option '" + a + "' (see --help)";
      return false;
    }
  }
  return true;
}

std::shared_ptr<spdlog::logger> make_logger(const std::string& level) {
  // Asynchronous: a log call formats and enqueues; the write happens on the logger's own
  // thread, so no pipeline thread ever waits on stderr or journald.
  // Named, so that top -H, gdb and the allocation test tell it from the main thread.
  spdlog::init_thread_pool(8192, 1, [] { pipeline::name_this_thread("uvdar-log"); });
  auto sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  auto logger = std::make_shared<spdlog::async_logger>("uvdar-rx", sink, spdlog::thread_pool(),
                                                       spdlog::async_overflow_policy::overrun_oldest);
  // journald adds its own timestamps; a terminal wants them.
  logger->set_pattern(std::getenv("JOURNAL_STREAM") ? "<%^%l%$> %v" : "%H:%M:%S.%e %^%l%$ %v");
  logger->set_level(spdlog::level::from_str(level));
  logger->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(logger);
  return logger;
}

struct CameraRuntime {
  std::unique_ptr<drivers::Camera> camera;
  std::unique_ptr<drivers::TriggerClock> clock;
  std::unique_ptr<pipeline::CameraPipeline> pipeline;
  std::unique_ptr<drivers::Recorder> recorder;
  std::unique_ptr<drivers::gpio::TriggerOutput> output;
  std::unique_ptr<daemon::CaptureLoop> capture;
  std::unique_ptr<daemon::DetectorFreezeHook> freeze;  // test hook, see detector_freeze_hook.hpp
};

// The status line for sd_notify and the log, into `out`: it runs every second on the
// main (network) thread, so it reuses `cams` and formats on the stack, allocating nothing.
const char* format_status(const daemon::UdpServer& server, std::vector<protocol::CameraStatus>& cams, char* out,
                          std::size_t size) {
  server.camera_status(cams);
  std::size_t n = 0;
  auto append = [&](int written) {
    if (written > 0) n = std::min(size - 1, n + std::size_t(written));
  };
  for (const auto& c : cams) {
    const std::string_view state = protocol::to_string(c.state);
    append(std::snprintf(out + n, size - n,
                         "cam%u %.*s %.1f fps tracks %u drops %llu/%llu/%llu bad %llu missed %llu reopens %u; ",
                         c.camera_id, int(state.size()), state.data(), double(c.frame_rate_hz), c.active_tracks,
                         (unsigned long long)c.drops_capture, (unsigned long long)c.drops_detect,
                         (unsigned long long)c.drops_report, (unsigned long long)c.bad_frames,
                         (unsigned long long)c.missed_triggers, c.reopens));
  }
  append(std::snprintf(out + n, size - n, "%zu subscribers", server.subscribers()));
  if (server.authenticating())
    append(std::snprintf(out + n, size - n, ", auth rejects %llu", (unsigned long long)server.stats().auth_rejects()));
  return out;
}

// What every backend can see, and what is missing (permissions, absent devices), so an
// operator can fill in [[camera]] from it.
int list_devices(const drivers::BackendRegistry& registry) {
  std::cout << "camera backends:\n";
  for (const auto& b : registry.camera_backends()) std::cout << "  " << b << "\n";
  std::cout << "clock backends:\n";
  for (const auto& b : registry.clock_backends()) std::cout << "  " << b << "\n";
  std::cout << "aravis cameras (backend = \"aravis\", [camera.aravis] device = id, serial or address):\n";
  std::cout.flush();
  for (const auto& l : drivers::aravis::list_aravis_cameras()) std::cout << "  " << l << "\n";
  std::cout << "v4l2 devices (backend = \"v4l2\", [camera.v4l2] device):\n";
  auto io = drivers::v4l2::make_kernel_v4l2_io();
  for (const auto& l : drivers::v4l2::list_v4l2_devices(*io)) std::cout << "  " << l << "\n";
  std::cout << "usb cameras (Matrix Vision, USB3 Vision):\n";
  std::string usb_error;
  const auto usb = drivers::usb::find_usb_cameras(usb_error);
  for (const auto& u : usb) std::cout << "  " << u.describe() << "\n";
  if (!usb_error.empty()) std::cout << "  " << usb_error << "\n";
  else if (usb.empty()) std::cout << "  none on the bus\n";
  std::cout << "gpio chips (clock backend = \"gpio\", chip and line or line_name):\n";
  for (const auto& l : drivers::gpio::list_gpio_chips()) std::cout << "  " << l << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  std::string err;
  if (!parse_args(argc, argv, opt, err)) {
    std::cerr << "uvdar-rx: " << err << "\n";
    return 2;
  }
  if (opt.help) {
    std::cout << kUsage;
    return 0;
  }
  if (opt.version) {
    std::cout << "uvdar-rx " << UVDAR_VERSION << " (protocol " << int(protocol::kVersionMajor) << "."
              << int(protocol::kVersionMinor) << ", detector scan " << pipeline::simd_level() << ")\n";
    return 0;
  }
  if (!opt.generate_key.empty()) {
    if (const std::string e = protocol::generate_key_file(opt.generate_key); !e.empty()) {
      std::cerr << "uvdar-rx: " << e << "\n";
      return 1;
    }
    protocol::AuthKey key;
    if (const std::string e = protocol::load_key_file(opt.generate_key, key); !e.empty()) {
      std::cerr << "uvdar-rx: " << e << "\n";
      return 1;
    }
    char id[16];
    std::snprintf(id, sizeof id, "%08x", key.id);
    std::cout << opt.generate_key << ": new swarm key (key id " << id
              << "); set [auth] key_file to it and copy it to every drone and client\n";
    return 0;
  }
  if (opt.print_default) {
    std::cout << daemon::embedded_default_config();
    return 0;
  }
  drivers::BackendRegistry registry;
  drivers::register_builtin_backends(registry);
  fakes::register_fake_backends(registry);
  drivers::aravis::register_aravis_backend(registry);
  drivers::v4l2::register_v4l2_backend(registry);
  drivers::gpio::register_gpio_backend(registry);
  if (opt.list) return list_devices(registry);

  // The same validation for --check-config and start-up: backends known, files readable.
  daemon::ConfigResult loaded = daemon::load_config(opt.config, &registry);
  for (const auto& w : loaded.warnings) std::cerr << "warning: " << w << "\n";
  for (const auto& e : loaded.errors) std::cerr << "error: " << e << "\n";
  if (!loaded.ok()) {
    std::cerr << "uvdar-rx: the configuration has " << loaded.errors.size() << " error(s); nothing started\n";
    return 2;
  }
  daemon::DaemonConfig& cfg = loaded.config;
  const std::optional<double> freeze_after_s = daemon::freeze_detector_delay(err);
  if (!err.empty()) {
    std::cerr << "error: " << err << "\n";
    return 2;
  }
  if (opt.check) {
    std::cout << cfg.source << ": OK, " << cfg.cameras.size() << " camera(s), codes " << cfg.codes_source << " ("
              << cfg.codes.size() << " codes of length " << cfg.codes.length() << ")";
    if (cfg.network.auth_key) {
      char id[16];
      std::snprintf(id, sizeof id, "%08x", cfg.network.auth_key->id);
      std::cout << ", authentication on (key id " << id << ")";
    }
    std::cout << "\n";
    return 0;
  }
  if (!opt.log_level.empty()) cfg.log_level = opt.log_level;
  auto logger = make_logger(cfg.log_level);
  spdlog::info("uvdar-rx {} starting with {} ({} camera(s), codes: {}, detector scan: {})", UVDAR_VERSION, cfg.source,
               cfg.cameras.size(), cfg.codes_source, pipeline::simd_level());

  std::vector<CameraRuntime> cams;
  std::vector<daemon::CameraChannel> channels;
  for (daemon::CameraConfig& cc : cfg.cameras) {
    CameraRuntime rt;
    rt.camera = registry.create_camera(cc.spec, err);
    if (!rt.camera) {
      spdlog::critical("camera {}: {}", cc.spec.id, err);
      return 1;
    }
    drivers::CameraSettings settings = cc.spec.settings;
    const drivers::Validation v = rt.camera->validate(settings);
    const bool invalid = v.status == drivers::Validation::Status::kInvalid;
    for (const auto& note : v.notes)
      spdlog::log(invalid ? spdlog::level::critical : spdlog::level::warn, "camera {}: {}", cc.spec.id, note);
    if (v.status == drivers::Validation::Status::kInvalid) return 2;
    if (std::string e = rt.camera->configure(settings); !e.empty()) {
      spdlog::critical("camera {}: configure failed: {}", cc.spec.id, e);
      return 1;
    }
    // A device reports its own size: checked before the pipeline sizes its buffers from it.
    if (std::string e = pipeline::frame_size_error(rt.camera->width(), rt.camera->height()); !e.empty()) {
      spdlog::critical("camera {}: {} (the size the camera reports): set a smaller roi", cc.spec.id, e);
      return 2;
    }
    if (cc.clock.backend != "none" && rt.camera->wants_clock()) {
      rt.clock = registry.create_clock(cc.clock, err);
      if (!rt.clock) {
        spdlog::critical("camera {}: {}", cc.spec.id, err);
        return 2;
      }
    }
    if (!cc.model) {
      spdlog::critical("camera {}: no calibration", cc.spec.id);
      return 2;
    }
    if (cc.model->width() != rt.camera->width() || cc.model->height() != rt.camera->height())
      spdlog::warn("camera {}: frames are {}x{} but the calibration is {}x{}: bearings will be wrong", cc.spec.id,
                   rt.camera->width(), rt.camera->height(), cc.model->width(), cc.model->height());
    pipeline::CameraPipelineConfig pc = daemon::pipeline_config_for(cfg, cc);
    pc.width = rt.camera->width();
    pc.height = rt.camera->height();
    pc.realtime_priority = cfg.realtime_priority;
    if (const auto* r = std::any_cast<drivers::ReplayOptions>(&cc.spec.options)) pc.lossless = r->speed == 0;
    rt.pipeline = std::make_unique<pipeline::CameraPipeline>(pc, cfg.codes, cc.model);
    if (!cc.record_dir.empty()) {
      rt.recorder = std::make_unique<drivers::Recorder>();
      if (std::string e = rt.recorder->start(cc.record_dir); !e.empty()) {
        spdlog::critical("camera {}: recording: {}", cc.spec.id, e);
        return 1;
      }
      rt.pipeline->set_tap(rt.recorder.get());
      spdlog::info("camera {}: recording frames to {}", cc.spec.id, cc.record_dir);
    }
    if (cc.trigger_output) {
      if (!rt.clock) {
        spdlog::critical("camera {}: trigger = \"output\" needs a clock to time the pulses from", cc.spec.id);
        return 2;
      }
      rt.output = std::make_unique<drivers::gpio::TriggerOutput>(
          drivers::gpio::make_gpiod_output_line(cc.trigger_output->line, "uvdar-rx trigger"), *cc.trigger_output);
      spdlog::info("camera {}: trigger output on {}", cc.spec.id, rt.output->describe());
    }
    rt.capture = std::make_unique<daemon::CaptureLoop>(*rt.camera, rt.clock.get(), *rt.pipeline, cfg.realtime_priority,
                                                       rt.output.get());
    spdlog::info("camera {}: {}; clock: {}", cc.spec.id, rt.camera->describe(),
                 rt.clock ? rt.clock->describe() : std::string("none"));
    cams.push_back(std::move(rt));
  }
  for (auto& rt : cams) channels.push_back({rt.pipeline.get(), rt.capture.get(), false});

  // Taps, in the order the detector thread offers a frame: the freeze hook (a test hook),
  // the live view, the recorder. Each passes the frame on to the next.
  std::unique_ptr<daemon::LiveView> live_view;
  if (cfg.web.enabled) {
    std::vector<daemon::LiveViewCamera> lv;
    for (std::size_t i = 0; i < cams.size(); ++i) lv.push_back({channels[i], cams[i].recorder.get()});
    live_view = std::make_unique<daemon::LiveView>(cfg.web, std::move(lv));
  }
  for (std::size_t i = 0; i < cams.size(); ++i) {
    CameraRuntime& rt = cams[i];
    pipeline::FrameTap* tap = live_view ? live_view->tap(i) : rt.recorder.get();
    if (freeze_after_s) {
      rt.freeze = std::make_unique<daemon::DetectorFreezeHook>(*freeze_after_s, tap);
      tap = rt.freeze.get();
      spdlog::warn("camera {}: test hook {}: the detector thread freezes {} s after start", rt.pipeline->camera_id(),
                   daemon::kFreezeDetectorEnv, *freeze_after_s);
    }
    rt.pipeline->set_tap(tap);
  }

  boost::asio::io_context io;
  daemon::UdpServer server(io, cfg.network, channels);
  if (std::string e = server.open(); !e.empty()) {
    spdlog::critical("{}", e);
    return 1;
  }
  std::unique_ptr<pipeline::NeighbourPositions> positions;
  if (cfg.pose.enabled) {
    std::vector<pipeline::PositionCamera> pcs;
    for (const daemon::CameraConfig& cc : cfg.cameras)
      pcs.push_back({cc.spec.id, cc.model, {cc.body_from_camera, cc.camera_in_body}, cc.intensity_at_1m, cc.dark_level});
    positions = std::make_unique<pipeline::NeighbourPositions>(cfg.pose.positions, std::move(pcs));
    if (!positions->error().empty()) {
      spdlog::critical("pose: {}", positions->error());
      return 2;
    }
    server.set_positions(positions.get());
    std::string uncalibrated;
    for (const daemon::CameraConfig& cc : cfg.cameras)
      if (cc.intensity_at_1m <= 0) uncalibrated += (uncalibrated.empty() ? "" : ", ") + std::to_string(cc.spec.id);
    spdlog::info("positions of up to {} targets ({} LED layout(s)){}", cfg.pose.positions.max_targets,
                 cfg.pose.positions.types.size(),
                 uncalibrated.empty() ? std::string()
                                      : "; camera(s) " + uncalibrated +
                                            " uncalibrated ([camera.pose] intensity_at_1m = 0): a single LED gives no position");
  }
  if (live_view) {
    server.set_result_observer(live_view.get());
    if (std::string e = live_view->start(); !e.empty()) {
      spdlog::critical("{}", e);
      return 1;
    }
    spdlog::info("live view on http://{}:{}/", cfg.web.bind, live_view->port());
  }
  spdlog::info("serving protocol v{}.{} on udp {}:{} (max {} subscribers{})", int(protocol::kVersionMajor),
               int(protocol::kVersionMinor), cfg.network.bind, server.port(), cfg.network.max_subscribers,
               cfg.network.static_destinations.empty() ? "" : ", plus static destinations");
  if (cfg.network.auth_key)
    spdlog::info("authentication on: every datagram sealed with the key in {} (key id {:08x}); unsealed requests "
                 "are refused", cfg.network.auth_key_file, cfg.network.auth_key->id);
  else
    spdlog::info("authentication off: anyone on the link can forge reports to the clients ([auth] key_file, "
                 "docs/deployment.md)");

  int exit_code = 0;
  server.on_first_subscriber([&] {
    spdlog::info("first subscriber confirmed");
    if (cfg.wait_for_subscriber)
      for (auto& rt : cams) rt.capture->open_gate();
  });
  server.on_all_ended([&] {
    spdlog::info("every camera reached end of stream; exiting");
    io.stop();
  });
  for (auto& rt : cams) {
    if (std::string w = rt.pipeline->start(); !w.empty()) spdlog::warn("camera {}: {}", rt.pipeline->camera_id(), w);
    rt.capture->start(cfg.wait_for_subscriber);
  }
  if (cfg.wait_for_subscriber) spdlog::info("waiting for the first subscriber before starting the cameras");

  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code& ec, int sig) {
    if (ec) return;
    spdlog::info("signal {}: shutting down", sig);
    sd_notify(0, "STOPPING=1");
    io.stop();
  });

  // Once a second: camera events to the log, systemd READY/STATUS/WATCHDOG, and a status
  // line every 10 s. WATCHDOG=1 only while every camera's threads are still looping: the
  // detector and tracker always, the capture thread while it polls (a hung one stops it).
  std::uint64_t watchdog_usec = 0;
  const bool watchdog = sd_watchdog_enabled(0, &watchdog_usec) > 0;
  boost::asio::steady_timer tick(io);
  // A thread has stalled when its loop counter has not moved for stall_limit: longer than its
  // idle waits (100 ms, the capture poll's 500 ms), well inside the watchdog interval.
  using SteadyClock = std::chrono::steady_clock;
  const auto stall_limit =
      std::max<std::chrono::microseconds>(std::chrono::seconds(1), std::chrono::microseconds(watchdog_usec / 2));
  struct Liveness {
    std::uint64_t count = ~0ull;
    SteadyClock::time_point moved = SteadyClock::now();
  };
  std::vector<Liveness> liveness(cams.size() * 3);  // detector, tracker, capture per camera
  const auto progressing = [&](Liveness& l, std::uint64_t count, SteadyClock::time_point now) {
    if (count != l.count) {
      l.count = count;
      l.moved = now;
    }
    return now - l.moved < stall_limit;
  };
  bool ready_sent = false;
  std::vector<protocol::CameraStatus> status_cams;
  status_cams.reserve(cams.size());
  char status_buf[4096];
  int ticks = 0;
  std::function<void()> on_tick = [&] {
    bool alive = true, all_streaming = true, any_error = false;
    const auto now = SteadyClock::now();
    for (std::size_t i = 0; i < cams.size(); ++i) {
      auto& rt = cams[i];
      if (std::string m = rt.capture->take_event_message(); !m.empty())
        spdlog::warn("camera {}: {}", rt.pipeline->camera_id(), m);
      const auto& pc = rt.pipeline->counters();
      const auto& cc = rt.capture->counters();
      if (!cc.polling.load()) liveness[3 * i + 2].moved = now;  // starting or ended: not hung
      alive &= progressing(liveness[3 * i], pc.detector_loops.load(), now);
      alive &= progressing(liveness[3 * i + 1], pc.tracker_loops.load(), now);
      alive &= progressing(liveness[3 * i + 2], cc.loops.load(), now);
      const auto st = cc.state.load();
      all_streaming &= st == protocol::CameraState::kStreaming || st == protocol::CameraState::kEnded;
      any_error |= st == protocol::CameraState::kError;
    }
    const char* status = format_status(server, status_cams, status_buf, sizeof status_buf);
    if (!ready_sent && (all_streaming || cfg.wait_for_subscriber)) {
      sd_notify(0, "READY=1");
      ready_sent = true;
      spdlog::info("ready");
    }
    char notify[sizeof status_buf + 32];  // sd_notifyf would allocate (vasprintf)
    std::snprintf(notify, sizeof notify, "STATUS=%s%s", any_error ? "camera error; " : "", status);
    sd_notify(0, notify);
    if (watchdog && alive) sd_notify(0, "WATCHDOG=1");
    if (++ticks % 10 == 0) spdlog::info("{}", status);
    tick.expires_after(std::chrono::milliseconds(watchdog ? std::min<std::uint64_t>(1000, watchdog_usec / 2000) : 1000));
    tick.async_wait([&](const boost::system::error_code& ec) {
      if (!ec) on_tick();
    });
  };
  tick.expires_after(std::chrono::milliseconds(200));
  tick.async_wait([&](const boost::system::error_code& ec) {
    if (!ec) on_tick();
  });

  // This thread sends the reports the pipeline's threads hand it. With only those real-time,
  // a loaded machine moves the wait here: the report is ready in microseconds and then
  // queues behind ordinary tasks for milliseconds (bench/latency_under_load.sh). One step
  // below the pipeline's threads, which must preempt it; it only ever blocks in epoll.
  if (cfg.realtime_priority > 0) {
    if (const std::string rt_err = pipeline::make_this_thread_realtime(std::max(1, cfg.realtime_priority - 1), -1);
        !rt_err.empty())
      spdlog::warn("network thread: {}", rt_err);
  }
  io.run();

  for (auto& rt : cams) rt.capture->stop();
  for (auto& rt : cams) rt.pipeline->stop();
  if (live_view) {
    live_view->stop();  // returns the frame it may hold, before the recorder and cameras go
    const daemon::LiveViewStats st = live_view->stats();
    spdlog::info("live view: encoded {} frames, {:.2f} ms CPU each", st.frames_encoded,
                 st.frames_encoded ? double(st.encoder_cpu_ns) * 1e-6 / double(st.frames_encoded) : 0.0);
  }
  for (auto& rt : cams) {
    if (rt.recorder) {
      rt.recorder->stop();
      spdlog::info("camera {}: recorded {} frames ({} errors)", rt.pipeline->camera_id(), rt.recorder->written(),
                   rt.recorder->errors());
    }
  }
  spdlog::info("{}", format_status(server, status_cams, status_buf, sizeof status_buf));
  server.close();
  logger->flush();
  spdlog::shutdown();
  return exit_code;
}
