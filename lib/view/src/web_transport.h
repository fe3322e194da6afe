// The WebSocket and HTTP server under `sextant view`: websocketpp behind a small interface, so
// that nothing else includes it (websocketpp 0.8.2 compiles only as C++17, so its translation
// unit is in a C++17 target and this header must stay valid C++17).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace sextant::view {

using ConnectionId = std::uint64_t;

struct HttpResponse {
  int status = 404;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body = "not found\n";
};

// Called on the transport's one thread, one at a time.
struct TransportHandlers {
  std::function<void(ConnectionId)> on_open;
  std::function<void(ConnectionId)> on_close;
  std::function<void(ConnectionId, const std::string&)> on_text;
  std::function<void(ConnectionId, const std::string&)> on_binary;
  std::function<HttpResponse(const std::string& path)> on_http;  // path without the query
};

class WebTransport {
 public:
  // Listens on bind:port and serves on its own thread. WebSocket clients must offer
  // `subprotocol`. Throws InputError (a bad address) or IoError (the port is in use).
  static std::unique_ptr<WebTransport> Start(const std::string& bind, int port,
                                             const std::string& subprotocol,
                                             TransportHandlers handlers);
  virtual ~WebTransport() = default;  // Stop()s
  // Closes every connection and stops the thread: no handler runs after it returns.
  virtual void Stop() = 0;

  // Thread-safe: queued for the transport's thread. A client more than `kMaxBufferedBytes`
  // behind loses the message instead of growing the server's memory; `droppable` false (a
  // map, a reply) is always queued.
  virtual void SendText(ConnectionId connection, std::string text) = 0;
  virtual void SendBinary(ConnectionId connection, std::string bytes, bool droppable) = 0;
  virtual int port() const = 0;

  static constexpr std::size_t kMaxBufferedBytes = 16u << 20;
};

}  // namespace sextant::view
