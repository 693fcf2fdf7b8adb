// The daemon's side of the protocol: datagrams from the network into the real UdpServer
// over loopback, as a hostile client would send them. After the fuzzed datagrams a
// sentinel Subscribe goes out; its Challenge coming back proves the server handled
// everything before it and is still serving. A second server has a key (protocol 1.2):
// it gets every input too, sealed where a datagram claims a trailer (fuzz_util.hpp), so
// that its tag check, request replay window and refusals are fuzzed as well.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>

#include "daemon/udp_server.hpp"
#include "fuzz/fuzz_util.hpp"

namespace {

using namespace uvdar;
constexpr std::uint64_t kSentinelNonce = 0x5e7e1e15e7e1e1ull;

struct Harness {
  boost::asio::io_context io;
  daemon::NetworkConfig config;
  std::unique_ptr<daemon::UdpServer> server;
  int client = -1;
  bool keyed = false;

  explicit Harness(bool with_key) : keyed(with_key) {
    config.bind = "127.0.0.1";
    config.port = 0;
    config.status_interval_ms = 60'000;
    if (keyed) config.auth_key = fuzz::fuzz_key();
    server = std::make_unique<daemon::UdpServer>(io, config, std::vector<daemon::CameraChannel>{});
    if (!server->open().empty()) std::abort();
    client = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK, 0);
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(server->port());
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(client, reinterpret_cast<sockaddr*>(&to), sizeof to) != 0) std::abort();
  }

  // Runs the server until the sentinel's Challenge is back (every reply before it is
  // discarded). A server that stops answering is a bug: abort, so libFuzzer keeps the input.
  void run_until_sentinel_answered() {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    std::uint8_t buf[protocol::kMaxDatagram + 1];
    while (std::chrono::steady_clock::now() < deadline) {
      io.run_one_for(std::chrono::milliseconds(5));
      while (true) {
        const ssize_t n = ::recv(client, buf, sizeof buf, 0);
        if (n < 0) break;
        protocol::Parsed p;
        protocol::Challenge c;
        if (protocol::parse_header({buf, std::size_t(n)}, p) == protocol::ParseError::kNone &&
            p.header.type == protocol::MessageType::kChallenge && decode(p, c) == protocol::ParseError::kNone &&
            c.client_nonce == kSentinelNonce)
          return;
      }
    }
    std::fprintf(stderr, "the server stopped answering\n");
    std::abort();
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Harness plain(false), keyed(true);
  static std::uint32_t sentinel_seq = 0;
  protocol::Datagram d;
  for (const auto part : fuzz::split_datagrams(data, size)) {
    (void)::send(plain.client, part.data(), part.size(), 0);
    (void)::send(keyed.client, d.data(), fuzz::sealed_for_keyed(part, d), 0);
  }
  protocol::Datagram sentinel;
  const std::size_t n = protocol::encode(sentinel, sentinel_seq, protocol::Subscribe{kSentinelNonce, 0});
  (void)::send(plain.client, sentinel.data(), n, 0);
  // The newest session, and a sequence number of its own: never taken for a replay.
  const std::size_t sealed = protocol::seal(sentinel, n, fuzz::fuzz_key(), fuzz::kMaxFuzzSession + 1);
  ++sentinel_seq;
  (void)::send(keyed.client, sentinel.data(), sealed, 0);
  plain.run_until_sentinel_answered();
  keyed.run_until_sentinel_answered();
  return 0;
}
