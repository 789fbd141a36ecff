#include "rtde/socket.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fmt/format.h>

namespace forceverify::rtde::internal {
namespace {

std::string Errno(int err) { return std::strerror(err); }

int PollOne(int fd, short events, std::chrono::milliseconds timeout) {
  pollfd pfd{fd, events, 0};
  while (true) {
    const int rc = ::poll(&pfd, 1, static_cast<int>(timeout.count()));
    if (rc < 0 && errno == EINTR) continue;
    return rc;
  }
}

void SetNoDelay(int fd) {
  int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
}

}  // namespace

Socket& Socket::operator=(Socket&& other) noexcept {
  if (this != &other) {
    Close();
    fd_ = other.fd_;
    other.fd_ = -1;
  }
  return *this;
}

void Socket::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void Socket::ShutdownBoth() {
  if (fd_ >= 0) ::shutdown(fd_, SHUT_RDWR);
}

Result<Socket> Socket::Connect(const std::string& host, uint16_t port,
                               std::chrono::milliseconds timeout) {
  const std::string where = fmt::format("{}:{}", host, port);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const std::string port_text = std::to_string(port);
  if (int rc = ::getaddrinfo(host.c_str(), port_text.c_str(), &hints, &res); rc != 0) {
    return Unavailable(fmt::format("cannot resolve robot address {}: {}", where, ::gai_strerror(rc)));
  }
  std::string last_error = "no address";
  for (addrinfo* ai = res; ai != nullptr; ai = ai->ai_next) {
    int fd = ::socket(ai->ai_family, ai->ai_socktype | SOCK_CLOEXEC, ai->ai_protocol);
    if (fd < 0) {
      last_error = Errno(errno);
      continue;
    }
    Socket s(fd);
    const int flags = ::fcntl(fd, F_GETFL, 0);
    ::fcntl(fd, F_SETFL, flags | O_NONBLOCK);
    int rc = ::connect(fd, ai->ai_addr, ai->ai_addrlen);
    if (rc < 0 && errno == EINPROGRESS) {
      const int prc = PollOne(fd, POLLOUT, timeout);
      if (prc == 0) {
        last_error = fmt::format("no answer within {} ms", timeout.count());
        continue;
      }
      int err = 0;
      socklen_t len = sizeof(err);
      ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
      rc = err == 0 ? 0 : -1;
      errno = err;
    }
    if (rc < 0) {
      last_error = Errno(errno);
      continue;
    }
    ::fcntl(fd, F_SETFL, flags);
    SetNoDelay(fd);
    ::freeaddrinfo(res);
    return s;
  }
  ::freeaddrinfo(res);
  return Unavailable(fmt::format("cannot connect to robot {}: {}", where, last_error));
}

Result<Socket> Socket::Listen(const std::string& host, uint16_t port) {
  int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return IOError(fmt::format("socket(): {}", Errno(errno)));
  Socket s(fd);
  int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  if (::inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1) {
    return InvalidArgument(fmt::format("listen address '{}' is not an IPv4 address", host));
  }
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) < 0) {
    return Unavailable(fmt::format("cannot bind {}:{}: {}", host, port, Errno(errno)));
  }
  if (::listen(fd, 4) < 0) return IOError(fmt::format("listen(): {}", Errno(errno)));
  return s;
}

Result<Socket> Socket::Accept(std::chrono::milliseconds timeout) {
  const int prc = PollOne(fd_, POLLIN, timeout);
  if (prc == 0) return Unavailable(fmt::format("no client connected within {} ms", timeout.count()));
  if (prc < 0) return IOError(fmt::format("poll(): {}", Errno(errno)));
  int fd = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
  if (fd < 0) return IOError(fmt::format("accept(): {}", Errno(errno)));
  SetNoDelay(fd);
  return Socket(fd);
}

Status Socket::WriteAll(std::span<const uint8_t> bytes) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == EPIPE || errno == ECONNRESET) return IOError("connection closed by peer");
      return IOError(fmt::format("send(): {}", Errno(errno)));
    }
    done += static_cast<size_t>(n);
  }
  return {};
}

Result<size_t> Socket::ReadSome(std::span<uint8_t> buffer, std::chrono::milliseconds timeout) {
  const int prc = PollOne(fd_, POLLIN, timeout);
  if (prc == 0) return Unavailable(fmt::format("no data within {} ms", timeout.count()));
  if (prc < 0) return IOError(fmt::format("poll(): {}", Errno(errno)));
  while (true) {
    const ssize_t n = ::recv(fd_, buffer.data(), buffer.size(), 0);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == ECONNRESET) return size_t{0};
      return IOError(fmt::format("recv(): {}", Errno(errno)));
    }
    return static_cast<size_t>(n);
  }
}

uint16_t Socket::bound_port() const {
  sockaddr_in addr{};
  socklen_t len = sizeof(addr);
  if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len) < 0) return 0;
  return ntohs(addr.sin_port);
}

}  // namespace forceverify::rtde::internal
