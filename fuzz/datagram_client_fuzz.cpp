// The client's side of the protocol: datagrams, as a broken or forged daemon would send
// them, into the real protocol::Client over loopback (a fresh client per input, so a crash
// reproduces from its input alone), and every frame report it assembles through
// uvdar-listen's JSON writer, which must never print a non-finite number. A sentinel
// EndOfStream after the fuzzed datagrams proves the client handled them all. Every input
// also goes to a client with a key (protocol 1.2), sealed where it claims a trailer
// (fuzz_util.hpp), so the tag check, the session and the replay window are fuzzed too.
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

// Sends `data` as datagrams to a fresh client (keyed or not), then the sentinel; aborts
// unless the client delivers the sentinel.
void run_client(const std::uint8_t* data, std::size_t size, bool keyed) {
  protocol::ClientOptions opt;
  opt.subscribe = false;
  opt.listen_address = "127.0.0.1";
  if (keyed) opt.key = fuzz::fuzz_key();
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
  protocol::Datagram d;
  for (const auto part : fuzz::split_datagrams(data, size)) {
    if (keyed) send(d.data(), fuzz::sealed_for_keyed(part, d));
    else send(part.data(), part.size());
  }
  protocol::Datagram sentinel;
  protocol::EndOfStream eos;
  eos.camera_id = kSentinelCamera;
  eos.frames = kSentinelFrames;
  std::size_t n = protocol::encode(sentinel, 0, eos);
  // A session newer than any fuzzed one: the keyed client takes it, sequence 0 included.
  if (keyed) n = protocol::seal(sentinel, n, fuzz::fuzz_key(), fuzz::kMaxFuzzSession + 1);
  send(sentinel.data(), n);

  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    auto ev = client.poll(std::chrono::milliseconds(100));
    if (!ev) continue;
    if (const auto* r = std::get_if<protocol::FrameReport>(&*ev)) check_json(*r);
    if (const auto* e = std::get_if<protocol::EndOfStream>(&*ev);
        e && e->camera_id == kSentinelCamera && e->frames == kSentinelFrames)
      return;
  }
  std::fprintf(stderr, "the %s client never delivered the sentinel\n", keyed ? "keyed" : "keyless");
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  run_client(data, size, false);
  run_client(data, size, true);
  return 0;
}
