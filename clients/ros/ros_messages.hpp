#pragma once
// The message types the bridge publishes, instantiated with an allocator that C++20 code can
// hand to roscpp 1.15: its serialization.h and Debian's prebuilt message headers rebind
// allocators as Alloc::rebind<U>::other, a member C++20 removed from std::allocator. This
// one is std::allocator plus that member: the same memory, the same messages on the wire.
#include <memory>

#include <std_msgs/Float32.h>

#include "mrs_msgs/PoseWithCovarianceArrayStamped.h"
#include "uvdar_core/ImagePointsWithFloatStamped.h"
#include "uvdar_core/RecMsg.h"
#include "uvdar_rx/NeighbourBearings.h"

namespace uvdar::ros_bridge {

template <typename T>
struct RosAllocator : std::allocator<T> {
  using value_type = T;
  template <typename U>
  struct rebind {
    using other = RosAllocator<U>;
  };
  RosAllocator() noexcept = default;
  template <typename U>
  RosAllocator(const RosAllocator<U>&) noexcept {}  // NOLINT: allocators convert implicitly
};

using BlinkersSeenMsg = uvdar_core::ImagePointsWithFloatStamped_<RosAllocator<void>>;
using NeighbourBearingsMsg = uvdar_rx::NeighbourBearings_<RosAllocator<void>>;
using FramerateMsg = std_msgs::Float32;
using ReceivedMessageMsg = uvdar_core::RecMsg_<RosAllocator<void>>;
using MeasuredPosesMsg = mrs_msgs::PoseWithCovarianceArrayStamped_<RosAllocator<void>>;

}  // namespace uvdar::ros_bridge
