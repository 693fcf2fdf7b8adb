#include "protocol/client.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <random>

namespace uvdar::protocol {

namespace {
std::uint64_t random_u64() {
  std::random_device rd;
  return (std::uint64_t(rd()) << 32) | rd();
}
}  // namespace

Client::Client(ClientOptions options) : options_(std::move(options)) {
  nonce_ = random_u64();
  scratch_.resize(kMaxTargetsInReceivedPart);
  scratch_drones_.resize(kMaxDronesInReceivedPart);
  scratch_messages_.resize(kMaxMessagesInReceivedPart);
}

Client::~Client() {
  if (fd_ >= 0) {
    if (subscribed_) unsubscribe();
    ::close(fd_);
  }
}

std::string Client::open() {
  timespec now{};
  ::clock_gettime(CLOCK_REALTIME, &now);
  tx_session_ = std::uint64_t(now.tv_sec) * 1'000'000'000ull + std::uint64_t(now.tv_nsec);
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) return std::string("socket: ") + std::strerror(errno);
  int one = 1;
  ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  int rcvbuf = 1 << 20;
  ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  if (options_.kernel_timestamps && ::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) != 0)
    return std::string("SO_TIMESTAMPNS: ") + std::strerror(errno);
  sockaddr_in local{};
  local.sin_family = AF_INET;
  local.sin_port = htons(options_.listen_port);
  if (::inet_pton(AF_INET, options_.listen_address.c_str(), &local.sin_addr) != 1)
    return "listen address '" + options_.listen_address + "' is not a numeric IPv4 address";
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&local), sizeof local) != 0)
    return "bind " + options_.listen_address + ":" + std::to_string(options_.listen_port) + ": " +
           std::strerror(errno);
  socklen_t len = sizeof local;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&local), &len);
  local_port_ = ntohs(local.sin_port);
  if (!options_.multicast_group.empty()) {
    ip_mreq mreq{};
    if (::inet_pton(AF_INET, options_.multicast_group.c_str(), &mreq.imr_multiaddr) != 1)
      return "multicast group '" + options_.multicast_group + "' is not a numeric IPv4 address";
    mreq.imr_interface.s_addr = htonl(INADDR_ANY);
    if (::setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof mreq) != 0)
      return "join multicast group " + options_.multicast_group + ": " + std::strerror(errno);
  }
  if (options_.subscribe) {
    sockaddr_in daemon{};
    daemon.sin_family = AF_INET;
    daemon.sin_port = htons(options_.daemon_port);
    if (::inet_pton(AF_INET, options_.daemon_host.c_str(), &daemon.sin_addr) != 1)
      return "daemon address '" + options_.daemon_host + "' is not a numeric IPv4 address";
    // Connecting filters out datagrams from anyone but the daemon. Only when subscribing:
    // a static destination may be fed from another source address.
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&daemon), sizeof daemon) != 0)
      return "connect to daemon: " + std::string(std::strerror(errno));
    send_subscribe();
  }
  return {};
}

void Client::send_raw(const std::uint8_t* data, std::size_t size) {
  // ECONNREFUSED arrives while the daemon is not up yet; retries handle it.
  (void)::send(fd_, data, size, MSG_NOSIGNAL);
}

void Client::send_request(Datagram& d, std::size_t n) {
  if (options_.key) n = seal(d, n, *options_.key, tx_session_);
  if (n) send_raw(d.data(), n);
}

void Client::send_subscribe() {
  if (!round_open_) {  // retries of an unanswered round keep its nonce (a slow link)
    nonce_ = random_u64();
    round_open_ = true;
  }
  Datagram d;
  send_request(d, encode(d, tx_seq_++, Subscribe{nonce_, options_.lease_ms}));
  next_subscribe_ = Clock::now() + std::chrono::milliseconds(500);  // retry if unanswered
}

void Client::unsubscribe() {
  if (fd_ < 0 || !options_.subscribe) return;
  Datagram d;
  send_request(d, encode(d, tx_seq_++, Unsubscribe{confirmed_nonce_, confirmed_cookie_}));
  subscribed_ = false;
}

bool Client::authentic(const Parsed& p, std::span<const std::uint8_t> datagram) {
  std::uint64_t session = 0;
  switch (verify(p, datagram, *options_.key, session)) {
    case AuthResult::kOk: break;
    case AuthResult::kUnauthenticated:
      ++stats_.rejected_unauthenticated;
      if (p.header.type == MessageType::kRefused) {
        Refused f;
        if (decode(p, f) == ParseError::kNone && f.reason == RefuseReason::kAuthRequired) ++stats_.auth_refusals;
      }
      return false;
    case AuthResult::kWrongKey: ++stats_.rejected_wrong_key; return false;
    case AuthResult::kBadTag: ++stats_.rejected_bad_tag; return false;
  }
  const MessageType t = p.header.type;
  if (t != MessageType::kFrameReport && t != MessageType::kStatus && t != MessageType::kEndOfStream)
    return true;  // replies: fresh by the round's nonce, checked where they are handled
  // The stream: of the session the daemon named in our round's Subscribed (subscribed),
  // or, listening only, of the newest session seen (sessions are the daemon's clock at the
  // stream's start: an older one is a replay).
  if (!options_.subscribe && (!rx_window_.has_session() || session > rx_window_.session())) {
    rx_window_.reset(session);
    have_rx_seq_ = false;
  }
  if (!rx_window_.has_session() || session != rx_window_.session() || !rx_window_.accept(p.header.sequence)) {
    ++stats_.rejected_replayed;
    return false;
  }
  return true;
}

void Client::maintain_subscription() {
  if (!options_.subscribe) return;
  const auto now = Clock::now();
  if (subscribed_ && now >= lease_expiry_) subscribed_ = false;
  if (now >= next_subscribe_) send_subscribe();
}

std::optional<Event> Client::poll(std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  std::uint8_t buf[kMaxDatagram + 1];
  while (true) {
    maintain_subscription();
    const auto now = Clock::now();
    auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now);
    if (options_.subscribe) {
      auto to_renew = std::chrono::duration_cast<std::chrono::milliseconds>(next_subscribe_ - now);
      wait = std::min(wait, to_renew + std::chrono::milliseconds(1));
    }
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(std::max<std::int64_t>(0, wait.count())));
    if (r > 0) {
      iovec iov{buf, sizeof buf};
      alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
      msghdr msg{};
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1;
      msg.msg_control = options_.kernel_timestamps ? control : nullptr;
      msg.msg_controllen = options_.kernel_timestamps ? sizeof control : 0;
      const ssize_t n = ::recvmsg(fd_, &msg, 0);
      if (n > 0 && options_.kernel_timestamps) {
        for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
          if (c->cmsg_level != SOL_SOCKET || c->cmsg_type != SCM_TIMESTAMPNS) continue;
          timespec ts;
          std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
          last_receive_real_ns_ = std::int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
        }
      }
      if (n > 0) {
        if (auto ev = handle(buf, static_cast<std::size_t>(n))) return ev;
      }
    }
    if (Clock::now() >= deadline) return std::nullopt;
  }
}

std::optional<Event> Client::handle(const std::uint8_t* data, std::size_t size) {
  Parsed p;
  if (parse_header({data, size}, p) != ParseError::kNone) {
    ++stats_.malformed;
    return std::nullopt;
  }
  ++stats_.datagrams;
  if (options_.key && !authentic(p, {data, size})) return std::nullopt;
  const std::uint32_t seq = p.header.sequence;
  const bool streamed = p.header.type == MessageType::kFrameReport ||
                        p.header.type == MessageType::kStatus ||
                        p.header.type == MessageType::kEndOfStream;
  if (streamed) {
    if (have_rx_seq_ && seq - last_rx_seq_ > 1 && seq - last_rx_seq_ < 0x80000000u)
      stats_.lost_datagrams += seq - last_rx_seq_ - 1;
    have_rx_seq_ = true;
    last_rx_seq_ = seq;
  }
  switch (p.header.type) {
    case MessageType::kChallenge: {
      Challenge c;
      if (decode(p, c) != ParseError::kNone || c.client_nonce != nonce_) break;
      if (!round_open_) return std::nullopt;  // a late or repeated answer to a finished round
      cookie_ = c.cookie;
      Datagram d;
      send_request(d, encode(d, tx_seq_++, Confirm{nonce_, cookie_, options_.lease_ms}));
      return std::nullopt;
    }
    case MessageType::kSubscribed: {
      Subscribed s;
      if (decode(p, s) != ParseError::kNone || s.client_nonce != nonce_) break;
      if (!round_open_) return std::nullopt;  // a late or repeated answer to a finished round
      round_open_ = false;
      confirmed_nonce_ = nonce_;
      confirmed_cookie_ = cookie_;
      // A new session: the daemon restarted or our lease had run out; its sequence numbers
      // start again. This Subscribed answers our round (its nonce), so it is no replay.
      if (options_.key && (!rx_window_.has_session() || rx_window_.session() != s.session)) {
        rx_window_.reset(s.session);
        have_rx_seq_ = false;
      }
      const bool first = !subscribed_;
      subscribed_ = true;
      lease_expiry_ = Clock::now() + std::chrono::milliseconds(s.lease_ms);
      next_subscribe_ = Clock::now() + std::chrono::milliseconds(s.lease_ms / 3);
      if (first) return Event{s};
      return std::nullopt;
    }
    case MessageType::kRefused: {
      Refused f;
      if (decode(p, f) != ParseError::kNone || f.client_nonce != nonce_) break;
      if (f.reason == RefuseReason::kAuthRequired) ++stats_.auth_refusals;
      round_open_ = false;
      subscribed_ = false;
      next_subscribe_ = Clock::now() + std::chrono::seconds(2);
      return Event{f};
    }
    case MessageType::kEndOfStream: {
      EndOfStream e;
      if (decode(p, e) != ParseError::kNone) break;
      return Event{e};
    }
    case MessageType::kStatus: {
      StatusReport s;
      s.cameras.resize(kCamerasPerStatus);
      if (decode_status(p, s.header, s.cameras) != ParseError::kNone) break;
      s.cameras.resize(s.header.camera_count);
      return Event{std::move(s)};
    }
    case MessageType::kFrameReport: {
      FrameReportHeader h;
      if (decode_frame_report(p, h, scratch_, scratch_drones_, scratch_messages_) != ParseError::kNone) break;
      Pending* pend = nullptr;
      for (auto& [cam, pe] : pending_)
        if (cam == h.camera_id) pend = &pe;
      if (!pend) pend = &pending_.emplace_back(h.camera_id, Pending{}).second;
      if (pend->active && pend->report.header.trigger_seq != h.trigger_seq) {
        ++stats_.incomplete_frames;
        pend->active = false;
      }
      if (!pend->active) {
        if (h.part_index != 0) {  // lost the first part of this frame
          ++stats_.incomplete_frames;
          return std::nullopt;
        }
        pend->active = true;
        pend->parts_seen = 0;
        pend->report.targets.clear();
        pend->report.drones.clear();
        pend->report.messages.clear();
        pend->report.header.total_messages = pend->report.header.messages_dropped = 0;
      }
      if (h.messages_in_part == 0) {  // keep the frame's message counts from an earlier part
        h.total_messages = pend->report.header.total_messages;
        h.messages_dropped = pend->report.header.messages_dropped;
      }
      pend->report.header = h;
      pend->report.targets.insert(pend->report.targets.end(), scratch_.begin(),
                                  scratch_.begin() + h.targets_in_part);
      pend->report.drones.insert(pend->report.drones.end(), scratch_drones_.begin(),
                                 scratch_drones_.begin() + h.drones_in_part);
      pend->report.messages.insert(pend->report.messages.end(), scratch_messages_.begin(),
                                   scratch_messages_.begin() + h.messages_in_part);
      ++pend->parts_seen;
      if (pend->parts_seen == h.part_count) {
        pend->active = false;
        return Event{pend->report};
      }
      return std::nullopt;
    }
    default:
      break;
  }
  ++stats_.malformed;
  return std::nullopt;
}

}  // namespace uvdar::protocol
