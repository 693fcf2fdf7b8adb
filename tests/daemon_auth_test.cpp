// Protocol 1.2 authentication end to end: the real uvdar-rx with [auth] key_file, real
// clients on loopback UDP, and a forger that sends from the daemon's own address and port
// (the daemon binds with SO_REUSEADDR, so a local process can too: exactly the spoof a
// connected client socket cannot filter out).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <algorithm>
#include <functional>
#include <sstream>
#include <sys/wait.h>

#include "daemon/config.hpp"
#include "daemon/udp_server.hpp"
#include "daemon_process.hpp"
#include "protocol/auth.hpp"
#include "protocol/client.hpp"

using namespace uvdar;
using protocol::AuthKey;
using test::DaemonProcess;

namespace {

struct KeyFile {
  std::string path;
  AuthKey key;
  explicit KeyFile(const std::string& name) : path(test::temp_path(name)) {
    std::filesystem::remove(path);
    EXPECT_EQ(protocol::generate_key_file(path), "");
    EXPECT_EQ(protocol::load_key_file(path, key), "");
  }
  ~KeyFile() { std::filesystem::remove(path); }
};

std::function<std::string(std::uint16_t)> keyed_config(const std::string& key_file) {
  return [key_file](std::uint16_t port) {
    return "[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) +
           "\nstatus_interval_ms = 200\n[auth]\nkey_file = \"" + key_file + "\"\n[[camera]]\nbackend = \"fake\"\n";
  };
}

protocol::ClientOptions keyed_client(std::uint16_t port, std::optional<AuthKey> key) {
  protocol::ClientOptions o = test::client_options(port);
  o.key = key;
  return o;
}

// Polls `c` until `done` or 30 s; counts what it delivered.
struct Seen {
  std::size_t frames = 0, statuses = 0, forged = 0;
  std::uint64_t auth_rejects = 0;  // the daemon's count, from its status reports
  std::vector<protocol::Refused> refusals;
};
constexpr std::uint16_t kForgedCamera = 66;

bool poll_until(protocol::Client& c, Seen& s, const std::function<bool()>& done,
                std::chrono::seconds limit = std::chrono::seconds(30)) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    if (done()) return true;
    auto ev = c.poll(std::chrono::milliseconds(20));
    if (!ev) continue;
    if (auto* r = std::get_if<protocol::FrameReport>(&*ev)) {
      ++s.frames;
      s.forged += r->header.camera_id == kForgedCamera;
    }
    if (auto* st = std::get_if<protocol::StatusReport>(&*ev)) {
      ++s.statuses;
      s.auth_rejects = std::max(s.auth_rejects, st->header.auth_rejects);
    }
    if (auto* f = std::get_if<protocol::Refused>(&*ev)) s.refusals.push_back(*f);
  }
  return done();
}

// A UDP socket bound to 127.0.0.1:`port` beside its owner (SO_REUSEADDR, as the daemon
// and the client set it): what it sends carries the owner's source address and port.
struct Spoofer {
  int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  bool bound = false;
  explicit Spoofer(std::uint16_t port, std::uint32_t addr = INADDR_LOOPBACK) {
    int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(addr);
    bound = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~Spoofer() { ::close(fd); }
  void send_to(std::uint16_t port, const protocol::Datagram& d, std::size_t n) const {
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(port);
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::sendto(fd, d.data(), n, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to), ssize_t(n));
  }
};

std::size_t forged_report(protocol::Datagram& d, std::uint32_t seq, const AuthKey* key, std::uint64_t session) {
  protocol::FrameReportHeader h;
  h.camera_id = kForgedCamera;
  protocol::TargetRecord t;
  t.signal_id = 3;
  t.bearing_body = {1, 0, 0};  // "a neighbour dead ahead"
  const protocol::TargetRecord targets[] = {t};
  const std::size_t n = protocol::encode_frame_report_part(d, seq, h, targets, 0);
  return key ? protocol::seal(d, n, *key, session) : n;
}

}  // namespace

// Genuine reports pass; reports forged from the daemon's own address and port (no tag,
// another key, a replay of a sequence number the client has seen, an older session) are
// rejected and counted, and none reaches the application.
TEST(DaemonAuth, GenuineReportsPassAndForgeriesFromTheDaemonsPortAreRejected) {
  KeyFile kf("swarm.key");
  const AuthKey other = KeyFile("other.key").key;
  test::ServingDaemon s = test::start_serving(keyed_config(kf.path));
  ASSERT_TRUE(s) << s.why;
  // (Waited for: printed after the "serving" line start_serving waits for.)
  ASSERT_TRUE(s.daemon->wait_for_log("authentication on", std::chrono::seconds(10))) << s.daemon->log();
  protocol::Client client(keyed_client(s.port, kf.key));
  ASSERT_EQ(client.open(), "");
  Seen seen;
  ASSERT_TRUE(poll_until(client, seen, [&] { return seen.frames >= 20; })) << s.daemon->log();
  EXPECT_EQ(client.stats().rejected(), 0u);
  ASSERT_NE(client.stream_session(), 0u);

  {
    const Spoofer forger(s.port);
    ASSERT_TRUE(forger.bound) << "could not bind beside the daemon: " << std::strerror(errno);
    protocol::Datagram d;
    forger.send_to(client.local_port(), d, forged_report(d, 1'000'000, nullptr, 0));
    forger.send_to(client.local_port(), d, forged_report(d, 1'000'001, &other, client.stream_session()));
    forger.send_to(client.local_port(), d, forged_report(d, 0, &kf.key, client.stream_session()));  // seen long ago
    forger.send_to(client.local_port(), d, forged_report(d, 1'000'002, &kf.key, client.stream_session() - 1));
  }
  const auto& st = client.stats();
  const std::size_t frames_before = seen.frames;
  EXPECT_TRUE(poll_until(client, seen, [&] { return st.rejected() >= 4 && seen.frames >= frames_before + 20; }))
      << "rejected " << st.rejected() << ", frames " << seen.frames - frames_before << "\n" << s.daemon->log();
  EXPECT_EQ(st.rejected_unauthenticated, 1u);
  EXPECT_EQ(st.rejected_wrong_key, 1u);
  EXPECT_EQ(st.rejected_replayed, 2u);
  EXPECT_EQ(st.rejected_bad_tag, 0u);
  EXPECT_EQ(seen.forged, 0u) << "a forged report reached the application";
  EXPECT_EQ(s.daemon->stop(), 0) << s.daemon->log();
}

// A client with another key, and one with none (as a 1.1 client), get no report and no
// status, only the daemon's unsealed refusal; the daemon counts their requests.
TEST(DaemonAuth, WrongKeyAndKeylessClientsGetNothingButARefusal) {
  KeyFile kf("swarm.key");
  const AuthKey other = KeyFile("other.key").key;
  test::ServingDaemon s = test::start_serving(keyed_config(kf.path));
  ASSERT_TRUE(s) << s.why;
  protocol::Client good(keyed_client(s.port, kf.key)), wrong(keyed_client(s.port, other)),
      keyless(keyed_client(s.port, std::nullopt));
  ASSERT_EQ(good.open(), "");
  ASSERT_EQ(wrong.open(), "");
  ASSERT_EQ(keyless.open(), "");
  Seen g, w, k;
  const auto step = [&](const std::function<bool()>& done) {
    return poll_until(good, g, [&] {
      // The other two are polled between the good client's polls.
      for (int i = 0; i < 3; ++i) {
        if (auto ev = wrong.poll(std::chrono::milliseconds(0))) {
          if (std::get_if<protocol::FrameReport>(&*ev)) ++w.frames;
          if (std::get_if<protocol::StatusReport>(&*ev)) ++w.statuses;
        }
        if (auto ev = keyless.poll(std::chrono::milliseconds(0))) {
          if (std::get_if<protocol::FrameReport>(&*ev)) ++k.frames;
          if (std::get_if<protocol::StatusReport>(&*ev)) ++k.statuses;
          if (auto* f = std::get_if<protocol::Refused>(&*ev)) k.refusals.push_back(*f);
        }
      }
      return done();
    });
  };
  EXPECT_TRUE(step([&] {
    return wrong.stats().auth_refusals >= 2 && k.refusals.size() >= 2 && g.auth_rejects >= 4 && g.frames >= 60;
  })) << "wrong key refusals " << wrong.stats().auth_refusals << ", keyless refusals " << k.refusals.size()
      << ", daemon's auth rejects " << g.auth_rejects << ", frames " << g.frames << "\n" << s.daemon->log();
  for (const auto& f : k.refusals) EXPECT_EQ(f.reason, protocol::RefuseReason::kAuthRequired);
  EXPECT_EQ(w.frames + w.statuses, 0u) << "the wrong-keyed client received the stream";
  EXPECT_EQ(k.frames + k.statuses, 0u) << "the keyless client received the stream";
  EXPECT_FALSE(wrong.subscribed());
  EXPECT_FALSE(keyless.subscribed());
  EXPECT_GE(wrong.stats().rejected_unauthenticated, wrong.stats().auth_refusals)
      << "the refusal is unsealed: the keyed client counts it, and acts on nothing in it";
  EXPECT_GE(keyless.stats().auth_refusals, 2u);
  EXPECT_EQ(good.stats().rejected(), 0u);
  EXPECT_EQ(s.daemon->stop(), 0) << s.daemon->log();
}

// The daemon restarts on the same port: its sequence numbers start over under a new
// session. The client's next renewal round is answered by the new daemon, whose
// Subscribed (bound to that round's nonce) names the new session: the stream resumes
// with no reject, and the old session's datagrams are replays from then on.
TEST(DaemonAuth, ClientFollowsARestartedDaemonAndRejectsTheOldSession) {
  KeyFile kf("swarm.key");
  const auto config_for = keyed_config(kf.path);
  test::ServingDaemon s = test::start_serving(config_for);
  ASSERT_TRUE(s) << s.why;
  protocol::Client client(keyed_client(s.port, kf.key));
  ASSERT_EQ(client.open(), "");
  Seen seen;
  ASSERT_TRUE(poll_until(client, seen, [&] { return seen.frames >= 20; })) << s.daemon->log();
  const std::uint64_t old_session = client.stream_session();
  EXPECT_EQ(s.daemon->stop(), 0) << s.daemon->log();

  DaemonProcess second(config_for(s.port));
  ASSERT_TRUE(second.wait_for_log("serving protocol v", std::chrono::seconds(30)))
      << "the second daemon did not serve on port " << s.port << " (taken meanwhile?):\n" << second.log();
  const std::size_t frames_before = seen.frames;
  EXPECT_TRUE(poll_until(client, seen, [&] {
    return client.stream_session() != old_session && seen.frames >= frames_before + 20;
  })) << "frames after the restart: " << seen.frames - frames_before << "\n" << second.log();
  EXPECT_GT(client.stream_session(), old_session);
  EXPECT_EQ(client.stats().rejected(), 0u) << "the new daemon's stream was taken for replays";

  {
    const Spoofer replayer(s.port);
    ASSERT_TRUE(replayer.bound);
    protocol::Datagram d;
    replayer.send_to(client.local_port(), d, forged_report(d, 100, &kf.key, old_session));
  }
  EXPECT_TRUE(poll_until(client, seen, [&] { return client.stats().rejected_replayed >= 1; }));
  EXPECT_EQ(client.stats().rejected_replayed, 1u);
  EXPECT_EQ(seen.forged, 0u);
  EXPECT_EQ(second.stop(), 0) << second.log();
}

// Requests forged or replayed from a subscriber's own address (unsealed, another key, an
// older client session) are counted by the daemon and end nothing: the stream goes on.
TEST(DaemonAuth, ForgedAndReplayedRequestsAreCountedAndEndNoSubscription) {
  KeyFile kf("swarm.key");
  const AuthKey other = KeyFile("other.key").key;
  test::ServingDaemon s = test::start_serving(keyed_config(kf.path));
  ASSERT_TRUE(s) << s.why;
  protocol::Client client(keyed_client(s.port, kf.key));
  ASSERT_EQ(client.open(), "");
  Seen seen;
  ASSERT_TRUE(poll_until(client, seen, [&] { return seen.frames >= 20 && seen.statuses >= 2; })) << s.daemon->log();
  const std::uint64_t before = seen.auth_rejects;
  {
    const Spoofer forger(client.local_port(), INADDR_ANY);
    ASSERT_TRUE(forger.bound);
    protocol::Datagram d;
    const protocol::Unsubscribe unsub{0, 0};
    forger.send_to(s.port, d, protocol::encode(d, 50, unsub));
    forger.send_to(s.port, d, protocol::seal(d, protocol::encode(d, 51, unsub), other, client.request_session()));
    forger.send_to(s.port, d, protocol::seal(d, protocol::encode(d, 52, unsub), kf.key, client.request_session() - 1));
  }
  const std::size_t frames_before = seen.frames;
  EXPECT_TRUE(poll_until(client, seen, [&] { return seen.auth_rejects >= before + 3 && seen.frames >= frames_before + 30; }))
      << "daemon's auth rejects " << seen.auth_rejects - before << ", frames " << seen.frames - frames_before;
  EXPECT_EQ(seen.auth_rejects, before + 3);
  EXPECT_TRUE(client.subscribed());
  EXPECT_EQ(s.daemon->stop(), 0) << s.daemon->log();
}

// The key file's mistakes are config errors with the config's file and line (so also for
// --check-config, exit 2), each saying what to do.
TEST(ConfigAuth, KeyFileMistakesNameTheConfigLineAndTheFix) {
  const std::string key = test::temp_path("cfg.key");
  const std::string cfg = "[[camera]]\nbackend = \"fake\"\n[auth]\nkey_file = \"" + key + "\"\n";
  const auto load = [&] { return daemon::parse_config(cfg, "/etc/uvdar-rx/test.toml"); };
  std::filesystem::remove(key);
  auto r = load();
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].rfind("/etc/uvdar-rx/test.toml:4: 'auth.key_file': ", 0), 0u) << r.errors[0];
  EXPECT_NE(r.errors[0].find("--generate-key " + key), std::string::npos) << r.errors[0];

  std::ofstream(key) << std::string(64, 'a') << "\n";
  ::chmod(key.c_str(), 0644);
  r = load();
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_NE(r.errors[0].find(":4: "), std::string::npos) << r.errors[0];
  EXPECT_NE(r.errors[0].find("chmod 600 " + key), std::string::npos) << r.errors[0];

  ::chmod(key.c_str(), 0600);
  r = load();
  EXPECT_TRUE(r.ok()) << r.errors[0];
  EXPECT_TRUE(r.config.network.auth_key.has_value());

  std::ofstream(key) << std::string(63, 'a') << "\n";
  r = load();
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_NE(r.errors[0].find("64 hex digits"), std::string::npos) << r.errors[0];
  std::filesystem::remove(key);

  // Off by default, and a credential path needs systemd's CREDENTIALS_DIRECTORY.
  EXPECT_FALSE(daemon::parse_config("[[camera]]\nbackend = \"fake\"\n", "t").config.network.auth_key);
  ::unsetenv("CREDENTIALS_DIRECTORY");
  r = daemon::parse_config("[[camera]]\nbackend = \"fake\"\n[auth]\nkey_file = \"${CREDENTIALS_DIRECTORY}/swarm.key\"\n", "t");
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_NE(r.errors[0].find("LoadCredential"), std::string::npos) << r.errors[0];
}

// uvdar-rx --generate-key writes a key the config accepts, and refuses to overwrite one.
TEST(ConfigAuth, GenerateKeyWritesAUsableKeyFile) {
  const std::string key = test::temp_path("gen.key");
  std::filesystem::remove(key);
  const std::string cmd = std::string(UVDAR_DAEMON_BIN) + " --generate-key " + key + " >/dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  AuthKey k;
  EXPECT_EQ(protocol::load_key_file(key, k), "");
  EXPECT_NE(std::system(cmd.c_str()), 0) << "an existing key is never replaced";
  std::filesystem::remove(key);
}

namespace {
std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

// uvdar-listen --key-file: frame reports from an authenticating daemon, the reject counters
// on stderr; without the key, the daemon's refusal in words and no report; a key file
// others may read is refused before anything is sent.
TEST(DaemonAuth, ListenToolWithAndWithoutTheKeyFile) {
  KeyFile kf("swarm.key");
  test::ServingDaemon s = test::start_serving(keyed_config(kf.path));
  ASSERT_TRUE(s) << s.why;
  const std::string out = test::temp_path("listen-auth.json"), err = test::temp_path("listen-auth.err");
  const std::string listen = std::string(UVDAR_LISTEN_BIN) + " --port " + std::to_string(s.port) + " --json ";
  std::string cmd = listen + "--key-file " + kf.path + " --count 10 --duration 60 > " + out + " 2> " + err;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << read_all(err) << s.daemon->log();
  std::string o = read_all(out), e = read_all(err);
  EXPECT_EQ(std::count(o.begin(), o.end(), '\n'), 10) << o;
  EXPECT_NE(e.find("rejected: unauthenticated 0  wrong key 0  bad tag 0  replayed 0"), std::string::npos) << e;

  cmd = listen + "--duration 3 > " + out + " 2> " + err;
  EXPECT_NE(std::system(cmd.c_str()), 0) << "nothing received: exit status 1";
  o = read_all(out);
  e = read_all(err);
  EXPECT_EQ(o, "") << "a keyless listener printed reports";
  EXPECT_NE(e.find("the daemon requires authentication: run with --key-file"), std::string::npos) << e;

  ::chmod(kf.path.c_str(), 0644);
  cmd = listen + "--key-file " + kf.path + " --duration 3 > " + out + " 2> " + err;
  const int rc = std::system(cmd.c_str());
  EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 2) << rc;
  EXPECT_NE(read_all(err).find("chmod 600 " + kf.path), std::string::npos) << read_all(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  EXPECT_EQ(s.daemon->stop(), 0) << s.daemon->log();
}

namespace {

// The daemon's UdpServer in this process (no camera), and a raw client socket that seals
// what it sends with `key`: requests byte for byte, so that rounds can be replayed.
struct InProcessServer {
  boost::asio::io_context io;
  daemon::NetworkConfig config;
  std::unique_ptr<daemon::UdpServer> server;
  int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK, 0);
  AuthKey key;
  std::uint32_t seq = 0;
  std::uint64_t session = 1000;

  explicit InProcessServer(const AuthKey& k) : key(k) {
    config.bind = "127.0.0.1";
    config.port = 0;
    config.status_interval_ms = 60'000;
    config.auth_key = k;
    server = std::make_unique<daemon::UdpServer>(io, config, std::vector<daemon::CameraChannel>{});
    EXPECT_EQ(server->open(), "");
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(server->port());
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&to), sizeof to), 0);
  }
  ~InProcessServer() { ::close(fd); }

  std::vector<std::uint8_t> sealed(const protocol::Datagram& d, std::size_t n) {
    protocol::Datagram s = d;
    const std::size_t m = protocol::seal(s, n, key, session);
    return {s.begin(), s.begin() + long(m)};
  }
  void send(const std::vector<std::uint8_t>& d) { ASSERT_EQ(::send(fd, d.data(), d.size(), 0), ssize_t(d.size())); }
  // Runs the server until it has handled what was sent (a reply of `type` comes back, or,
  // with none expected, until its counters moved or 2 s passed).
  std::optional<std::vector<std::uint8_t>> reply(protocol::MessageType type) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    std::uint8_t buf[protocol::kMaxDatagram + 1];
    while (std::chrono::steady_clock::now() < deadline) {
      io.run_one_for(std::chrono::milliseconds(5));
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      protocol::Parsed p;
      if (n > 0 && protocol::parse_header({buf, std::size_t(n)}, p) == protocol::ParseError::kNone &&
          p.header.type == type)
        return std::vector<std::uint8_t>(buf, buf + n);
    }
    return std::nullopt;
  }
  void settle(const std::function<bool()>& done) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!done() && std::chrono::steady_clock::now() < deadline) io.run_one_for(std::chrono::milliseconds(5));
  }
  // One subscription round; returns the sealed Confirm it sent and the cookie.
  std::pair<std::vector<std::uint8_t>, std::uint64_t> round(std::uint64_t nonce) {
    protocol::Datagram d;
    send(sealed(d, protocol::encode(d, seq++, protocol::Subscribe{nonce, 5000})));
    const auto ch = reply(protocol::MessageType::kChallenge);
    EXPECT_TRUE(ch);
    if (!ch) return {};
    protocol::Parsed p;
    protocol::Challenge c;
    EXPECT_EQ(protocol::parse_header(*ch, p), protocol::ParseError::kNone);
    EXPECT_EQ(protocol::decode(p, c), protocol::ParseError::kNone);
    std::uint64_t s = 0;
    EXPECT_EQ(protocol::verify(p, *ch, key, s), protocol::AuthResult::kOk) << "the Challenge is sealed";
    const auto confirm = sealed(d, protocol::encode(d, seq++, protocol::Confirm{nonce, c.cookie, 5000}));
    send(confirm);
    EXPECT_TRUE(reply(protocol::MessageType::kSubscribed));
    return {confirm, c.cookie};
  }
};

}  // namespace

// An Unsubscribe of an earlier round (valid cookie, fresh sequence number) ends nothing;
// the current round's does; then the earlier Confirm, replayed byte for byte within its
// cookie's life, does not subscribe the address again.
TEST(DaemonAuthServer, StaleUnsubscribeAndReplayedConfirmChangeNothing) {
  KeyFile kf("server.key");
  InProcessServer t(kf.key);
  const auto [confirm1, cookie1] = t.round(111);
  ASSERT_EQ(t.server->subscribers(), 1u);
  const auto [confirm2, cookie2] = t.round(222);  // a renewal round
  ASSERT_EQ(t.server->subscribers(), 1u);
  protocol::Datagram d;
  const std::uint64_t bad_cookies = t.server->stats().bad_cookies;
  t.send(t.sealed(d, protocol::encode(d, t.seq++, protocol::Unsubscribe{111, cookie1})));
  t.settle([&] { return t.server->stats().bad_cookies > bad_cookies; });
  EXPECT_EQ(t.server->stats().bad_cookies, bad_cookies + 1) << "the earlier round's Unsubscribe was not refused";
  EXPECT_EQ(t.server->subscribers(), 1u);
  t.send(t.sealed(d, protocol::encode(d, t.seq++, protocol::Unsubscribe{222, cookie2})));
  t.settle([&] { return t.server->subscribers() == 0; });
  ASSERT_EQ(t.server->subscribers(), 0u);
  const std::uint64_t replayed = t.server->stats().auth_replayed;
  t.send(confirm1);
  t.send(confirm2);
  t.settle([&] { return t.server->stats().auth_replayed >= replayed + 2; });
  EXPECT_EQ(t.server->stats().auth_replayed, replayed + 2);
  EXPECT_EQ(t.server->subscribers(), 0u) << "a replayed Confirm subscribed the address again";
  // The client started again (a larger session) subscribes as usual.
  t.session += 1;
  t.seq = 0;
  (void)t.round(333);
  EXPECT_EQ(t.server->subscribers(), 1u);
}
