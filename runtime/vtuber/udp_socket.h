// A non-blocking IPv4/IPv6 UDP sender. The socket is connected to its one destination so that
// the kernel reports an ICMP "port unreachable" (nothing listening there) on a later send; UDP
// has no acknowledgement otherwise, so silence from a remote host proves nothing. The socket
// never blocks the caller.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>

#ifdef _WIN32
#include <winsock2.h>
#include <ws2tcpip.h>
#else
#include <sys/socket.h>
#endif

namespace motus::vtuber {

class UdpSocket {
 public:
  // Resolves host (name or literal) and port; throws motus::InputError naming "host:port".
  UdpSocket(const std::string& host, int port);
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  enum class SendResult { kSent, kRefused, kFailed };
  // Sends one datagram without blocking. kRefused: an earlier datagram came back "port
  // unreachable" (nobody listens; this one was not sent); kFailed: no buffer, no route, ...
  SendResult send(const uint8_t* data, size_t size);

 private:
#ifdef _WIN32
  SOCKET fd_ = INVALID_SOCKET;
#else
  int fd_ = -1;
#endif
  sockaddr_storage addr_{};
  socklen_t addr_len_ = 0;
};

}  // namespace motus::vtuber
