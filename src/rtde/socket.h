// Private: a thin RAII wrapper over a POSIX TCP socket with deadlines. Not thread-safe.
#pragma once

#include <chrono>
#include <cstdint>
#include <span>
#include <string>

#include "forceverify/status.h"

namespace forceverify::rtde::internal {

class Socket {
 public:
  Socket() = default;
  explicit Socket(int fd) : fd_(fd) {}
  Socket(Socket&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  Socket& operator=(Socket&& other) noexcept;
  Socket(const Socket&) = delete;
  Socket& operator=(const Socket&) = delete;
  ~Socket() { Close(); }

  // Resolves host (name or dotted address) and connects within timeout; Unavailable names
  // host:port and the OS reason.
  static Result<Socket> Connect(const std::string& host, uint16_t port,
                                std::chrono::milliseconds timeout);
  // Listens on host:port (port 0 = ephemeral); bound_port() tells which.
  static Result<Socket> Listen(const std::string& host, uint16_t port);
  // Waits up to timeout for a connection; Unavailable on timeout.
  Result<Socket> Accept(std::chrono::milliseconds timeout);

  // Writes every byte; IOError on failure (peer closed: "connection closed by peer").
  Status WriteAll(std::span<const uint8_t> bytes);
  // Reads what is available (at most buffer.size()), waiting up to timeout. Returns 0 bytes
  // when the peer closed the connection, Unavailable on timeout.
  Result<size_t> ReadSome(std::span<uint8_t> buffer, std::chrono::milliseconds timeout);

  uint16_t bound_port() const;
  bool is_open() const { return fd_ >= 0; }
  void ShutdownBoth();
  void Close();
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

}  // namespace forceverify::rtde::internal
