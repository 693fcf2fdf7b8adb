#include "daemon/udp_server.hpp"

#include <sys/eventfd.h>

#include "drivers/time_util.hpp"

namespace uvdar::daemon {

namespace asio = boost::asio;
using protocol::MessageType;
using protocol::ParseError;

UdpServer::UdpServer(asio::io_context& io, const NetworkConfig& config, std::vector<CameraChannel> cameras)
    : config_(config),
      cameras_(std::move(cameras)),
      socket_(io),
      results_fd_(io, ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)),
      status_timer_(io),
      table_(config.max_subscribers) {
  rate_marks_.assign(cameras_.size(), {0, std::chrono::steady_clock::now()});
  rates_.assign(cameras_.size(), 0.f);
  status_.reserve(cameras_.size());
  for (auto& c : cameras_) c.pipeline->set_result_notifier(&UdpServer::ring_results, this);
}

UdpServer::~UdpServer() {
  for (auto& c : cameras_) c.pipeline->set_result_notifier(nullptr, nullptr);
  close();
}

void UdpServer::ring_results(void* self) {
  // Runs on a tracker thread: one eventfd write, nothing else.
  const std::uint64_t one = 1;
  (void)!::write(static_cast<UdpServer*>(self)->results_fd_.native_handle(), &one, sizeof one);
}

std::string UdpServer::open() {
  boost::system::error_code ec;
  const udp::endpoint local(asio::ip::make_address_v4(config_.bind, ec), config_.port);
  if (ec) return "network.bind '" + config_.bind + "': " + ec.message();
  socket_.open(udp::v4(), ec);
  if (ec) return "socket: " + ec.message();
  socket_.set_option(asio::socket_base::reuse_address(true), ec);
  socket_.set_option(asio::socket_base::send_buffer_size(1 << 20), ec);
  socket_.bind(local, ec);
  if (ec)
    return "cannot bind UDP " + config_.bind + ":" + std::to_string(config_.port) + ": " + ec.message() +
           " (is another uvdar-rx running? change network.port)";
  bound_port_ = socket_.local_endpoint().port();
  static_session_ = next_session();
  socket_.non_blocking(true, ec);
  socket_.set_option(asio::ip::multicast::hops(config_.multicast_ttl), ec);
  for (const Destination& d : config_.static_destinations)
    static_destinations_.emplace_back(asio::ip::make_address_v4(d.address), d.port);
  receive();
  wait_results();
  status_tick();
  return {};
}

void UdpServer::close() {
  boost::system::error_code ec;
  status_timer_.cancel();
  results_fd_.cancel(ec);
  socket_.close(ec);
}

void UdpServer::receive() {
  socket_.async_receive_from(asio::buffer(rx_), sender_, [this](const boost::system::error_code& ec, std::size_t n) {
    if (ec == asio::error::operation_aborted) return;
    if (!ec) handle_datagram(n);
    receive();
  });
}

void UdpServer::handle_datagram(std::size_t size) {
  // Longer than any datagram of the protocol (the buffer has one byte more to tell): its
  // first kMaxDatagram bytes might parse, but it is not ours.
  if (size > protocol::kMaxDatagram) {
    ++stats_.malformed;
    return;
  }
  protocol::Parsed p;
  if (protocol::parse_header({rx_.data(), size}, p) != ParseError::kNone) {
    ++stats_.malformed;  // no reply: an unverified source gets nothing back
    return;
  }
  const Endpoint ep{htonl(sender_.address().to_v4().to_uint()), htons(sender_.port())};
  const auto now = SubscriberTable::Clock::now();
  std::uint64_t client_session = 0;
  if (config_.auth_key && !authentic_request(p, size, ep, now, client_session)) return;
  const std::uint32_t client_seq = p.header.sequence;
  std::size_t n = 0;
  switch (p.header.type) {
    case MessageType::kSubscribe: {
      protocol::Subscribe m;
      if (decode(p, m) != ParseError::kNone) break;
      n = encode(tx_, 0, protocol::Challenge{m.client_nonce, table_.cookie(ep, m.client_nonce, now), table_.cookie_lifetime_ms()});
      reply(n);
      return;
    }
    case MessageType::kConfirm: {
      protocol::Confirm m;
      if (decode(p, m) != ParseError::kNone) break;
      if (!table_.cookie_valid(ep, m.client_nonce, m.cookie, now)) {
        ++stats_.bad_cookies;
        n = encode(tx_, 0, protocol::Refused{m.client_nonce, protocol::RefuseReason::kBadCookie, std::uint16_t(table_.capacity())});
        reply(n);
        return;
      }
      std::uint32_t lease = m.lease_ms ? m.lease_ms : config_.default_lease_ms;
      lease = std::clamp<std::uint32_t>(lease, 1000, config_.max_lease_ms);
      const auto result = table_.add_or_renew(ep, m.client_nonce, std::chrono::milliseconds(lease), now);
      if (result == SubscriberTable::AddResult::kFull) {
        ++stats_.refused_full;
        n = encode(tx_, 0, protocol::Refused{m.client_nonce, protocol::RefuseReason::kFull, std::uint16_t(table_.capacity())});
        reply(n);
        return;
      }
      SubscriberTable::Entry* e = table_.find(ep);
      if (result == SubscriberTable::AddResult::kAdded) e->session = config_.auth_key ? next_session() : 0;
      if (config_.auth_key) remember_request(ep, client_session, client_seq, now);
      n = encode(tx_, 0, protocol::Subscribed{m.client_nonce, lease, std::uint16_t(table_.size()),
                                              std::uint16_t(table_.capacity()), e->session});
      reply(n);
      if (!announced_first_ && on_first_subscriber_) {
        announced_first_ = true;
        on_first_subscriber_();
      }
      return;
    }
    case MessageType::kUnsubscribe: {
      protocol::Unsubscribe m;
      if (decode(p, m) != ParseError::kNone) break;
      // Only the last confirmed round's nonce ends the subscription: an Unsubscribe of an
      // earlier round (still carrying a valid cookie) is a replay.
      const SubscriberTable::Entry* e = table_.find(ep);
      if (!table_.cookie_valid(ep, m.client_nonce, m.cookie, now) || !e || !e->active || e->nonce != m.client_nonce) {
        ++stats_.bad_cookies;
        return;
      }
      table_.remove(ep);
      return;
    }
    default:
      break;  // daemon-to-client types are not accepted from the network
  }
  ++stats_.malformed;
}

std::uint64_t UdpServer::next_session() {
  last_session_ = std::max<std::uint64_t>(last_session_ + 1, std::uint64_t(drivers::real_ns()));
  return last_session_;
}

bool UdpServer::authentic_request(const protocol::Parsed& p, std::size_t size, const Endpoint& ep,
                                  SubscriberTable::Clock::time_point now, std::uint64_t& session) {
  const protocol::AuthResult a = protocol::verify(p, {rx_.data(), size}, *config_.auth_key, session);
  if (a != protocol::AuthResult::kOk) {
    if (a == protocol::AuthResult::kUnauthenticated) ++stats_.auth_unauthenticated;
    else if (a == protocol::AuthResult::kWrongKey) ++stats_.auth_wrong_key;
    else ++stats_.auth_bad_tag;
    // A keyless (1.1) or wrong-keyed client is told why, unsealed so that it can read it.
    // Only to requests, and 28 bytes: no larger than the smallest of them.
    std::uint64_t nonce = 0;
    protocol::Subscribe sub;
    protocol::Confirm conf;
    if (p.header.type == MessageType::kSubscribe && decode(p, sub) == ParseError::kNone) nonce = sub.client_nonce;
    else if (p.header.type == MessageType::kConfirm && decode(p, conf) == ParseError::kNone) nonce = conf.client_nonce;
    else return false;
    const std::size_t n = encode(tx_, 0, protocol::Refused{nonce, protocol::RefuseReason::kAuthRequired,
                                                           std::uint16_t(table_.capacity())});
    send_to(sender_, {tx_.data(), n});
    ++stats_.auth_refusals_sent;
    return false;
  }
  // Replays: a request of a client we know, while one of its cookies could still be valid
  // (after that a replayed Confirm or Unsubscribe fails the cookie check anyway). A larger
  // session is the same client started again; a smaller one, or a sequence number seen
  // before, is a replay.
  SubscriberTable::Entry* e = table_.find(ep);
  const auto memory = std::chrono::milliseconds(2 * table_.cookie_lifetime_ms());
  if (!e || !e->requests.has_session() || now - e->last_request > memory) return true;
  if (session < e->requests.session()) {
    ++stats_.auth_replayed;
    return false;
  }
  if (session > e->requests.session()) e->requests.reset(session);
  if (!e->requests.accept(p.header.sequence)) {
    ++stats_.auth_replayed;
    return false;
  }
  e->last_request = now;
  return true;
}

void UdpServer::remember_request(const Endpoint& ep, std::uint64_t session, std::uint32_t seq,
                                 SubscriberTable::Clock::time_point now) {
  SubscriberTable::Entry* e = table_.find(ep);
  if (!e) return;
  if (!e->requests.has_session() || e->requests.session() != session) {
    e->requests.reset(session);
    (void)e->requests.accept(seq);
  }
  e->last_request = now;
}

void UdpServer::reply(std::size_t n) {
  if (n && config_.auth_key) n = protocol::seal(tx_, n, *config_.auth_key, 0);
  if (n) send_to(sender_, {tx_.data(), n});
}

void UdpServer::wait_results() {
  results_fd_.async_wait(asio::posix::stream_descriptor::wait_read, [this](const boost::system::error_code& ec) {
    if (ec) return;
    std::uint64_t n;
    (void)!::read(results_fd_.native_handle(), &n, sizeof n);
    drain_results();
    wait_results();
  });
}

void UdpServer::drain_results() {
  bool ended_now = false;
  for (CameraChannel& c : cameras_) {
    auto& ring = c.pipeline->results();
    while (pipeline::FrameResult* r = ring.front()) {
      if (r->meta.end_of_stream) {
        send_end_of_stream(*r);
        c.ended = true;
        ended_now = true;
      } else {
        const std::size_t drones = send_report(*r);
        if (observer_) observer_->on_result(*r, {neighbours_.data(), drones});
      }
      ring.pop();
    }
  }
  if (ended_now && on_all_ended_) {
    bool all = true;
    for (const CameraChannel& c : cameras_) all &= c.ended;
    if (all) on_all_ended_();
  }
}

namespace {
std::array<float, 3> to_f32(const Eigen::Vector3d& v) { return {float(v.x()), float(v.y()), float(v.z())}; }
std::array<float, 9> to_f32(const Eigen::Matrix3d& m) {
  std::array<float, 9> out{};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[std::size_t(3 * r + c)] = float(m(r, c));
  return out;
}
}  // namespace

protocol::DroneRecord drone_record(const pipeline::NeighbourPosition& n) {
  protocol::DroneRecord d;
  d.target_id = std::int16_t(n.target);
  d.flags = std::uint16_t((n.heading_known ? protocol::kDroneHeadingKnown : 0) |
                          (n.measured ? protocol::kDroneMeasured : 0) |
                          (n.measured && n.from_brightness ? protocol::kDroneSingleLed : 0));
  d.leds = n.measured ? std::uint16_t(n.leds_used) : 0;
  d.led_count = n.measured ? std::uint8_t(n.led_count) : 0;
  d.position_camera = to_f32(n.position_camera);
  d.position_body = to_f32(n.position_body);
  d.covariance_camera = to_f32(n.covariance_camera);
  d.covariance_body = to_f32(n.covariance_body);
  d.heading_rad = n.heading_known ? float(n.heading_rad) : 0.f;
  d.heading_sigma_rad = n.heading_known ? float(n.heading_sigma_rad) : 0.f;
  return d;
}

protocol::MessageRecord message_record(const pipeline::DecodedMessage& m) {
  protocol::MessageRecord o;
  o.target_id = m.target;
  o.sender = m.sender;
  o.leds = m.leds;
  o.track_id = m.track_id;
  o.x = m.x;
  o.y = m.y;
  if (m.framing == pipeline::Framing::kOurs) {
    o.framing = protocol::MessageFraming::kOurs;
    o.flags = protocol::kMessageCrcChecked;  // the receiver emits only frames whose CRC passed
    o.type = m.ours.type;
    o.length = std::min<std::uint8_t>(m.ours.length, std::uint8_t(o.payload.size()));
    for (std::size_t i = 0; i < o.length; ++i) o.payload[i] = m.ours.payload[i];
    return o;
  }
  o.framing = protocol::MessageFraming::kUvdar;
  o.flags = protocol::kMessageParityChecked;
  const pipeline::com::UvdarMessage& u = m.uvdar;
  switch (u.kind) {
    case pipeline::com::UvdarKind::kStatus:
      o.uvdar_kind = protocol::UvdarFrameKind::kStatus;
      o.uvdar_enable = u.enable ? 1 : 0;
      o.uvdar_angle_code = u.angle_code & 15;
      break;
    case pipeline::com::UvdarKind::kOnePayload:
      o.uvdar_kind = protocol::UvdarFrameKind::kOnePayload;
      o.type = u.msg_type & 3;
      o.uvdar_value = u.value & 15;
      break;
    case pipeline::com::UvdarKind::kTwoPayloads:
      o.uvdar_kind = protocol::UvdarFrameKind::kTwoPayloads;
      o.uvdar_azimuth = u.azimuth & 15;
      o.uvdar_velocity = u.velocity & 15;
      break;
  }
  return o;
}

std::size_t UdpServer::send_report(const pipeline::FrameResult& r) {
  protocol::FrameReportHeader h;
  h.camera_id = r.meta.camera_id;
  h.trigger_seq = r.meta.trigger_seq;
  h.t_trigger_mono_ns = r.meta.t_trigger_mono_ns;
  h.t_trigger_real_ns = r.meta.t_trigger_real_ns;
  h.t_delivered_mono_ns = r.meta.t_delivered_mono_ns;
  h.t_sent_real_ns = drivers::real_ns();
  h.flags = r.gap_before ? protocol::kFrameGapBefore : 0;
  const std::size_t count = std::min<std::size_t>(r.count, targets_.size());
  for (std::size_t i = 0; i < count; ++i) {
    const pipeline::TrackReport& t = r.tracks[i];
    protocol::TargetRecord& o = targets_[i];
    o.track_id = t.track_id;
    o.signal_id = t.signal;
    o.target_id = t.target;
    o.confidence = t.confidence;
    o.x = t.x;
    o.y = t.y;
    o.bearing_camera = t.bearing_camera;
    o.bearing_body = t.bearing_body;
    o.peak = t.peak;
    o.flags = t.predicted ? protocol::kTargetPredicted : 0;
    o.age_frames = t.age_frames;
  }
  const std::span<const protocol::TargetRecord> all(targets_.data(), count);
  const std::size_t drones = positions_ ? positions_->process(r, neighbours_) : 0;
  for (std::size_t i = 0; i < drones; ++i) drones_[i] = drone_record(neighbours_[i]);
  const std::span<const protocol::DroneRecord> all_drones(drones_.data(), drones);
  const std::size_t messages = std::min<std::size_t>(r.messages.count, messages_.size());
  for (std::size_t i = 0; i < messages; ++i) messages_[i] = message_record(r.messages.items[i]);
  const std::span<const protocol::MessageRecord> all_messages(messages_.data(), messages);
  h.messages_dropped = std::uint16_t(std::min<std::uint64_t>(r.messages.dropped, 0xffff));
  const std::size_t parts = protocol::frame_report_parts(count, drones, messages);
  for (std::size_t part = 0; part < parts; ++part) {
    const std::size_t n = protocol::encode_frame_report_part(tx_, 0, h, all, all_drones, all_messages, part);
    if (n) send_to_all(n);
  }
  ++stats_.reports_sent;
  return drones;
}

void UdpServer::send_end_of_stream(const pipeline::FrameResult& r) {
  std::uint64_t frames = 0;
  for (const CameraChannel& c : cameras_)
    if (c.pipeline->camera_id() == r.meta.camera_id) frames = c.pipeline->counters().frames_tracked.load();
  const std::size_t n = encode(tx_, 0, protocol::EndOfStream{r.meta.camera_id, r.meta.trigger_seq, frames});
  send_to_all(n);
}

void UdpServer::send_to_all(std::size_t n) {
  const protocol::AuthKey* key = config_.auth_key ? &*config_.auth_key : nullptr;
  if (key) n = protocol::seal(tx_, n, *key, 0);
  if (!n) return;
  const std::span<std::uint8_t> d(tx_.data(), n);
  // One encoding; per receiver only the sequence number (and session) change, and the tag.
  const auto stamp = [&](std::uint32_t seq, std::uint64_t session) {
    if (key) protocol::reseal(d, *key, seq, session);
    else protocol::patch_sequence(d, seq);
  };
  for (auto& e : table_.entries()) {
    if (!e.active) continue;
    stamp(e.next_seq++, e.session);
    send_to(udp::endpoint(asio::ip::address_v4(ntohl(e.endpoint.ip)), ntohs(e.endpoint.port)), d);
  }
  if (!static_destinations_.empty()) {
    stamp(static_seq_++, static_session_);
    for (const auto& to : static_destinations_) send_to(to, d);
  }
}

void UdpServer::send_to(const udp::endpoint& to, std::span<const std::uint8_t> d) {
  boost::system::error_code ec;
  socket_.send_to(asio::buffer(d.data(), d.size()), to, 0, ec);
  if (ec) ++stats_.send_errors;  // a full socket buffer drops, never blocks
  else ++stats_.datagrams_sent;
}

std::vector<protocol::CameraStatus> UdpServer::camera_status() const {
  std::vector<protocol::CameraStatus> out;
  camera_status(out);
  return out;
}

void UdpServer::camera_status(std::vector<protocol::CameraStatus>& out) const {
  out.clear();
  for (std::size_t i = 0; i < cameras_.size(); ++i) out.push_back(camera_status_of(cameras_[i], rates_[i]));
}

protocol::CameraStatus camera_status_of(const CameraChannel& c, float frame_rate_hz) {
  const auto& pc = c.pipeline->counters();
  const auto& cc = c.capture->counters();
  protocol::CameraStatus s;
  s.camera_id = c.pipeline->camera_id();
  s.state = cc.state.load();
  s.frame_rate_hz = frame_rate_hz;
  s.frames = cc.frames.load();
  s.triggers = cc.triggers.load();
  s.missed_triggers = cc.missed_triggers.load();
  s.drops_capture = pc.drops_capture.load();
  s.drops_detect = pc.drops_detect.load();
  s.drops_report = pc.drops_report.load();
  s.bad_frames = cc.bad_frames.load();
  s.points_truncated = pc.points_truncated.load();
  s.active_tracks = pc.active_tracks.load();
  const drivers::CameraHealth h = c.capture->camera_health();
  s.reopens = std::uint32_t(h.reopens);
  s.usb_resets = std::uint32_t(h.usb_resets);
  s.frames_without_edge = h.frames_without_edge;
  s.edges_without_frame = h.edges_without_frame;
  return s;
}

void UdpServer::status_tick() {
  const auto now = std::chrono::steady_clock::now();
  stats_.leases_expired += table_.expire(now);
  for (std::size_t i = 0; i < cameras_.size(); ++i) {
    const std::uint64_t frames = cameras_[i].capture->counters().frames.load();
    const double dt = std::chrono::duration<double>(now - rate_marks_[i].second).count();
    if (dt > 0.05) rates_[i] = float(double(frames - rate_marks_[i].first) / dt);
    rate_marks_[i] = {frames, now};
  }
  camera_status(status_);
  const auto& cams = status_;
  protocol::StatusHeader h;
  h.subscribers = std::uint16_t(table_.size());
  h.max_subscribers = std::uint16_t(table_.capacity());
  h.uptime_s = std::uint32_t(std::chrono::duration_cast<std::chrono::seconds>(now - started_).count());
  h.malformed_datagrams = stats_.malformed;
  h.auth_rejects = stats_.auth_rejects();
  for (std::size_t first = 0; first < cams.size() || first == 0; first += protocol::kCamerasPerStatus) {
    const std::size_t count = std::min(protocol::kCamerasPerStatus, cams.size() - first);
    h.camera_count = std::uint16_t(count);
    const std::size_t n = protocol::encode_status(tx_, 0, h, {cams.data() + first, count});
    if (n) send_to_all(n);
    if (cams.empty()) break;
  }
  status_timer_.expires_after(std::chrono::milliseconds(config_.status_interval_ms));
  status_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec) status_tick();
  });
}

}  // namespace uvdar::daemon
