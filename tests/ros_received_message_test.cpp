// The ROS bridge's UVDAR-COM received-message layout (uvdar_core/RecMsg): each kind of
// decoded message as UVDAR's legacy receiver would publish it (../shared/notes/uvdar-com.md).
#include <gtest/gtest.h>

#include "clients/ros/frame_messages.hpp"

using namespace uvdar;

TEST(RosReceivedMessage, EachKindInUvdarsLayout) {
  ros_bridge::ReceivedMessageMsg out;
  protocol::MessageRecord status;
  status.sender = 3;
  status.uvdar_kind = protocol::UvdarFrameKind::kStatus;
  status.uvdar_enable = 1;
  status.uvdar_angle_code = 8;
  ros_bridge::fill_received_message(status, out);
  EXPECT_EQ(out.uav_id, 3);
  EXPECT_FLOAT_EQ(out.heading, 180.f) << "22.5 deg x H";
  EXPECT_EQ(out.msg_type, 1) << "the enable flag";
  EXPECT_FALSE(out.pl_carrying);
  EXPECT_TRUE(out.payload.empty());

  protocol::MessageRecord one = status;
  one.uvdar_kind = protocol::UvdarFrameKind::kOnePayload;
  one.type = 2;
  one.uvdar_value = 13;
  ros_bridge::fill_received_message(one, out);
  EXPECT_TRUE(out.pl_carrying);
  EXPECT_EQ(out.msg_type, 2);
  EXPECT_FLOAT_EQ(out.heading, 0.f);
  ASSERT_EQ(out.payload.size(), 1u);
  EXPECT_FLOAT_EQ(out.payload[0], 13.f);

  protocol::MessageRecord two = status;
  two.uvdar_kind = protocol::UvdarFrameKind::kTwoPayloads;
  two.uvdar_azimuth = 4;
  two.uvdar_velocity = 7;
  ros_bridge::fill_received_message(two, out);
  EXPECT_TRUE(out.pl_carrying);
  EXPECT_EQ(out.msg_type, 0);
  ASSERT_EQ(out.payload.size(), 2u);
  EXPECT_FLOAT_EQ(out.payload[0], 90.f) << "22.5 deg x azimuth";
  EXPECT_FLOAT_EQ(out.payload[1], 0.7f) << "0.1 x velocity";

  protocol::MessageRecord ours;
  ours.framing = protocol::MessageFraming::kOurs;
  ours.sender = 513;
  ours.type = 9;
  ours.length = 3;
  ours.payload = {1, 2, 250, 7};
  ros_bridge::fill_received_message(ours, out);
  EXPECT_EQ(out.uav_id, 513);
  EXPECT_EQ(out.msg_type, 9);
  EXPECT_TRUE(out.pl_carrying);
  EXPECT_EQ(std::vector<float>(out.payload.begin(), out.payload.end()), (std::vector<float>{1.f, 2.f, 250.f}));
}
