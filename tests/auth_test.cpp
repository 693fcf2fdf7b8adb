// Protocol 1.2 authentication: the trailer and its tag (against values computed with
// Python's hmac, the documented way for other clients), the replay window, key files, and
// the client library on real loopback UDP against a forging sender.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "protocol/auth.hpp"
#include "protocol/client.hpp"
#include "protocol/wire.hpp"
#include "loopback_sender.hpp"

using namespace uvdar::protocol;

namespace {

AuthKey test_key(std::uint8_t first = 0) {
  std::array<std::uint8_t, kKeySize> b{};
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = std::uint8_t(first + i);
  return make_key(b);
}

std::string temp_file(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("uvdar-auth-" + std::to_string(::getpid()) + "-" + name)).string();
}

void write_file(const std::string& path, const std::string& text, mode_t mode) {
  std::filesystem::remove(path);
  std::ofstream(path) << text;
  ::chmod(path.c_str(), mode);
}

}  // namespace

// The interoperability promise of docs/protocol.md: a Python client computes the same key
// id and tag. Expected values from:
//   hmac.new(bytes(range(32)), b'uvdar key id', 'sha512').digest()[:4]  (little-endian)
//   hmac.new(bytes(range(32)), datagram[:-32], 'sha512').digest()[:32]
TEST(ProtocolAuth, KeyIdAndTagMatchHmacSha512TruncatedAsPythonComputesThem) {
  const AuthKey key = test_key();
  EXPECT_EQ(key.id, 0x54dbf286u);
  Datagram d;
  const std::size_t n = encode(d, 7, Subscribe{0x0102030405060708ull, 5000});
  const std::size_t sealed = seal(d, n, key, 0x1122334455667788ull);
  ASSERT_EQ(sealed, 92u);
  char hex[2 * kTagSize + 1];
  for (std::size_t i = 0; i < kTagSize; ++i) std::snprintf(hex + 2 * i, 3, "%02x", d[sealed - kTagSize + i]);
  // The header carries the minor version (4 since 1.4; 1.3 gave 6295aa01...f179, 1.2
  // 3575c76b...cc30).
  EXPECT_STREQ(hex, "55bda2f5b92da9c2fe0e85a8f8af2c591afc8525c86d0cc3ee1541bd3463b393");
  EXPECT_EQ(d[7], kFlagAuthenticated);
  EXPECT_EQ(d[8] | (d[9] << 8), 92);
}

TEST(ProtocolAuth, VerifyTellsUnsealedWrongKeyAndTamperedApart) {
  const AuthKey key = test_key(), other = test_key(100);
  ASSERT_NE(key.id, other.id);
  Datagram d;
  const std::size_t n = seal(d, encode(d, 3, Subscribe{42, 0}), key, 77);
  Parsed p;
  ASSERT_EQ(parse_header({d.data(), n}, p), ParseError::kNone);
  std::uint64_t session = 0;
  EXPECT_EQ(verify(p, {d.data(), n}, key, session), AuthResult::kOk);
  EXPECT_EQ(session, 77u);
  Subscribe s;
  ASSERT_EQ(decode(p, s), ParseError::kNone) << "the trailer is no part of the body";
  EXPECT_EQ(s.client_nonce, 42u);
  EXPECT_EQ(verify(p, {d.data(), n}, other, session), AuthResult::kWrongKey);
  // Every single byte before the tag is covered: header, body, key id and session.
  for (std::size_t i = 0; i < n; ++i) {
    Datagram t = d;
    t[i] ^= 0x10;
    Parsed q;
    if (parse_header({t.data(), n}, q) != ParseError::kNone) continue;  // length or magic: refused already
    const AuthResult r = verify(q, {t.data(), n}, key, session);
    EXPECT_NE(r, AuthResult::kOk) << "byte " << i;
  }
  Datagram plain;
  const std::size_t m = encode(plain, 3, Subscribe{42, 0});
  Parsed u;
  ASSERT_EQ(parse_header({plain.data(), m}, u), ParseError::kNone);
  EXPECT_EQ(verify(u, {plain.data(), m}, key, session), AuthResult::kUnauthenticated);
  // The flag without room for a trailer is malformed, not unauthenticated.
  plain[7] |= kFlagAuthenticated;
  EXPECT_EQ(parse_header({plain.data(), m}, u), ParseError::kBadBody);
}

TEST(ProtocolAuth, ResealGivesEachReceiverItsOwnSequenceAndSession) {
  const AuthKey key = test_key();
  Datagram d;
  const std::size_t n = seal(d, encode(d, 0, EndOfStream{1, 2, 3}), key, 0);
  reseal({d.data(), n}, key, 41, 5);
  Parsed p;
  ASSERT_EQ(parse_header({d.data(), n}, p), ParseError::kNone);
  std::uint64_t session = 0;
  EXPECT_EQ(verify(p, {d.data(), n}, key, session), AuthResult::kOk);
  EXPECT_EQ(p.header.sequence, 41u);
  EXPECT_EQ(session, 5u);
}

TEST(ProtocolAuth, EverySealedDatagramFitsTheLimit) {
  const AuthKey key = test_key();
  std::vector<TargetRecord> targets(kTargetsPerDatagram * 3);
  FrameReportHeader h;
  for (std::size_t part = 0; part < frame_report_parts(targets.size()); ++part) {
    Datagram d;
    const std::size_t n = encode_frame_report_part(d, 0, h, targets, part);
    ASSERT_GT(n, 0u);
    EXPECT_GT(seal(d, n, key, 1), 0u) << "a full frame report part leaves room for the trailer";
  }
  std::vector<CameraStatus> cams(kCamerasPerStatus);
  Datagram d;
  const std::size_t n = encode_status(d, 0, StatusHeader{}, cams);
  ASSERT_GT(n, 0u);
  EXPECT_LE(seal(d, n, key, 1), kMaxDatagram);
  EXPECT_GT(seal(d, n, key, 1), 0u);
}

TEST(ProtocolAuth, ReplayWindowAcceptsEachSequenceOnce) {
  ReplayWindow w;
  w.reset(1);
  EXPECT_TRUE(w.accept(10));
  EXPECT_FALSE(w.accept(10)) << "duplicate";
  EXPECT_TRUE(w.accept(12));
  EXPECT_TRUE(w.accept(11)) << "reordered within the window";
  EXPECT_FALSE(w.accept(11));
  EXPECT_TRUE(w.accept(100));
  EXPECT_TRUE(w.accept(100 - 63)) << "the oldest the window still holds";
  EXPECT_FALSE(w.accept(100 - 64)) << "older than the window";
  EXPECT_FALSE(w.accept(12));
  // Serial-number arithmetic: the window survives the 32-bit wrap.
  w.reset(2);
  EXPECT_TRUE(w.accept(0xfffffffeu));
  EXPECT_TRUE(w.accept(1));
  EXPECT_TRUE(w.accept(0xffffffffu));
  EXPECT_FALSE(w.accept(0xfffffffeu));
  EXPECT_TRUE(w.accept(0));
  EXPECT_FALSE(w.accept(1));
}

TEST(ProtocolAuth, KeyFilesAreCheckedWithAdvice) {
  const std::string path = temp_file("key");
  const std::string hex = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";
  AuthKey key;
  write_file(path, hex + "\n", 0600);
  ASSERT_EQ(load_key_file(path, key), "");
  EXPECT_EQ(key.id, test_key().id);

  write_file(path, hex + "\n", 0640);
  std::string err = load_key_file(path, key);
  EXPECT_NE(err.find(path), std::string::npos) << err;
  EXPECT_NE(err.find("chmod 600"), std::string::npos) << err;
  write_file(path, hex + "\n", 0604);
  EXPECT_NE(load_key_file(path, key), "") << "readable by others";

  write_file(path, hex.substr(0, 32) + "\n", 0600);
  err = load_key_file(path, key);
  EXPECT_NE(err.find("64 hex digits"), std::string::npos) << err;
  EXPECT_NE(err.find("--generate-key " + path), std::string::npos) << err;
  write_file(path, std::string(4096, 'a'), 0600);
  EXPECT_NE(load_key_file(path, key).find("64 hex digits"), std::string::npos);
  write_file(path, "g" + hex.substr(1), 0600);
  EXPECT_NE(load_key_file(path, key).find("not a hex digit"), std::string::npos);

  std::filesystem::remove(path);
  err = load_key_file(path, key);
  EXPECT_NE(err.find("--generate-key"), std::string::npos) << err;
  ASSERT_EQ(generate_key_file(path), "");
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  AuthKey a, b;
  ASSERT_EQ(load_key_file(path, a), "");
  EXPECT_NE(generate_key_file(path).find("exists already"), std::string::npos) << "never replaces a key";
  std::filesystem::remove(path);
  ASSERT_EQ(generate_key_file(path), "");
  ASSERT_EQ(load_key_file(path, b), "");
  EXPECT_NE(a.bytes, b.bytes);
  std::filesystem::remove(path);
}

namespace {

// A sender on loopback that can seal with any key: the daemon (genuine key) or a forger.
struct Sender : uvdar::test::LoopbackSender {
  using LoopbackSender::LoopbackSender;
  void send(const Datagram& d, std::size_t n) const { LoopbackSender::send(d.data(), n); }
  // A one-target frame report of `camera`, sealed (or not, with no key).
  void report(std::uint16_t camera, std::uint64_t trigger, std::uint32_t seq, const AuthKey* key,
              std::uint64_t session) const {
    Datagram d;
    FrameReportHeader h;
    h.camera_id = camera;
    h.trigger_seq = trigger;
    TargetRecord t;
    t.signal_id = 5;
    const TargetRecord targets[] = {t};
    std::size_t n = encode_frame_report_part(d, seq, h, targets, 0);
    if (key) n = seal(d, n, *key, session);
    send(d, n);
  }
  void end_of_stream(std::uint32_t seq, const AuthKey& key, std::uint64_t session) const {
    Datagram d;
    send(d, seal(d, encode(d, seq, EndOfStream{9, 0, 0}), key, session));
  }
};

// Frame reports until the genuine end-of-stream, whose sequence number follows every test
// datagram: once it is here, the client has judged all of them.
std::vector<FrameReport> drain(Client& c) {
  std::vector<FrameReport> out;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    auto ev = c.poll(std::chrono::milliseconds(50));
    if (!ev) continue;
    if (auto* r = std::get_if<FrameReport>(&*ev)) out.push_back(*r);
    if (std::get_if<EndOfStream>(&*ev)) return out;
  }
  ADD_FAILURE() << "the genuine end of stream never arrived";
  return out;
}

Client listening_client(std::optional<AuthKey> key) {
  ClientOptions o;
  o.subscribe = false;
  o.listen_address = "127.0.0.1";
  o.key = key;
  return Client(o);
}

}  // namespace

// A static destination's receiver with the key: genuine reports pass; a forger's (no tag,
// another key, a flipped byte, a replay of a seen sequence number, an older session) are
// dropped, counted by kind, and never reach the caller.
TEST(ClientAuth, ForgedUnsealedAndReplayedReportsAreRejectedAndCounted) {
  const AuthKey key = test_key(), forger_key = test_key(50);
  Client client = listening_client(key);
  ASSERT_EQ(client.open(), "");
  const Sender daemon(client.local_port()), forger(client.local_port());
  constexpr std::uint16_t kGenuine = 1, kForged = 66;
  const std::uint64_t session = 1'000'000;

  daemon.report(kGenuine, 0, 0, &key, session);
  daemon.report(kGenuine, 1, 1, &key, session);
  forger.report(kForged, 2, 2, nullptr, 0);             // no tag
  forger.report(kForged, 3, 3, &forger_key, session);   // another key
  {
    Datagram d;  // our key id, a tag over other bytes
    FrameReportHeader h;
    h.camera_id = kForged;
    std::size_t n = seal(d, encode_frame_report_part(d, 4, h, {}, 0), key, session);
    d[20] ^= 1;
    forger.send(d, n);
  }
  forger.report(kForged, 5, 1, &key, session);          // replay: sequence 1 was seen
  forger.report(kForged, 6, 7, &key, session - 1);      // an older session's datagram
  daemon.report(kGenuine, 7, 8, &key, session);
  daemon.end_of_stream(9, key, session);

  const auto reports = drain(client);
  ASSERT_EQ(reports.size(), 3u);
  for (const auto& r : reports) EXPECT_EQ(r.header.camera_id, kGenuine);
  const ClientStats& st = client.stats();
  EXPECT_EQ(st.rejected_unauthenticated, 1u);
  EXPECT_EQ(st.rejected_wrong_key, 1u);
  EXPECT_EQ(st.rejected_bad_tag, 1u);
  EXPECT_EQ(st.rejected_replayed, 2u);
  EXPECT_EQ(st.rejected(), 5u);
  EXPECT_EQ(st.malformed, 0u);
}

// The daemon restarted: its new session is later (its clock), its sequence starts at 0
// again, and a listening client follows it; the old session's datagrams are replays now.
TEST(ClientAuth, ListeningClientFollowsANewerSessionAndRejectsTheOlderOne) {
  const AuthKey key = test_key();
  Client client = listening_client(key);
  ASSERT_EQ(client.open(), "");
  const Sender daemon(client.local_port());
  daemon.report(1, 0, 0, &key, 500);
  daemon.report(1, 1, 1, &key, 500);
  daemon.report(1, 0, 0, &key, 900);  // restarted: sequence 0 again, a later session
  daemon.report(1, 2, 2, &key, 500);  // the old session, replayed
  daemon.end_of_stream(1, key, 900);
  const auto reports = drain(client);
  EXPECT_EQ(reports.size(), 3u);
  EXPECT_EQ(client.stats().rejected_replayed, 1u);
  EXPECT_EQ(client.stream_session(), 900u);
}

// Without a key the client is what a 1.1 client was: it reads sealed datagrams (the
// trailer is skipped) and cannot tell forged ones.
TEST(ClientAuth, KeylessClientReadsSealedDatagrams) {
  const AuthKey key = test_key();
  Client client = listening_client(std::nullopt);
  ASSERT_EQ(client.open(), "");
  const Sender daemon(client.local_port());
  daemon.report(1, 0, 0, &key, 5);
  daemon.end_of_stream(1, key, 5);
  EXPECT_EQ(drain(client).size(), 1u);
  EXPECT_EQ(client.stats().rejected(), 0u);
}

namespace {
// A 1.1 daemon filled an unsealed datagram with 21 target records; 1.2 encoders send at most
// 20 (room for the trailer). Built from a 1.2 encoding: its first part (20 records) with the
// second part's record appended, one part, minor 1.
std::size_t one_part_of_21_targets_as_a_1_1_daemon_sent_it(Datagram& out) {
  FrameReportHeader h;
  h.camera_id = 2;
  h.trigger_seq = 77;
  std::vector<TargetRecord> targets(21);
  for (std::size_t i = 0; i < targets.size(); ++i) {
    targets[i].track_id = std::uint32_t(100 + i);
    targets[i].signal_id = std::int16_t(i);
  }
  Datagram first, second;
  const std::size_t n0 = encode_frame_report_part(first, 1, h, targets, 0);
  const std::size_t n1 = encode_frame_report_part(second, 2, h, targets, 1);
  if (n0 == 0 || n1 != kHeaderSize + kFrameReportBodyHeaderSize + kTargetRecordSize) return 0;
  std::memcpy(out.data(), first.data(), n0);
  std::memcpy(out.data() + n0, second.data() + kHeaderSize + kFrameReportBodyHeaderSize, kTargetRecordSize);
  const std::size_t n = n0 + kTargetRecordSize;
  if (n > kMaxDatagram) return 0;
  out[5] = 1;                                     // minor 1
  out[7] = std::uint8_t(out[7] & ~kFlagMoreParts);  // the only part
  out[8] = std::uint8_t(n & 0xff);
  out[9] = std::uint8_t(n >> 8);
  std::uint8_t* body = out.data() + kHeaderSize;
  body[5] = 1;  // part_count
  body[6] = 21;  // targets_in_part (u16)
  body[7] = 0;
  return n;
}
}  // namespace

TEST(ClientCompat, ReadsAOnePartReportOf21TargetsFromA11Daemon) {
  Client client = listening_client(std::nullopt);
  ASSERT_EQ(client.open(), "");
  const Sender daemon(client.local_port());
  Datagram d;
  const std::size_t n = one_part_of_21_targets_as_a_1_1_daemon_sent_it(d);
  ASSERT_EQ(n, kHeaderSize + kFrameReportBodyHeaderSize + 21 * kTargetRecordSize);
  EXPECT_EQ(kMaxTargetsInReceivedPart, 21u) << "what fits an unsealed 1200-byte datagram";
  daemon.send(d, n);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    auto ev = client.poll(std::chrono::milliseconds(100));
    if (!ev) continue;
    const auto* r = std::get_if<FrameReport>(&*ev);
    ASSERT_NE(r, nullptr);
    ASSERT_EQ(r->targets.size(), 21u);
    for (std::size_t i = 0; i < 21; ++i) EXPECT_EQ(r->targets[i].track_id, 100 + i);
    EXPECT_EQ(client.stats().malformed, 0u);
    return;
  }
  FAIL() << "the 21-target report never arrived (malformed " << client.stats().malformed << ")";
}
