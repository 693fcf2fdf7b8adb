#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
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

// The writer keeps publishing until the reader has taken kWanted distinct values (or a
// generous deadline passes), so reads and writes really overlap however the two threads
// are scheduled: a reader that saw nothing, or little, fails instead of passing vacuously.
TEST(LatestMailbox, ConcurrentReadsAreNeverTornOrOld) {
  constexpr std::uint64_t kWanted = 20'000;
  LatestMailbox<Payload> box;
  std::atomic<std::uint64_t> taken{0};
  std::atomic<bool> stop{false};
  std::uint64_t written = 0;
  std::thread writer([&] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!stop.load(std::memory_order_relaxed) && taken.load(std::memory_order_relaxed) < kWanted &&
           std::chrono::steady_clock::now() < deadline) {
      ++written;
      Payload& p = box.write_slot();
      p.a = written;
      p.b = 2 * written;
      box.publish();
    }
  });
  std::uint64_t last = 0, distinct = 0, torn = 0, old = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (distinct < kWanted && std::chrono::steady_clock::now() < deadline) {
    if (const Payload* p = box.take_new()) {
      torn += p->b != 2 * p->a;
      old += p->a <= last;
      last = p->a;
      taken.store(++distinct, std::memory_order_relaxed);
    }
  }
  stop = true;
  writer.join();
  EXPECT_EQ(distinct, kWanted) << "the reader took only " << distinct << " of " << written << " published values";
  EXPECT_EQ(torn, 0u) << "a read mixed two writes";
  EXPECT_EQ(old, 0u) << "a take returned a value no newer than the previous one";
  // After the writer stopped, the newest value is the last one written.
  const Payload* p = box.latest();
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->a, written);
  EXPECT_EQ(p->b, 2 * written);
}
