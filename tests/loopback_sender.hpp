#pragma once
// A UDP socket that sends crafted datagrams to a port on loopback: a daemon or a forger as
// a client under test sees them. Shared by the protocol client tests.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>

namespace uvdar::test {

struct LoopbackSender {
  int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  explicit LoopbackSender(std::uint16_t port) {
    to.sin_family = AF_INET;
    to.sin_port = htons(port);
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  }
  ~LoopbackSender() { ::close(fd); }
  LoopbackSender(const LoopbackSender&) = delete;
  LoopbackSender& operator=(const LoopbackSender&) = delete;
  void send(const std::uint8_t* data, std::size_t n) const {
    ASSERT_GT(n, 0u);
    ASSERT_EQ(::sendto(fd, data, n, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to), ssize_t(n));
  }
};

}  // namespace uvdar::test
