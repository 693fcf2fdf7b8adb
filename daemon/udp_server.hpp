#pragma once
// The network side, on the daemon's network thread (a Boost.Asio io_context): answers
// subscription requests, and fans every pipeline result out to subscribers and static
// destinations as protocol v1 datagrams. The tracker threads only ring an eventfd; all
// socket I/O happens here. Malformed or hostile datagrams are dropped and counted.
#include <utility>  // before Asio: Boost 1.74 uses std::exchange without including it

#include <boost/asio.hpp>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "daemon/capture_loop.hpp"
#include "daemon/config.hpp"
#include "daemon/subscriber_table.hpp"
#include "pipeline/camera_pipeline.hpp"
#include "pipeline/neighbour_positions.hpp"
#include "protocol/wire.hpp"

namespace uvdar::daemon {

struct ServerStats {
  std::uint64_t malformed = 0;        // failed to parse, or unexpected type
  std::uint64_t bad_cookies = 0;
  std::uint64_t refused_full = 0;
  std::uint64_t send_errors = 0;
  std::uint64_t reports_sent = 0;     // frame reports (all parts) encoded
  std::uint64_t datagrams_sent = 0;
  std::uint64_t leases_expired = 0;
  // network.auth (a key configured): requests dropped before they were acted on.
  std::uint64_t auth_unauthenticated = 0;  // no trailer (a keyless or 1.1 client)
  std::uint64_t auth_wrong_key = 0;        // sealed with another key id
  std::uint64_t auth_bad_tag = 0;          // our key id, wrong tag: forged or corrupted
  std::uint64_t auth_replayed = 0;         // a request seen before (or of an older client session)
  std::uint64_t auth_refusals_sent = 0;    // unsealed Refused (authentication required) answers
  [[nodiscard]] std::uint64_t auth_rejects() const {
    return auth_unauthenticated + auth_wrong_key + auth_bad_tag + auth_replayed;
  }
};

struct CameraChannel {
  pipeline::CameraPipeline* pipeline = nullptr;
  CaptureLoop* capture = nullptr;
  bool ended = false;
};

// The status record of one camera from its counters (any thread: they are atomics).
protocol::CameraStatus camera_status_of(const CameraChannel& camera, float frame_rate_hz);

// The wire form of one neighbour's position (the drones block).
protocol::DroneRecord drone_record(const pipeline::NeighbourPosition& n);
// The wire form of one decoded data frame (the messages block, docs/com.md).
protocol::MessageRecord message_record(const pipeline::DecodedMessage& m);

// Sees every frame result the server sends, on the network thread, right after sending it
// (the live view keeps the newest). It must not block: the next report waits for it.
class ResultObserver {
 public:
  virtual ~ResultObserver() = default;
  // `drones`: the neighbours' positions this result gave (what its frame report carried).
  virtual void on_result(const pipeline::FrameResult& result, std::span<const pipeline::NeighbourPosition> drones) = 0;
};

class UdpServer {
 public:
  UdpServer(boost::asio::io_context& io, const NetworkConfig& config, std::vector<CameraChannel> cameras);
  ~UdpServer();

  // Binds the socket and starts receiving. Returns an error, or empty.
  std::string open();
  void close();

  // Called on the network thread when the first subscriber is confirmed.
  void on_first_subscriber(std::function<void()> f) { on_first_subscriber_ = std::move(f); }
  // Called on the network thread when every camera has sent end-of-stream.
  void on_all_ended(std::function<void()> f) { on_all_ended_ = std::move(f); }
  // Before the io_context runs; the observer must outlive that run.
  void set_result_observer(ResultObserver* observer) { observer_ = observer; }
  // Before the io_context runs: every frame result goes through it (on the network thread,
  // where all cameras' results meet, so one filter per target fuses them) and its
  // estimates go into the frame report's drones block. Must outlive the run.
  void set_positions(pipeline::NeighbourPositions* positions) { positions_ = positions; }

  [[nodiscard]] const ServerStats& stats() const { return stats_; }
  [[nodiscard]] std::size_t subscribers() const { return table_.size(); }
  [[nodiscard]] std::uint16_t port() const { return bound_port_; }
  [[nodiscard]] bool authenticating() const { return config_.auth_key.has_value(); }
  // Status records of every camera (also what the status datagram carries).
  std::vector<protocol::CameraStatus> camera_status() const;
  // The same into `out`, reusing its storage: no allocation once it holds every camera.
  void camera_status(std::vector<protocol::CameraStatus>& out) const;

 private:
  using udp = boost::asio::ip::udp;
  void receive();
  void handle_datagram(std::size_t size);
  // With a key: false (counted, perhaps answered) unless the request is sealed with it and
  // is no replay of an earlier request of the same client.
  bool authentic_request(const protocol::Parsed& p, std::size_t size, const Endpoint& ep,
                         SubscriberTable::Clock::time_point now, std::uint64_t& session);
  void remember_request(const Endpoint& ep, std::uint64_t session, std::uint32_t seq,
                        SubscriberTable::Clock::time_point now);
  // Seals (with a key: session 0, sequence 0) and sends the reply of `n` bytes in tx_.
  void reply(std::size_t n);
  // A new stream session: CLOCK_REALTIME ns, strictly increasing within this run.
  std::uint64_t next_session();
  void wait_results();
  void drain_results();
  // Returns how many neighbours' positions (neighbours_) the report carried.
  std::size_t send_report(const pipeline::FrameResult& r);
  void send_end_of_stream(const pipeline::FrameResult& r);
  // Seals (with a key) the `n`-byte datagram in tx_ and sends it to every subscriber and
  // static destination, each with its own sequence number (and session).
  void send_to_all(std::size_t n);
  void send_to(const udp::endpoint& to, std::span<const std::uint8_t> datagram);
  void status_tick();
  static void ring_results(void* self);

  NetworkConfig config_;
  std::vector<CameraChannel> cameras_;
  udp::socket socket_;
  boost::asio::posix::stream_descriptor results_fd_;
  boost::asio::steady_timer status_timer_;
  SubscriberTable table_;
  std::vector<udp::endpoint> static_destinations_;
  std::uint32_t static_seq_ = 0;
  std::uint64_t static_session_ = 0;
  std::uint64_t last_session_ = 0;
  std::uint16_t bound_port_ = 0;
  udp::endpoint sender_;
  std::array<std::uint8_t, protocol::kMaxDatagram + 1> rx_{};  // +1: an oversized datagram shows
  std::array<std::uint8_t, protocol::kMaxDatagram> tx_{};
  std::array<protocol::TargetRecord, pipeline::kMaxTracks> targets_{};
  pipeline::NeighbourPositions* positions_ = nullptr;
  std::array<pipeline::NeighbourPosition, pipeline::kMaxTracks> neighbours_{};
  std::array<protocol::DroneRecord, pipeline::kMaxTracks> drones_{};
  std::array<protocol::MessageRecord, pipeline::kMaxMessagesPerFrame> messages_{};
  ServerStats stats_;
  bool announced_first_ = false;
  ResultObserver* observer_ = nullptr;
  std::function<void()> on_first_subscriber_, on_all_ended_;
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  // Frame-rate estimate per camera, from the status tick.
  std::vector<std::pair<std::uint64_t, std::chrono::steady_clock::time_point>> rate_marks_;
  std::vector<float> rates_;
  std::vector<protocol::CameraStatus> status_;  // the status tick's, sized at start
};

}  // namespace uvdar::daemon
