// The client's side of the protocol: datagrams, as a broken or forged daemon would send
// them, into the real protocol::Client over loopback (a fresh client per input, so a crash
// reproduces from its input alone), and every frame report it assembles through
// uvdar-listen's JSON writer, which must never print a non-finite number. A sentinel
// EndOfStream after the fuzzed datagrams proves the client handled them all.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>

#include "fuzz/fuzz_util.hpp"
#include "protocol/client.hpp"
#include "tools/frame_report_json.hpp"

namespace {

using namespace uvdar;
constexpr std::uint16_t kSentinelCamera = 0xfffe;
constexpr std::uint64_t kSentinelFrames = 0x5e7e1e15e7e1e1ull;

void check_json(const protocol::FrameReport& r) {
  const std::string line = tools::frame_report_json(r);
  if (line.find("nan") != std::string::npos || line.find("inf") != std::string::npos) {
    std::fprintf(stderr, "non-finite number in JSON: %s\n", line.c_str());
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  protocol::ClientOptions opt;
  opt.subscribe = false;
  opt.listen_address = "127.0.0.1";
  protocol::Client client(opt);
  if (!client.open().empty()) std::abort();
  static const int sender = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(client.local_port());
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const auto send = [&](const std::uint8_t* p, std::size_t n) {
    (void)::sendto(sender, p, n, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  };
  for (const auto part : fuzz::split_datagrams(data, size)) send(part.data(), part.size());
  protocol::Datagram sentinel;
  protocol::EndOfStream eos;
  eos.camera_id = kSentinelCamera;
  eos.frames = kSentinelFrames;
  send(sentinel.data(), protocol::encode(sentinel, 0, eos));

  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    auto ev = client.poll(std::chrono::milliseconds(100));
    if (!ev) continue;
    if (const auto* r = std::get_if<protocol::FrameReport>(&*ev)) check_json(*r);
    if (const auto* e = std::get_if<protocol::EndOfStream>(&*ev);
        e && e->camera_id == kSentinelCamera && e->frames == kSentinelFrames)
      return 0;
  }
  std::fprintf(stderr, "the client never delivered the sentinel\n");
  std::abort();
}
