// A non-blocking IPv4/IPv6 UDP sender. A receiver that is absent or goes away only shows up as
// counted send errors: UDP has no connection to lose, and the socket never blocks the caller.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>

#include <sys/socket.h>

namespace motus::vtuber {

class UdpSocket {
 public:
  // Resolves host (name or literal) and port; throws motus::InputError naming "host:port".
  UdpSocket(const std::string& host, int port);
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  // Sends one datagram without blocking; false if the kernel refused it (no buffer, no route,
  // ICMP port unreachable reported from an earlier datagram).
  bool send(const uint8_t* data, size_t size);

 private:
  int fd_ = -1;
  sockaddr_storage addr_{};
  socklen_t addr_len_ = 0;
};

}  // namespace motus::vtuber
