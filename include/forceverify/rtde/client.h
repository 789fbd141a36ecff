// RtdeClient: a UR RTDE (protocol version 2) client over a POSIX TCP socket: version
// negotiation, controller version and its frequency limit, output recipe, start/pause, and a
// stream of data packages. Text messages may arrive at any time and are collected (and passed
// to an optional callback). Not thread-safe: use one client from one thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "forceverify/rtde/protocol.h"
#include "forceverify/status.h"

namespace forceverify::rtde {

struct Endpoint {
  std::string host;
  uint16_t port = kDefaultPort;
  std::string ToString() const;  // "host:port"
};

// "HOST" or "HOST:PORT" (port 1..65535); InvalidArgument naming the text otherwise.
Result<Endpoint> ParseEndpoint(std::string_view text);

struct ClientOptions {
  std::chrono::milliseconds connect_timeout{2000};  // TCP connect, > 0
  std::chrono::milliseconds reply_timeout{2000};    // wait for each handshake reply, > 0
  std::chrono::milliseconds data_timeout{1000};     // max silence between data packages, > 0
  // Called (on the calling thread, inside the client's calls) for each text message.
  std::function<void(const TextMessage&)> on_text;
};

class RtdeClient {
 public:
  // Connects, negotiates protocol version 2 and reads the controller version. Unavailable when
  // the robot cannot be reached or does not answer in time; InvalidArgument when the controller
  // refuses protocol version 2.
  static Result<RtdeClient> Connect(const Endpoint& endpoint, ClientOptions options = {});

  RtdeClient(RtdeClient&&) noexcept;
  RtdeClient& operator=(RtdeClient&&) noexcept;
  ~RtdeClient();

  const ControllerVersion& controller_version() const;
  const Endpoint& endpoint() const;

  // Sets up the output recipe. InvalidArgument when frequency_hz exceeds the controller's limit
  // (125 Hz CB3, 500 Hz e-series) or is <= 0, or when the controller answers NOT_FOUND for a
  // variable (the message names every unknown variable).
  Status SetupOutputs(double frequency_hz, std::vector<std::string> names);
  const std::vector<std::string>& output_names() const;
  const std::vector<DataType>& output_types() const;
  uint8_t recipe_id() const;
  double frequency_hz() const;

  // Starts / pauses the data stream. Start requires SetupOutputs. Pause discards data packages
  // still in flight before the reply.
  Status Start();
  Status Pause();

  // The next data package of this client's recipe, values in output_names() order. Unavailable
  // after data_timeout of silence, IOError when the connection closes, Corruption on a malformed
  // package. Text messages met on the way are handled, not returned.
  Result<DataPackage> Receive();
  Result<DataPackage> Receive(std::chrono::milliseconds timeout);

  const std::vector<TextMessage>& text_messages() const;
  uint64_t packages_received() const;
  void Close();

 private:
  struct Impl;
  explicit RtdeClient(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace forceverify::rtde
