// Camera timestamps mapped onto the host clock: the pairing input that delivery jitter
// cannot move.
#include <gtest/gtest.h>

#include <random>

#include "drivers/device_clock_map.hpp"
#include "drivers/edge_frame_pairer.hpp"

using uvdar::drivers::ClockEdge;
using uvdar::drivers::DeviceClockMap;
using uvdar::drivers::EdgeFramePairer;
using uvdar::drivers::EdgeKind;

namespace {
constexpr std::int64_t kP = 33'333'333;  // 30 Hz
// A camera clock that started 12345 s before the host's and runs 80 ppm fast.
std::int64_t device_time(std::int64_t host_ns) { return 12'345'000'000'000 + host_ns + host_ns / 12'500; }
// Gives edge s of a 30 Hz clock to both pairers of a comparison; returns when its frame is
// exposed (1 ms after it).
std::int64_t step(std::uint64_t s, EdgeFramePairer& a, EdgeFramePairer& b) {
  const ClockEdge e{EdgeKind::kFalling, 1'000'000'000 + std::int64_t(s) * kP, s};
  a.on_edge(e);
  b.on_edge(e);
  return e.t_mono_ns + 1'000'000;
}
}  // namespace

TEST(DeviceClockMap, TriggeredFramesKeepTheirEdgeThroughDeliveryJitterThatArrivalTimeCannot) {
  // Every frame is exposed 1 ms after its edge and delivered 2 ms later, plus a delay that
  // is usually small and every 7th frame 20-35 ms (a loaded machine): past the pairing
  // window's 0.75 period for some of them.
  std::mt19937 rng(11);
  std::uniform_int_distribution<std::int64_t> small(0, 500'000), large(20'000'000, 35'000'000);
  DeviceClockMap map;
  EdgeFramePairer by_camera(kP, 4'000'000), by_arrival(kP, 4'000'000);
  int wrong_by_camera = 0, wrong_by_arrival = 0;
  for (std::uint64_t s = 0; s < 300; ++s) {
    const std::int64_t exposed = step(s, by_camera, by_arrival);
    const std::int64_t arrival = exposed + 2'000'000 + (s % 7 == 3 ? large(rng) : small(rng));
    const std::int64_t mapped = map.to_host(device_time(exposed), arrival);
    EXPECT_LE(mapped, arrival);
    if (s >= 1) {
      // The least-delayed delivery so far is the offset: within its small jitter.
      EXPECT_NEAR(double(mapped - exposed), 2.25e6, 0.3e6) << "frame " << s;
    }
    ClockEdge got;
    if (!by_camera.pair(mapped, got) || got.seq != s) ++wrong_by_camera;
    if (!by_arrival.pair(arrival, got) || got.seq != s) ++wrong_by_arrival;
  }
  EXPECT_EQ(wrong_by_camera, 0);
  EXPECT_GT(wrong_by_arrival, 10) << "the delays are large enough to defeat pairing by arrival";
  EXPECT_EQ(map.jumps(), 0u);
}

TEST(DeviceClockMap, FollowsDriftAndStartsOverWhenTheDeviceClockJumps) {
  DeviceClockMap map;
  // 200 ppm slow device: 10 minutes drift by 120 ms, far more than a period. The window's
  // minimum lags the drift by at most its length: 64 frames x 6.7 us = 0.43 ms.
  std::int64_t host = 5'000'000'000;
  for (int i = 0; i < 18'000; ++i, host += kP) {
    const std::int64_t device = host - (host / 5'000);
    const std::int64_t mapped = map.to_host(device, host + 3'000'000);
    if (i > 0) {
      EXPECT_NEAR(double(mapped - host), 3e6, 0.45e6) << "frame " << i;
    }
  }
  EXPECT_EQ(map.jumps(), 0u);
  // The camera was reset: its clock restarts at zero.
  host += kP;
  EXPECT_EQ(map.to_host(0, host + 3'000'000), host + 3'000'000) << "a jump: the frame's own arrival";
  EXPECT_EQ(map.jumps(), 1u);
  EXPECT_EQ(map.samples(), 1u);
  for (int i = 1; i < 10; ++i) {
    const std::int64_t mapped = map.to_host(std::int64_t(i) * kP, host + std::int64_t(i) * kP + 3'000'000);
    EXPECT_EQ(mapped, host + std::int64_t(i) * kP + 3'000'000);
  }
}

// For the first 40 frames every delivery is 30 ms late (a loaded machine), then 2 ms. While
// all are late the offset cannot tell, and the pairer learns a latency of ~31 ms. When the
// deliveries speed up the offset drops by 28 ms and mapped times become right. The pairer's
// own mapping moves its latency with the offset, so no frame is lost. A pairer fed by a lone
// DeviceClockMap keeps the 31 ms: the first prompt frame misses its edge's window and is
// a gap, and only its delay (less than the least one) teaches the pairer the latency back
// (EdgeFramePairer.ALateFirstFrameDoesNotNumberTheRunOneEdgeLate); before that rule, every
// frame from then on was given the edge before its own.
TEST(DeviceClockMap, ASpellOfLateDeliveriesDoesNotLeaveThePairingAPeriodOff) {
  EdgeFramePairer with_map(kP, 9'000'000), lone(kP, 9'000'000);
  DeviceClockMap separate;
  int wrong_with = 0, wrong_lone = 0, gaps_with = 0, gaps_lone = 0;
  for (std::uint64_t s = 0; s < 120; ++s) {
    const std::int64_t exposed = step(s, with_map, lone);
    const std::int64_t arrival = exposed + (s < 40 ? 30'000'000 : 2'000'000);
    ClockEdge got;
    const bool placed_with = with_map.pair(with_map.map_device_time(device_time(exposed), arrival), got);
    const bool right_with = placed_with && got.seq == s;
    const bool placed_lone = lone.pair(separate.to_host(device_time(exposed), arrival), got);
    const bool right_lone = placed_lone && got.seq == s;
    if (s >= 40) {
      wrong_with += placed_with && !right_with;
      wrong_lone += placed_lone && !right_lone;
      gaps_with += !placed_with;
      gaps_lone += !placed_lone;
    }
  }
  EXPECT_EQ(wrong_with, 0);
  EXPECT_EQ(gaps_with, 0) << "the latency moved with the offset";
  EXPECT_EQ(wrong_lone, 0) << "a lone map's pairer is never a period off either";
  EXPECT_GE(gaps_lone, 1) << "but it lost the frame that taught it";
  EXPECT_LT(with_map.latency_ns(), 5'000'000) << "exposure 1 ms + least delivery 2 ms, learned";
}
