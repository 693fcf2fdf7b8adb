#include "protocol/auth.hpp"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "protocol/byte_io.hpp"

namespace uvdar::protocol {

static_assert(crypto_auth_BYTES == kTagSize && crypto_auth_KEYBYTES == kKeySize,
              "crypto_auth is HMAC-SHA-512-256: 32-byte keys and tags");

namespace {

// sodium_init() is idempotent and thread-safe; every entry point that uses libsodium's
// RNG calls it first. crypto_auth itself needs no initialisation.
bool sodium_ready() {
  static const bool ok = sodium_init() >= 0;
  return ok;
}

constexpr std::size_t kTrailerKeyId = 0, kTrailerSession = 4, kTrailerTag = 12;

void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = std::uint8_t(v >> (8 * i));
}
void put_u64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = std::uint8_t(v >> (8 * i));
}
std::uint32_t get_u32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
std::uint64_t get_u64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

AuthKey make_key(std::span<const std::uint8_t, kKeySize> bytes) {
  AuthKey k;
  std::memcpy(k.bytes.data(), bytes.data(), kKeySize);
  static constexpr char kIdLabel[] = "uvdar key id";
  std::uint8_t tag[kTagSize];
  crypto_auth(tag, reinterpret_cast<const unsigned char*>(kIdLabel), sizeof kIdLabel - 1, k.bytes.data());
  k.id = get_u32(tag);
  sodium_memzero(tag, sizeof tag);
  return k;
}

std::string key_generation_hint(const std::string& path) {
  return "generate one with: uvdar-rx --generate-key " + path +
         "  (or: (umask 077; od -An -vtx1 -N32 /dev/urandom | tr -d ' \\n' > " + path + "))";
}

std::string parse_key_text(const std::string& text, const std::string& path, AuthKey& out) {
  std::size_t end = text.size();
  while (end > 0 && (text[end - 1] == '\n' || text[end - 1] == '\r' || text[end - 1] == ' ')) --end;
  if (end != 2 * kKeySize)
    return path + ": a key file holds 64 hex digits (a 32-byte key), this one holds " + std::to_string(end) +
           " characters; " + key_generation_hint(path);
  std::uint8_t raw[kKeySize];
  for (std::size_t i = 0; i < kKeySize; ++i) {
    const int hi = hex_value(text[2 * i]), lo = hex_value(text[2 * i + 1]);
    if (hi < 0 || lo < 0) {
      sodium_memzero(raw, sizeof raw);
      return path + ": character " + std::to_string(2 * i + (hi < 0 ? 1 : 2)) +
             " is not a hex digit (a key file holds 64 hex digits); " + key_generation_hint(path);
    }
    raw[i] = std::uint8_t(hi * 16 + lo);
  }
  out = make_key(std::span<const std::uint8_t, kKeySize>(raw, kKeySize));
  sodium_memzero(raw, sizeof raw);
  return {};
}

std::string load_key_file(const std::string& path, AuthKey& out) {
  if (path.empty()) return "no key file given; " + key_generation_hint("/etc/uvdar-rx/swarm.key");
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0)
    return path + ": cannot open the key file (" + std::strerror(errno) + "); " +
           (errno == ENOENT ? key_generation_hint(path) : std::string("check its path and that this user may read it"));
  struct stat st {};
  std::string err;
  char buf[2 * kKeySize + 8];
  ssize_t n = -1;
  if (::fstat(fd, &st) != 0) err = path + ": " + std::strerror(errno);
  else if (!S_ISREG(st.st_mode)) err = path + ": the key file is not a regular file";
  else if (st.st_mode & (S_IRWXG | S_IRWXO)) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", unsigned(st.st_mode & 07777));
    err = path + ": the key file is accessible to group or other users (mode " + mode +
          "); anyone who reads it can forge reports: run chmod 600 " + path + " (owner root, or the daemon's user)";
  } else if (st.st_size > off_t(sizeof buf - 1)) {
    err = path + ": a key file holds 64 hex digits (a 32-byte key), this one is " + std::to_string(st.st_size) +
          " bytes; " + key_generation_hint(path);
  } else {
    n = ::read(fd, buf, sizeof buf - 1);
    if (n < 0) err = path + ": " + std::strerror(errno);
  }
  ::close(fd);
  if (err.empty()) err = parse_key_text(std::string(buf, std::size_t(n)), path, out);
  sodium_memzero(buf, sizeof buf);
  return err;
}

std::string generate_key_file(const std::string& path) {
  if (!sodium_ready()) return "libsodium failed to initialise";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0600);
  if (fd < 0)
    return path + ": cannot create the key file (" + std::strerror(errno) + ")" +
           (errno == EEXIST ? std::string("; it exists already: remove it first to replace the key") : "");
  std::uint8_t raw[kKeySize];
  randombytes_buf(raw, sizeof raw);
  char hex[2 * kKeySize + 2];
  sodium_bin2hex(hex, sizeof hex, raw, sizeof raw);
  hex[2 * kKeySize] = '\n';
  const bool ok = ::write(fd, hex, 2 * kKeySize + 1) == ssize_t(2 * kKeySize + 1) && ::fsync(fd) == 0;
  sodium_memzero(raw, sizeof raw);
  sodium_memzero(hex, sizeof hex);
  ::close(fd);
  if (!ok) {
    ::unlink(path.c_str());
    return path + ": cannot write the key file";
  }
  return {};
}

std::size_t seal(std::span<std::uint8_t> buf, std::size_t len, const AuthKey& key, std::uint64_t session) {
  const std::size_t total = len + kAuthTrailerSize;
  if (len < kHeaderSize || total > kMaxDatagram || total > buf.size()) return 0;
  buf[7] |= kFlagAuthenticated;
  buf[8] = std::uint8_t(total);
  buf[9] = std::uint8_t(total >> 8);
  std::uint8_t* t = buf.data() + len;
  put_u32(t + kTrailerKeyId, key.id);
  put_u64(t + kTrailerSession, session);
  crypto_auth(t + kTrailerTag, buf.data(), total - kTagSize, key.bytes.data());
  return total;
}

void reseal(std::span<std::uint8_t> d, const AuthKey& key, std::uint32_t seq, std::uint64_t session) {
  if (d.size() < kHeaderSize + kAuthTrailerSize) return;
  patch_sequence(d, seq);
  std::uint8_t* t = d.data() + d.size() - kAuthTrailerSize;
  put_u64(t + kTrailerSession, session);
  crypto_auth(t + kTrailerTag, d.data(), d.size() - kTagSize, key.bytes.data());
}

std::string_view to_string(AuthResult r) {
  switch (r) {
    case AuthResult::kOk: return "ok";
    case AuthResult::kUnauthenticated: return "no authentication trailer";
    case AuthResult::kWrongKey: return "sealed with another key";
    case AuthResult::kBadTag: return "bad tag";
  }
  return "unknown";
}

AuthResult verify(const Parsed& p, std::span<const std::uint8_t> d, const AuthKey& key, std::uint64_t& session) {
  if (!(p.header.flags & kFlagAuthenticated) || p.trailer.size() != kAuthTrailerSize ||
      d.size() != p.header.length)
    return AuthResult::kUnauthenticated;
  const std::uint8_t* t = p.trailer.data();
  // The tag decides; the key id only names the failure when the tag is wrong.
  if (crypto_auth_verify(t + kTrailerTag, d.data(), d.size() - kTagSize, key.bytes.data()) != 0)
    return get_u32(t + kTrailerKeyId) == key.id ? AuthResult::kBadTag : AuthResult::kWrongKey;
  session = get_u64(t + kTrailerSession);
  return AuthResult::kOk;
}

}  // namespace uvdar::protocol
