// A first uvdar-rx client: subscribes to a daemon and prints every decoded neighbour LED
// (signal ID, drone, bearing in the body frame). Built out of tree against an installed
// uvdar-rx-dev (examples/README.md); docs/clients.md walks through it.
//
//   first_client [HOST [PORT [IDS]]]   exits 0 once IDS decoded LEDs (default 4) were seen,
//                                      1 if none arrived within 30 s
#include <uvdar/protocol/client.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <set>

int main(int argc, char** argv) {
  uvdar::protocol::ClientOptions options;
  if (argc > 1) options.daemon_host = argv[1];
  if (argc > 2) options.daemon_port = static_cast<std::uint16_t>(std::atoi(argv[2]));
  const std::size_t wanted = argc > 3 ? std::size_t(std::atoi(argv[3])) : 4;

  uvdar::protocol::Client client(options);
  if (const std::string error = client.open(); !error.empty()) {
    std::fprintf(stderr, "first_client: %s\n", error.c_str());
    return 1;
  }
  std::set<int> seen;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (seen.size() < wanted && std::chrono::steady_clock::now() < deadline) {
    const auto event = client.poll(std::chrono::milliseconds(200));
    const auto* report = event ? std::get_if<uvdar::protocol::FrameReport>(&*event) : nullptr;
    if (!report) continue;  // status, subscription replies: the client handles them
    for (const uvdar::protocol::TargetRecord& t : report->targets) {
      if (t.signal_id < 0) continue;  // tracked, but its blink code is not decoded (yet)
      std::printf("camera %u seq %llu: id %d (drone %d) bearing %.3f %.3f %.3f\n", report->header.camera_id,
                  static_cast<unsigned long long>(report->header.trigger_seq), t.signal_id, t.target_id,
                  double(t.bearing_body[0]), double(t.bearing_body[1]), double(t.bearing_body[2]));
      seen.insert(t.signal_id);
    }
  }
  client.unsubscribe();
  std::printf("%zu distinct IDs, %llu datagrams, %llu lost\n", seen.size(),
              static_cast<unsigned long long>(client.stats().datagrams),
              static_cast<unsigned long long>(client.stats().lost_datagrams));
  return seen.empty() ? 1 : 0;
}
