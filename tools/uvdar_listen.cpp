// uvdar-listen: subscribe to a uvdar-rx daemon and show what it decodes.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "protocol/client.hpp"
#include "tools/frame_report_json.hpp"

namespace {

using namespace uvdar::protocol;

constexpr const char* kUsage = R"(usage: uvdar-listen [options]

Subscribes to a uvdar-rx daemon (protocol v1.4) and prints the decoded LED IDs and bearings,
where each neighbour drone is (distance and heading) and the messages its LEDs carry.

options:
  --host ADDR        daemon address (default 127.0.0.1)
  --port N           daemon port (default 24900)
  --json             one JSON object per frame report on stdout (keys: camera, seq,
                     t_trigger_ns, t_trigger_mono_ns, gap, targets[{track, id, target, x, y,
                     bearing, bearing_body, confidence, peak, age, predicted}], drones[{target,
                     position [x,y,z] (m, camera optical frame), position_body, distance,
                     covariance (9 numbers, row-major, m^2, camera frame), covariance_body,
                     heading (deg), heading_sigma, leds, measured, single_led}], messages[{
                     framing ("uvdar" or "ours"), target, sender, track, leds, x, y,
                     crc_checked, ours: type, payload; UVDAR's: kind, and its fields}]
                     (docs/com.md)); id is null
                     when unknown, and so is any number that is not finite, and a heading
                     the LEDs do not fix
  --count N          exit after N frame reports
  --duration S       exit after S seconds
  --listen-only      do not subscribe; receive a static destination on --listen-port
  --listen-port N    local UDP port (default: any)
  --multicast GROUP  join an IPv4 multicast group (with --listen-only)
  --key-file PATH    the swarm key (the daemon's [auth] key_file): seal requests, accept only
                     datagrams sealed with it; rejects are counted (shown in the table, and
                     on stderr at exit)
  --help             this text
Exit status: 0 on end of stream, count or duration reached; 1 if nothing was received.
)";

volatile std::sig_atomic_t g_stop = 0;

void print_json(const FrameReport& r) {
  const std::string line = uvdar::tools::frame_report_json(r);
  std::printf("%s\n", line.c_str());
  std::fflush(stdout);
}

void print_rejects(std::FILE* out, const ClientStats& st) {
  std::fprintf(out,
               "rejected: unauthenticated %llu  wrong key %llu  bad tag %llu  replayed %llu  "
               "(daemon refusals: authentication %llu)\n",
               (unsigned long long)st.rejected_unauthenticated, (unsigned long long)st.rejected_wrong_key,
               (unsigned long long)st.rejected_bad_tag, (unsigned long long)st.rejected_replayed,
               (unsigned long long)st.auth_refusals);
}

// A message lives in one frame only: the table keeps each camera's last few.
constexpr std::size_t kRecentMessages = 6;
using RecentMessages = std::map<std::uint16_t, std::vector<MessageRecord>>;

void remember_messages(const FrameReport& r, RecentMessages& recent) {
  if (r.messages.empty()) return;
  auto& v = recent[r.header.camera_id];
  v.insert(v.end(), r.messages.begin(), r.messages.end());
  if (v.size() > kRecentMessages) v.erase(v.begin(), v.end() - long(kRecentMessages));
}

void print_table(const std::map<std::uint16_t, FrameReport>& latest, const RecentMessages& recent,
                 const StatusReport* status, const ClientStats& st) {
  std::printf("\x1b[H\x1b[2J");
  std::printf("uvdar-listen   datagrams %llu  lost %llu  malformed %llu\n", (unsigned long long)st.datagrams,
              (unsigned long long)st.lost_datagrams, (unsigned long long)st.malformed);
  print_rejects(stdout, st);
  if (status)
    for (const auto& c : status->cameras)
      std::printf("camera %u: %s  %.1f fps  frames %llu  drops %llu/%llu/%llu  bad %llu  missed triggers %llu  "
                  "reopens %u  unpaired frames/edges %llu/%llu\n",
                  c.camera_id, std::string(to_string(c.state)).c_str(), double(c.frame_rate_hz),
                  (unsigned long long)c.frames, (unsigned long long)c.drops_capture, (unsigned long long)c.drops_detect,
                  (unsigned long long)c.drops_report, (unsigned long long)c.bad_frames,
                  (unsigned long long)c.missed_triggers, c.reopens, (unsigned long long)c.frames_without_edge,
                  (unsigned long long)c.edges_without_frame);
  for (const auto& [cam, r] : latest) {
    std::printf("\ncamera %u  seq %llu  %zu targets\n", cam, (unsigned long long)r.header.trigger_seq, r.targets.size());
    std::printf("  track   id  drone   conf        x        y   azimuth  elevation  peak   age\n");
    for (const TargetRecord& t : r.targets) {
      // Azimuth/elevation in the body frame (x forward, y left, z up): what an operator reads.
      const double az = std::atan2(t.bearing_body[1], t.bearing_body[0]) * 180 / M_PI;
      const double el = std::asin(std::clamp(double(t.bearing_body[2]), -1.0, 1.0)) * 180 / M_PI;
      char id[8] = "  ?", drone[8] = "    ?";
      if (t.signal_id >= 0) std::snprintf(id, sizeof id, "%3d", t.signal_id);
      if (t.target_id >= 0) std::snprintf(drone, sizeof drone, "%5d", t.target_id);
      std::printf("  %5u  %s  %s  %5.2f  %7.2f  %7.2f  %8.2f  %9.2f  %4u  %4u%s\n", t.track_id, id, drone,
                  double(t.confidence), double(t.x), double(t.y), az, el, t.peak, t.age_frames,
                  (t.flags & kTargetPredicted) ? "  (off)" : "");
    }
    if (!r.drones.empty()) {
      std::printf("  drone  distance   azimuth  elevation   heading   leds  (sigma: range, heading)\n");
      for (const DroneRecord& d : r.drones) {
        const auto& p = d.position_body;
        const double dist = std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1] + double(p[2]) * p[2]);
        const double az = std::atan2(p[1], p[0]) * 180 / M_PI;
        const double el = dist > 0 ? std::asin(std::clamp(double(p[2]) / dist, -1.0, 1.0)) * 180 / M_PI : 0;
        // Range sigma: the covariance along the line of sight.
        double along = 0;
        if (dist > 0)
          for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) along += p[std::size_t(i)] * d.covariance_body[std::size_t(3 * i + j)] * p[std::size_t(j)];
        const double range_sigma = dist > 0 ? std::sqrt(std::max(0.0, along)) / dist : 0;
        char heading[32] = "        ?", hs[16] = "?";
        if (d.flags & kDroneHeadingKnown) {
          std::snprintf(heading, sizeof heading, "%7.1f d", double(d.heading_rad) * 180 / M_PI);
          std::snprintf(hs, sizeof hs, "%.1f d", double(d.heading_sigma_rad) * 180 / M_PI);
        }
        std::printf("  %5d  %6.2f m  %8.2f  %9.2f  %s  %5u  (%.2f m, %s)%s%s\n", d.target_id, dist, az, el, heading,
                    unsigned(d.led_count), range_sigma, hs, (d.flags & kDroneMeasured) ? "" : "  (coasting)",
                    (d.flags & kDroneSingleLed) ? "  (one LED: range from brightness)" : "");
      }
    }
    const auto rec = recent.find(cam);
    if (rec != recent.end()) std::printf("  recent messages (newest last):\n");
    for (const MessageRecord& m : rec != recent.end() ? rec->second : std::vector<MessageRecord>{}) {
      char target[8] = "?";
      if (m.target_id >= 0) std::snprintf(target, sizeof target, "%d", m.target_id);
      if (m.framing == MessageFraming::kOurs) {
        std::printf("  message  ours   target %s  sender %u  type %u  payload", target, unsigned(m.sender), unsigned(m.type));
        for (std::size_t i = 0; i < m.length && i < m.payload.size(); ++i) std::printf(" %02x", unsigned(m.payload[i]));
        std::printf("  (CRC ok, %u LEDs)\n", unsigned(m.leds));
      } else if (m.framing == MessageFraming::kUvdar) {
        std::printf("  message  UVDAR  target %s  sender %u  ", target, unsigned(m.sender));
        if (m.uvdar_kind == UvdarFrameKind::kStatus)
          std::printf("status: enable %u, angle code %u", unsigned(m.uvdar_enable), unsigned(m.uvdar_angle_code));
        else if (m.uvdar_kind == UvdarFrameKind::kOnePayload)
          std::printf("msg_type %u, value %u", unsigned(m.type), unsigned(m.uvdar_value));
        else
          std::printf("azimuth %u, velocity %u", unsigned(m.uvdar_azimuth), unsigned(m.uvdar_velocity));
        std::printf("  (parity only, %u LEDs)\n", unsigned(m.leds));
      }
    }
  }
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  ClientOptions opt;
  bool json = false;
  long count = -1;
  double duration = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "uvdar-listen: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--host") opt.daemon_host = next();
    else if (a == "--port") opt.daemon_port = std::uint16_t(std::atoi(next()));
    else if (a == "--json") json = true;
    else if (a == "--count") count = std::atol(next());
    else if (a == "--duration") duration = std::atof(next());
    else if (a == "--listen-only") opt.subscribe = false;
    else if (a == "--listen-port") opt.listen_port = std::uint16_t(std::atoi(next()));
    else if (a == "--multicast") opt.multicast_group = next();
    else if (a == "--key-file") {
      const std::string path = next();
      AuthKey key;
      if (const std::string err = load_key_file(path, key); !err.empty()) {
        std::fprintf(stderr, "uvdar-listen: --key-file %s\n", err.c_str());
        return 2;
      }
      opt.key = key;
    }
    else if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    } else {
      std::fprintf(stderr, "uvdar-listen: unknown option '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  std::signal(SIGINT, [](int) { g_stop = 1; });
  std::signal(SIGTERM, [](int) { g_stop = 1; });
  std::signal(SIGPIPE, SIG_IGN);

  Client client(opt);
  if (const std::string err = client.open(); !err.empty()) {
    std::fprintf(stderr, "uvdar-listen: %s\n", err.c_str());
    return 1;
  }
  if (opt.subscribe)
    std::fprintf(stderr, "uvdar-listen: subscribing to %s:%u ...\n", opt.daemon_host.c_str(), opt.daemon_port);
  const bool tty = !json && isatty(1);
  const auto start = std::chrono::steady_clock::now();
  auto last_draw = start;
  std::map<std::uint16_t, FrameReport> latest;
  RecentMessages recent;
  StatusReport status;
  bool have_status = false;
  long reports = 0;
  int rc = 1;
  while (!g_stop) {
    if (duration >= 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= duration) {
      rc = reports > 0 ? 0 : 1;
      break;
    }
    auto ev = client.poll(std::chrono::milliseconds(100));
    if (!ev) continue;
    if (auto* r = std::get_if<FrameReport>(&*ev)) {
      ++reports;
      if (json) print_json(*r);
      else {
        latest[r->header.camera_id] = *r;
        remember_messages(*r, recent);
      }
      if (count >= 0 && reports >= count) {
        rc = 0;
        break;
      }
    } else if (auto* s = std::get_if<StatusReport>(&*ev)) {
      status = *s;
      have_status = true;
    } else if (auto* e = std::get_if<EndOfStream>(&*ev)) {
      std::fprintf(stderr, "uvdar-listen: end of stream (camera %u, %llu frames)\n", e->camera_id,
                   (unsigned long long)e->frames);
      rc = 0;
      break;
    } else if (std::get_if<Subscribed>(&*ev)) {
      std::fprintf(stderr, "uvdar-listen: subscribed\n");
    } else if (auto* f = std::get_if<Refused>(&*ev)) {
      const char* why = f->reason == RefuseReason::kFull         ? "daemon has no free subscriber slot"
                        : f->reason == RefuseReason::kAuthRequired ? "the daemon requires authentication: run with --key-file"
                                                                   : "bad cookie";
      std::fprintf(stderr, "uvdar-listen: refused (%s); retrying\n", why);
    }
    const auto now = std::chrono::steady_clock::now();
    if (!json && now - last_draw > std::chrono::milliseconds(tty ? 100 : 1000)) {
      last_draw = now;
      print_table(latest, recent, have_status ? &status : nullptr, client.stats());
    }
  }
  if (g_stop) rc = reports > 0 ? 0 : 1;
  const ClientStats& st = client.stats();
  if (opt.key || st.auth_refusals) {
    std::fprintf(stderr, "uvdar-listen: ");
    print_rejects(stderr, st);
    if (opt.key && st.auth_refusals)
      std::fprintf(stderr, "uvdar-listen: the daemon refused our requests' tag: is --key-file the daemon's key?\n");
  }
  client.unsubscribe();
  return rc;
}
