#include "runtime/vtuber/udp_socket.h"

#include <cerrno>
#include <cstring>

#include "runtime/error.h"

#ifdef _WIN32
#include <mutex>

namespace motus::vtuber {

// Winsock: started once per process (never cleaned up: sockets may live until exit). A
// connected UDP socket reports an earlier ICMP "port unreachable" as WSAECONNRESET on a later
// send, as Linux reports ECONNREFUSED.
namespace {
void winsock_start() {
  static std::once_flag once;
  std::call_once(once, [] {
    WSADATA d;
    WSAStartup(MAKEWORD(2, 2), &d);
  });
}
std::string wsa_text(int e) {
  char buf[256] = {};
  FormatMessageA(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, nullptr, static_cast<DWORD>(e), 0, buf,
                 sizeof buf, nullptr);
  std::string s(buf);
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == '.')) s.pop_back();
  return s.empty() ? "Winsock error " + std::to_string(e) : s;
}
}  // namespace

UdpSocket::UdpSocket(const std::string& host, int port) {
  const std::string where = host + ":" + std::to_string(port);
  if (port <= 0 || port > 65535) throw InputError(where, "UDP port must be 1..65535");
  winsock_start();
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const int rc = getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res);
  if (rc != 0 || !res) throw InputError(where, "cannot resolve host: " + wsa_text(rc));
  std::memcpy(&addr_, res->ai_addr, res->ai_addrlen);
  addr_len_ = static_cast<socklen_t>(res->ai_addrlen);
  fd_ = ::socket(res->ai_family, SOCK_DGRAM, 0);
  freeaddrinfo(res);
  if (fd_ == INVALID_SOCKET) throw RuntimeError(where + ": cannot open UDP socket: " + wsa_text(WSAGetLastError()));
  u_long nonblocking = 1;
  ioctlsocket(fd_, FIONBIO, &nonblocking);
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr_), addr_len_) != 0) {
    const int e = WSAGetLastError();
    closesocket(fd_);
    fd_ = INVALID_SOCKET;
    throw InputError(where, "cannot send there: " + wsa_text(e));
  }
}

UdpSocket::~UdpSocket() {
  if (fd_ != INVALID_SOCKET) closesocket(fd_);
}

UdpSocket::SendResult UdpSocket::send(const uint8_t* data, size_t size) {
  const int n = ::send(fd_, reinterpret_cast<const char*>(data), static_cast<int>(size), 0);
  if (n == static_cast<int>(size)) return SendResult::kSent;
  return n < 0 && WSAGetLastError() == WSAECONNRESET ? SendResult::kRefused : SendResult::kFailed;
}

}  // namespace motus::vtuber

#else
#include <fcntl.h>
#include <netdb.h>
#include <unistd.h>

namespace motus::vtuber {

UdpSocket::UdpSocket(const std::string& host, int port) {
  const std::string where = host + ":" + std::to_string(port);
  if (port <= 0 || port > 65535) throw InputError(where, "UDP port must be 1..65535");
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const int rc = getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res);
  if (rc != 0 || !res) throw InputError(where, std::string("cannot resolve host: ") + gai_strerror(rc));
  std::memcpy(&addr_, res->ai_addr, res->ai_addrlen);
  addr_len_ = static_cast<socklen_t>(res->ai_addrlen);
  fd_ = ::socket(res->ai_family, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  freeaddrinfo(res);
  if (fd_ < 0) throw RuntimeError(where + ": cannot open UDP socket: " + std::strerror(errno));
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr_), addr_len_) != 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    throw InputError(where, std::string("cannot send there: ") + std::strerror(e));
  }
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

UdpSocket::SendResult UdpSocket::send(const uint8_t* data, size_t size) {
  const ssize_t n = ::send(fd_, data, size, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(size)) return SendResult::kSent;
  return n < 0 && errno == ECONNREFUSED ? SendResult::kRefused : SendResult::kFailed;
}

}  // namespace motus::vtuber
#endif
