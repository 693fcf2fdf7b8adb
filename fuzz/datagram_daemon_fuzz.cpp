// The daemon's side of the protocol: datagrams from the network into the real UdpServer
// over loopback, as a hostile client would send them. After the fuzzed datagrams a
// sentinel Subscribe goes out; its Challenge coming back proves the server handled
// everything before it and is still serving.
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

  Harness() {
    config.bind = "127.0.0.1";
    config.port = 0;
    config.status_interval_ms = 60'000;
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
  static Harness h;
  for (const auto part : fuzz::split_datagrams(data, size)) (void)::send(h.client, part.data(), part.size(), 0);
  protocol::Datagram sentinel;
  const std::size_t n = protocol::encode(sentinel, 0, protocol::Subscribe{kSentinelNonce, 0});
  (void)::send(h.client, sentinel.data(), n, 0);
  h.run_until_sentinel_answered();
  return 0;
}
