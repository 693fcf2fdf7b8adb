#include <gtest/gtest.h>

#include "daemon/subscriber_table.hpp"

using namespace uvdar::daemon;
using namespace std::chrono_literals;

TEST(SubscriberTable, CookieBindsAddressAndNonce) {
  SubscriberTable t(4);
  const auto now = SubscriberTable::Clock::now();
  const Endpoint a{0x0100007f, 0x1234}, b{0x0100007f, 0x1235};
  const std::uint64_t c = t.cookie(a, 99, now);
  EXPECT_TRUE(t.cookie_valid(a, 99, c, now));
  EXPECT_TRUE(t.cookie_valid(a, 99, c, now + 30s)) << "still valid in the next bucket";
  EXPECT_FALSE(t.cookie_valid(a, 99, c, now + 61s)) << "expired after two buckets";
  EXPECT_FALSE(t.cookie_valid(b, 99, c, now)) << "another port cannot reuse it";
  EXPECT_FALSE(t.cookie_valid(a, 98, c, now));
  SubscriberTable other(4);
  EXPECT_FALSE(other.cookie_valid(a, 99, c, now)) << "each daemon has its own key";
}

TEST(SubscriberTable, FixedCapacityLeasesAndRenewal) {
  SubscriberTable t(2);
  const auto now = SubscriberTable::Clock::now();
  const Endpoint a{1, 1}, b{2, 2}, c{3, 3};
  EXPECT_EQ(t.add_or_renew(a, 1, 1000ms, now), SubscriberTable::AddResult::kAdded);
  EXPECT_EQ(t.add_or_renew(b, 1, 1000ms, now), SubscriberTable::AddResult::kAdded);
  EXPECT_EQ(t.add_or_renew(c, 1, 1000ms, now), SubscriberTable::AddResult::kFull);
  EXPECT_EQ(t.add_or_renew(a, 1, 5000ms, now), SubscriberTable::AddResult::kRenewed);
  EXPECT_EQ(t.size(), 2u);
  EXPECT_EQ(t.expire(now + 2s), 1u) << "b's lease ran out, a was renewed";
  EXPECT_EQ(t.size(), 1u);
  EXPECT_EQ(t.add_or_renew(c, 1, 1000ms, now + 2s), SubscriberTable::AddResult::kAdded);
  EXPECT_TRUE(t.remove(a));
  EXPECT_FALSE(t.remove(a));
}
