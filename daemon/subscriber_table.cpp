#include "daemon/subscriber_table.hpp"

#include <cstring>
#include <random>

#include "daemon/siphash.hpp"

namespace uvdar::daemon {

SubscriberTable::SubscriberTable(std::size_t capacity) : entries_(capacity) {
  std::random_device rd;  // a fresh key per daemon start: old cookies die with it
  for (std::size_t i = 0; i < sizeof key_; i += 4) {
    const std::uint32_t r = rd();
    std::memcpy(key_ + i, &r, 4);
  }
}

std::uint64_t SubscriberTable::cookie_for_bucket(const Endpoint& ep, std::uint64_t nonce, std::uint64_t bucket) const {
  std::uint8_t msg[22];
  std::memcpy(msg, &ep.ip, 4);
  std::memcpy(msg + 4, &ep.port, 2);
  std::memcpy(msg + 6, &nonce, 8);
  std::memcpy(msg + 14, &bucket, 8);
  return siphash24(key_, msg, sizeof msg);
}

namespace {
std::uint64_t bucket_of(SubscriberTable::Clock::time_point now, std::uint32_t seconds) {
  return std::uint64_t(std::chrono::duration_cast<std::chrono::seconds>(now.time_since_epoch()).count()) / seconds;
}
}  // namespace

std::uint64_t SubscriberTable::cookie(const Endpoint& ep, std::uint64_t nonce, Clock::time_point now) const {
  return cookie_for_bucket(ep, nonce, bucket_of(now, kBucketSeconds));
}

bool SubscriberTable::cookie_valid(const Endpoint& ep, std::uint64_t nonce, std::uint64_t c, Clock::time_point now) const {
  const std::uint64_t b = bucket_of(now, kBucketSeconds);
  return c == cookie_for_bucket(ep, nonce, b) || c == cookie_for_bucket(ep, nonce, b - 1);
}

SubscriberTable::AddResult SubscriberTable::add_or_renew(const Endpoint& ep, std::uint64_t nonce,
                                                         std::chrono::milliseconds lease, Clock::time_point now) {
  for (Entry& e : entries_)
    if (e.active && e.endpoint == ep) {
      e.expires = now + lease;
      e.nonce = nonce;
      return AddResult::kRenewed;
    }
  // An inactive slot that remembers this endpoint first: its request window stays with it.
  Entry* slot = nullptr;
  for (Entry& e : entries_)
    if (!e.active && (!slot || e.endpoint == ep)) slot = &e;
  if (!slot) return AddResult::kFull;
  Entry fresh;
  fresh.endpoint = ep;
  fresh.nonce = nonce;
  fresh.expires = now + lease;
  fresh.active = true;
  if (slot->endpoint == ep) {
    fresh.requests = slot->requests;
    fresh.last_request = slot->last_request;
  }
  *slot = fresh;
  return AddResult::kAdded;
}

SubscriberTable::Entry* SubscriberTable::find(const Endpoint& ep) {
  Entry* inactive = nullptr;
  for (Entry& e : entries_) {
    if (!(e.endpoint == ep)) continue;
    if (e.active) return &e;
    inactive = &e;
  }
  return inactive;
}

bool SubscriberTable::remove(const Endpoint& ep) {
  for (Entry& e : entries_)
    if (e.active && e.endpoint == ep) {
      e.active = false;
      return true;
    }
  return false;
}

std::size_t SubscriberTable::expire(Clock::time_point now) {
  std::size_t n = 0;
  for (Entry& e : entries_)
    if (e.active && e.expires <= now) {
      e.active = false;
      ++n;
    }
  return n;
}

std::size_t SubscriberTable::size() const {
  std::size_t n = 0;
  for (const Entry& e : entries_) n += e.active;
  return n;
}

}  // namespace uvdar::daemon
