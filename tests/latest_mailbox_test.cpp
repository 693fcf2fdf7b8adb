#include <gtest/gtest.h>

#include <thread>

#include "pipeline/latest_mailbox.hpp"

using uvdar::pipeline::LatestMailbox;

struct Payload {
  std::uint64_t a = 0, b = 0;  // the writer keeps b == 2*a: a torn read would break it
};

TEST(LatestMailbox, ReaderSeesNewestValue) {
  LatestMailbox<Payload> box;
  EXPECT_EQ(box.take_new(), nullptr);
  EXPECT_EQ(box.latest(), nullptr);
  for (std::uint64_t i = 1; i <= 3; ++i) {
    box.write_slot() = {i, 2 * i};
    box.publish();
  }
  const Payload* p = box.take_new();
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->a, 3u);
  EXPECT_EQ(box.take_new(), nullptr) << "nothing new since the last take";
  ASSERT_NE(box.latest(), nullptr);
  EXPECT_EQ(box.latest()->a, 3u);
}

TEST(LatestMailbox, ConcurrentReadsAreNeverTornOrOld) {
  LatestMailbox<Payload> box;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= 200'000; ++i) {
      Payload& p = box.write_slot();
      p.a = i;
      p.b = 2 * i;
      box.publish();
    }
    done = true;
  });
  std::uint64_t last = 0;
  bool consistent = true, monotonic = true;
  while (!done.load()) {
    if (const Payload* p = box.take_new()) {
      consistent &= p->b == 2 * p->a;
      monotonic &= p->a > last;
      last = p->a;
    }
  }
  writer.join();
  const Payload* p = box.latest();
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->a, 200'000u);
  EXPECT_TRUE(consistent);
  EXPECT_TRUE(monotonic);
}
