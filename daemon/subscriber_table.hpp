#pragma once
// Who receives the stream. A fixed-size table (no growth, so a flood of requests cannot
// exhaust memory); an entry exists only for an address that proved it receives our
// datagrams by echoing a cookie, and lives for a lease the client renews.
//
// Thread-bound: used only from the network thread.
#include <netinet/in.h>

#include <chrono>
#include <cstdint>
#include <optional>
#include <vector>

#include "protocol/auth.hpp"

namespace uvdar::daemon {

struct Endpoint {
  std::uint32_t ip = 0;    // network byte order
  std::uint16_t port = 0;  // network byte order
  bool operator==(const Endpoint&) const = default;
};

class SubscriberTable {
 public:
  using Clock = std::chrono::steady_clock;
  struct Entry {
    Endpoint endpoint;
    std::uint64_t nonce = 0;
    Clock::time_point expires{};
    std::uint32_t next_seq = 0;
    bool active = false;
    // Authentication (network.auth): the session our stream to it is sealed with, and the
    // replay window over its requests, remembered (also once inactive) while a replay could
    // still carry a valid cookie.
    std::uint64_t session = 0;
    protocol::ReplayWindow requests;
    Clock::time_point last_request{};
  };

  explicit SubscriberTable(std::size_t capacity);

  // Cookies: valid for the current and the previous time bucket of `bucket_s` seconds.
  std::uint64_t cookie(const Endpoint& ep, std::uint64_t nonce, Clock::time_point now) const;
  bool cookie_valid(const Endpoint& ep, std::uint64_t nonce, std::uint64_t cookie, Clock::time_point now) const;
  [[nodiscard]] std::uint32_t cookie_lifetime_ms() const { return kBucketSeconds * 1000; }

  enum class AddResult { kAdded, kRenewed, kFull };
  AddResult add_or_renew(const Endpoint& ep, std::uint64_t nonce, std::chrono::milliseconds lease, Clock::time_point now);
  bool remove(const Endpoint& ep);
  // The entry of `ep`: the active one, else an inactive one that still remembers it.
  Entry* find(const Endpoint& ep);
  // Drops expired leases; returns how many.
  std::size_t expire(Clock::time_point now);

  [[nodiscard]] std::size_t size() const;
  [[nodiscard]] std::size_t capacity() const { return entries_.size(); }
  std::vector<Entry>& entries() { return entries_; }

 private:
  static constexpr std::uint32_t kBucketSeconds = 30;
  std::uint64_t cookie_for_bucket(const Endpoint& ep, std::uint64_t nonce, std::uint64_t bucket) const;
  std::uint8_t key_[16];
  std::vector<Entry> entries_;  // sized once
};

}  // namespace uvdar::daemon
