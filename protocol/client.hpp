#pragma once
// Client library: subscribes to a uvdar-rx daemon and yields its reports. It answers the
// daemon's address-ownership challenge, renews the lease before it expires, reassembles
// frame reports that span several datagrams and counts what was lost on the way.
//
// Thread-bound: one Client is used from one thread.
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "protocol/auth.hpp"
#include "protocol/wire.hpp"

namespace uvdar::protocol {

struct ClientOptions {
  std::string daemon_host = "127.0.0.1";  // numeric IPv4 address of the daemon
  std::uint16_t daemon_port = kDefaultPort;
  std::uint32_t lease_ms = 10'000;        // requested lease; renewed at a third of it
  bool subscribe = true;                  // false: only listen (static destination in config)
  std::string listen_address = "0.0.0.0";
  std::uint16_t listen_port = 0;          // 0 = any free port
  std::string multicast_group;            // join this IPv4 group (with subscribe = false)
  // Ask the kernel to stamp each datagram when it reached the socket (SO_TIMESTAMPNS), for
  // latency measurements that must not include this process's own wake-up.
  bool kernel_timestamps = false;
  // The swarm key (load_key_file): every request is sealed with it and every datagram
  // received must carry a valid tag, a current session and a fresh sequence number.
  // Without it the client neither seals nor verifies (protocol 1.1 behaviour).
  std::optional<AuthKey> key;
};

struct FrameReport {
  FrameReportHeader header;               // part fields describe the last part received
  std::vector<TargetRecord> targets;
  std::vector<DroneRecord> drones;        // 1.3: each neighbour's position (empty from a 1.2 daemon)
  // 1.4: data frames decoded in this frame (empty from a 1.3 daemon). header.total_messages
  // and messages_dropped are the frame's (from whichever part carried a messages block).
  std::vector<MessageRecord> messages;
};
struct StatusReport {
  StatusHeader header;
  std::vector<CameraStatus> cameras;
};
using Event = std::variant<FrameReport, StatusReport, EndOfStream, Subscribed, Refused>;

struct ClientStats {
  std::uint64_t datagrams = 0;
  std::uint64_t lost_datagrams = 0;      // gaps in the daemon's per-subscriber sequence
  std::uint64_t malformed = 0;           // includes frame reports with a malformed block (1.3)
  std::uint64_t incomplete_frames = 0;   // frame reports missing a part
  // With a key: datagrams dropped before decoding (none of them is counted above but in
  // `datagrams`; none reaches the caller).
  std::uint64_t rejected_unauthenticated = 0;  // no trailer
  std::uint64_t rejected_wrong_key = 0;        // sealed with another key id
  std::uint64_t rejected_bad_tag = 0;          // our key id, wrong tag: forged or corrupted
  std::uint64_t rejected_replayed = 0;         // seen before, too old, or of another session
  // Unauthenticated Refused (authentication required) answers: the daemon did not accept
  // our tag (another key?) or, without a key, the daemon requires one.
  std::uint64_t auth_refusals = 0;
  [[nodiscard]] std::uint64_t rejected() const {
    return rejected_unauthenticated + rejected_wrong_key + rejected_bad_tag + rejected_replayed;
  }
};

class Client {
 public:
  explicit Client(ClientOptions options);
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  // Opens the socket and sends the first Subscribe. Returns an error message, or empty.
  std::string open();
  // Waits up to `timeout` for the next report; retries and renews the subscription meanwhile.
  std::optional<Event> poll(std::chrono::milliseconds timeout);
  // Tells the daemon to stop streaming to us (best effort: UDP).
  void unsubscribe();

  [[nodiscard]] bool subscribed() const { return subscribed_; }
  [[nodiscard]] const ClientStats& stats() const { return stats_; }
  [[nodiscard]] std::uint16_t local_port() const { return local_port_; }
  // CLOCK_REALTIME when the kernel queued the datagram of the last event (kernel_timestamps);
  // 0 without them.
  [[nodiscard]] std::int64_t last_receive_real_ns() const { return last_receive_real_ns_; }
  // With a key: the daemon's session we accept the stream of (0 = none yet), and the one
  // our requests are sealed with (diagnostics, and the tests' forgers).
  [[nodiscard]] std::uint64_t stream_session() const { return rx_window_.has_session() ? rx_window_.session() : 0; }
  [[nodiscard]] std::uint64_t request_session() const { return tx_session_; }

 private:
  using Clock = std::chrono::steady_clock;
  void send_subscribe();
  void maintain_subscription();
  std::optional<Event> handle(const std::uint8_t* data, std::size_t size);
  void send_raw(const std::uint8_t* data, std::size_t size);
  // Seals (with a key) and sends an encoded request of `n` bytes in `d`.
  void send_request(Datagram& d, std::size_t n);
  // With a key: checks tag, session and sequence of a parsed datagram; counts a reject.
  bool authentic(const Parsed& p, std::span<const std::uint8_t> datagram);

  ClientOptions options_;
  int fd_ = -1;
  std::uint16_t local_port_ = 0;
  std::int64_t last_receive_real_ns_ = 0;
  // A fresh nonce per subscription round (Subscribe, Challenge, Confirm, Subscribed): a
  // reply is bound to the round that asked for it, so no old one can be replayed.
  std::uint64_t nonce_ = 0;
  bool round_open_ = false;
  std::uint64_t cookie_ = 0;
  // The last confirmed round's, for Unsubscribe (the daemon checks them against its entry).
  std::uint64_t confirmed_nonce_ = 0, confirmed_cookie_ = 0;
  std::uint32_t tx_seq_ = 0;
  std::uint64_t tx_session_ = 0;  // CLOCK_REALTIME ns at open(): later instances seal with larger ones
  ReplayWindow rx_window_;        // the daemon's stream to us
  bool subscribed_ = false;
  bool have_rx_seq_ = false;
  std::uint32_t last_rx_seq_ = 0;
  Clock::time_point next_subscribe_{};
  Clock::time_point lease_expiry_{};
  ClientStats stats_;
  // Reassembly of one multi-part frame per camera (parts arrive back to back).
  struct Pending {
    FrameReport report;
    std::uint8_t parts_seen = 0;
    bool active = false;
  };
  std::vector<std::pair<std::uint16_t, Pending>> pending_;
  std::vector<TargetRecord> scratch_;
  std::vector<DroneRecord> scratch_drones_;
  std::vector<MessageRecord> scratch_messages_;
};

}  // namespace uvdar::protocol
