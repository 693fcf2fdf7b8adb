#pragma once
// A daemon config whose fake camera watches two talking transmitters (docs/com.md), shared
// by the tests that follow their messages to a client: DaemonMessages (the UDP client) and
// RosBridge.PublishesTheDaemonsMessages (UVDAR-COM's ROS topic).
// About 6 m away, 2.5 m apart: no LED of one near the other's in the image. One speaks
// UVDAR's framing (sender 2, its three message kinds in turn), one ours (sender 513), with
// short messages (2 payload bytes, 7 data periods) so that each is sent several times in a run.
#include <cstdint>
#include <string>

namespace uvdar::test {

inline std::string talking_transmitters_config(std::uint16_t port) {
  return "[daemon]\nwait_for_subscriber = true\n[network]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) +
         "\n[[camera]]\nbackend = \"fake\"\n[camera.clock]\nrate_hz = 60\n"
         "[camera.fake]\nseed = 7\n"
         "[[camera.fake.transmitter]]\ndistance_m = 6.0\nlateral_m = -1.5\nsignals = [0, 1, 2, 3]\n"
         "message_framing = \"uvdar\"\nmessage_count = 3\nmessage_sender = 2\n"
         "[[camera.fake.transmitter]]\ndistance_m = 6.0\nlateral_m = 1.0\nsignals = [4, 5, 6, 7]\n"
         "message_framing = \"ours\"\nmessage_count = 3\nmessage_payload_bytes = 2\nmessage_sender = 513\n";
}

}  // namespace uvdar::test
