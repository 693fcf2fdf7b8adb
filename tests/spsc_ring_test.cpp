#include <gtest/gtest.h>

#include <thread>

#include "pipeline/doorbell.hpp"
#include "pipeline/spsc_ring.hpp"

using uvdar::pipeline::Doorbell;
using uvdar::pipeline::SpscRing;

TEST(SpscRing, RefusesWhenFullAndKeepsOrder) {
  SpscRing<int> ring(3);
  EXPECT_EQ(ring.capacity(), 3u);
  EXPECT_TRUE(ring.try_push(1));
  EXPECT_TRUE(ring.try_push(2));
  EXPECT_TRUE(ring.try_push(3));
  EXPECT_FALSE(ring.try_push(4)) << "a full ring must refuse, never overwrite or block";
  ASSERT_NE(ring.front(), nullptr);
  EXPECT_EQ(*ring.front(), 1);
  ring.pop();
  EXPECT_TRUE(ring.try_push(4));
  for (int want : {2, 3, 4}) {
    ASSERT_NE(ring.front(), nullptr);
    EXPECT_EQ(*ring.front(), want);
    ring.pop();
  }
  EXPECT_EQ(ring.front(), nullptr);
  EXPECT_TRUE(ring.empty());
}

TEST(SpscRing, InPlaceReserveCommit) {
  SpscRing<std::array<int, 64>> ring(2);
  auto* slot = ring.try_reserve();
  ASSERT_NE(slot, nullptr);
  (*slot)[63] = 42;
  EXPECT_TRUE(ring.empty()) << "nothing is visible before commit";
  ring.commit();
  ASSERT_NE(ring.front(), nullptr);
  EXPECT_EQ((*ring.front())[63], 42);
}

// Threaded fuzz: a producer pushes a counting sequence as fast as it can, dropping when
// full; the consumer must see a strictly increasing subsequence and everything pushed.
TEST(SpscRing, ThreadedProducerConsumer) {
  SpscRing<std::uint64_t> ring(8);
  Doorbell bell;
  constexpr std::uint64_t kItems = 300'000;
  std::atomic<bool> done{false};
  std::uint64_t pushed = 0, dropped = 0;
  std::thread producer([&] {
    for (std::uint64_t i = 1; i <= kItems; ++i) {
      if (ring.try_push(i)) {
        ++pushed;
        bell.ring();
      } else {
        ++dropped;
      }
    }
    done = true;
    bell.ring();
  });
  std::uint64_t last = 0, received = 0;
  bool ordered = true;
  while (true) {
    if (std::uint64_t* v = ring.front()) {
      ordered &= *v > last;
      last = *v;
      ++received;
      ring.pop();
      continue;
    }
    if (done.load() && ring.empty()) break;
    uvdar::pipeline::wait_for(bell, [&] { return !ring.empty() || done.load(); }, 100, 1'000'000);
  }
  producer.join();
  EXPECT_TRUE(ordered);
  EXPECT_EQ(received, pushed);
  EXPECT_EQ(pushed + dropped, kItems);
}

TEST(Doorbell, WakesASleeper) {
  Doorbell bell;
  std::atomic<bool> flag{false};
  std::thread sleeper([&] {
    while (!flag.load()) uvdar::pipeline::wait_for(bell, [&] { return flag.load(); }, 0, 2'000'000'000L);
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const auto t0 = std::chrono::steady_clock::now();
  flag = true;
  bell.ring();
  sleeper.join();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(1000))
      << "the ring must wake the sleeper long before its 2 s timeout";
}
