#pragma once
// Authentication of protocol datagrams with a pre-shared swarm key (protocol 1.2,
// docs/protocol.md "Authentication"). A sealed datagram has header flag kFlagAuthenticated
// and ends with a 44-byte trailer: key id, the sender's stream session and an
// HMAC-SHA-512-256 tag (libsodium crypto_auth: the first 32 bytes of HMAC-SHA-512) over
// every byte before the tag. A pure-Python receiver checks it with
//   hmac.compare_digest(hmac.new(key, d[:-32], 'sha512').digest()[:32], d[-32:])
//
// Sealing and verifying work in place on the caller's buffer: no allocation per datagram.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "protocol/wire.hpp"

namespace uvdar::protocol {

inline constexpr std::size_t kKeySize = 32;
inline constexpr std::size_t kTagSize = 32;

struct AuthKey {
  std::array<std::uint8_t, kKeySize> bytes{};
  // First 4 bytes (little-endian) of HMAC-SHA-512-256(key, "uvdar key id"): tells a wrong
  // key from a forged tag in the counters. Not secret, and not a proof of anything.
  std::uint32_t id = 0;
};

// Builds a key (and its id) from 32 bytes.
AuthKey make_key(std::span<const std::uint8_t, kKeySize> bytes);

// The key file: 64 hex digits (upper or lower case), optionally followed by a newline.
// Parses `text` as read from `path`; returns an error that names the file and what to do.
std::string parse_key_text(const std::string& text, const std::string& path, AuthKey& out);
// Reads and checks a key file: a regular file, no permission bits for group or other,
// then parse_key_text. Errors name the file and say how to fix it.
std::string load_key_file(const std::string& path, AuthKey& out);
// Writes a new random key to `path` (created, mode 0600; an existing file is not replaced).
std::string generate_key_file(const std::string& path);
// The shell line that makes a key file without uvdar-rx (for error messages and docs).
std::string key_generation_hint(const std::string& path);

// Appends the trailer to the `len`-byte datagram in `buf` (capacity at least
// len + kAuthTrailerSize): sets kFlagAuthenticated, the length field, the key id and the
// session, then the tag. Returns the new length, or 0 if it does not fit kMaxDatagram.
std::size_t seal(std::span<std::uint8_t> buf, std::size_t len, const AuthKey& key, std::uint64_t session);
// For one encoding sent to many receivers: rewrites the sequence number and the session
// of a sealed datagram and computes its tag again.
void reseal(std::span<std::uint8_t> datagram, const AuthKey& key, std::uint32_t seq, std::uint64_t session);

enum class AuthResult : std::uint8_t {
  kOk,
  kUnauthenticated,  // no trailer (kFlagAuthenticated clear)
  kWrongKey,         // a trailer made with another key id: the sender has another key file
  kBadTag,           // our key id but the tag does not match: forged or corrupted
};
std::string_view to_string(AuthResult r);

// Checks a datagram that parse_header accepted. On kOk, `session` is the sender's.
AuthResult verify(const Parsed& p, std::span<const std::uint8_t> datagram, const AuthKey& key,
                  std::uint64_t& session);

// A sliding replay window over one sender's (session, sequence) pairs, as IPsec's (RFC 4303
// 3.4.3): the highest sequence accepted and a bitmap of the 64 below it. Sequence numbers
// compare in serial-number arithmetic (RFC 1982), so the window survives wrap-around.
// The caller decides when a new session is acceptable (see docs/protocol.md); a session
// change resets the window.
class ReplayWindow {
 public:
  static constexpr std::uint32_t kWidth = 64;

  [[nodiscard]] bool has_session() const { return has_session_; }
  [[nodiscard]] std::uint64_t session() const { return session_; }
  // Forgets everything and expects `session` (no sequence seen yet).
  void reset(std::uint64_t session) {
    has_session_ = true;
    session_ = session;
    have_seq_ = false;
    bitmap_ = 0;
  }
  void clear() { has_session_ = have_seq_ = false; }
  // True if `seq` of the current session was not seen and is not older than the window;
  // it is then marked as seen.
  bool accept(std::uint32_t seq) {
    if (!have_seq_) {
      have_seq_ = true;
      highest_ = seq;
      bitmap_ = 1;
      return true;
    }
    const auto ahead = static_cast<std::int32_t>(seq - highest_);
    if (ahead > 0) {
      bitmap_ = std::uint32_t(ahead) >= kWidth ? 0 : bitmap_ << ahead;
      bitmap_ |= 1;
      highest_ = seq;
      return true;
    }
    const std::uint32_t behind = std::uint32_t(-std::int64_t(ahead));
    if (behind >= kWidth) return false;
    const std::uint64_t bit = std::uint64_t(1) << behind;
    if (bitmap_ & bit) return false;
    bitmap_ |= bit;
    return true;
  }

 private:
  bool has_session_ = false;
  bool have_seq_ = false;
  std::uint64_t session_ = 0;
  std::uint32_t highest_ = 0;
  std::uint64_t bitmap_ = 0;  // bit i: highest_ - i was seen
};

}  // namespace uvdar::protocol
