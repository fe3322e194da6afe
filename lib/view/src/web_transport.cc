// websocketpp with standalone asio: one io thread serves HTTP (the page) and the WebSocket
// clients on the same port. Every call into websocketpp happens on that thread.
#define ASIO_STANDALONE
#include "web_transport.h"

#include <chrono>
#include <map>
#include <memory>
#include <thread>
#include <utility>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include "sextant/core/error.h"

namespace sextant::view {
namespace {

using Server = websocketpp::server<websocketpp::config::asio>;
using Handle = websocketpp::connection_hdl;

class WebsocketppTransport final : public WebTransport {
 public:
  WebsocketppTransport(std::string subprotocol, TransportHandlers handlers)
      : subprotocol_(std::move(subprotocol)), handlers_(std::move(handlers)) {}

  ~WebsocketppTransport() override { Stop(); }

  void Stop() override {
    if (!thread_.joinable()) return;  // stopped, or Listen() failed: nothing runs
    // Clients get a close frame (going away): the io runs until they answered, 1 s at most.
    asio::post(server_.get_io_service(), [this] {
      stopping_ = true;
      websocketpp::lib::error_code ignored;
      server_.stop_listening(ignored);
      if (connections_.empty()) return server_.stop();
      for (auto& [id, handle] : connections_) {
        server_.close(handle, websocketpp::close::status::going_away, "server stopping", ignored);
      }
      stop_timer_ =
          std::make_unique<asio::steady_timer>(server_.get_io_service(), std::chrono::seconds(1));
      stop_timer_->async_wait([this](const asio::error_code&) { server_.stop(); });
    });
    thread_.join();
  }

  void Listen(const std::string& bind, int port) {
    asio::error_code error;
    const asio::ip::address address = asio::ip::make_address(bind, error);
    if (error) throw InputError("--bind: '" + bind + "' is not an IP address");
    const asio::ip::tcp::endpoint endpoint(address, static_cast<unsigned short>(port));
    const std::string where = bind + ":" + std::to_string(port);
    // websocketpp reports a failed bind only as "underlying transport error": a plain acceptor
    // says why (in use, not an address of this machine, a privileged port).
    {
      asio::io_context probe_context;
      asio::ip::tcp::acceptor probe(probe_context);
      probe.open(endpoint.protocol(), error);
      if (!error) probe.set_option(asio::socket_base::reuse_address(true), error);
      if (!error) probe.bind(endpoint, error);
      if (error == asio::error::address_in_use) {
        throw IoError("cannot listen on " + where + ": the port is in use (another sextant view?)");
      }
      if (error) throw IoError("cannot listen on " + where + ": " + error.message());
    }

    server_.clear_access_channels(websocketpp::log::alevel::all);
    server_.clear_error_channels(websocketpp::log::elevel::all);
    server_.init_asio();
    server_.set_reuse_addr(true);
    server_.set_validate_handler([this](Handle handle) { return Validate(handle); });
    server_.set_open_handler([this](Handle handle) {
      const ConnectionId id = next_id_++;
      connections_[id] = handle;
      ids_[handle] = id;
      if (handlers_.on_open) handlers_.on_open(id);
    });
    server_.set_close_handler([this](Handle handle) { Forget(handle); });
    server_.set_fail_handler([this](Handle handle) { Forget(handle); });
    server_.set_message_handler([this](Handle handle, Server::message_ptr message) {
      const auto it = ids_.find(handle);
      if (it == ids_.end()) return;
      if (message->get_opcode() == websocketpp::frame::opcode::text) {
        if (handlers_.on_text) handlers_.on_text(it->second, message->get_payload());
      } else if (handlers_.on_binary) {
        handlers_.on_binary(it->second, message->get_payload());
      }
    });
    server_.set_http_handler([this](Handle handle) { ServeHttp(handle); });

    websocketpp::lib::error_code listen_error;
    server_.listen(endpoint, listen_error);
    if (!listen_error) server_.start_accept(listen_error);
    if (listen_error) throw IoError("cannot listen on " + where + ": " + listen_error.message());
    port_ = port;
    thread_ = std::thread([this] {
      // A handler's exception must not end the server; run() can be resumed after one.
      for (;;) {
        try {
          server_.run();
          return;
        } catch (...) {
        }
      }
    });
  }

  void SendText(ConnectionId connection, std::string text) override {
    Post(connection, std::move(text), websocketpp::frame::opcode::text, false);
  }
  void SendBinary(ConnectionId connection, std::string bytes, bool droppable) override {
    Post(connection, std::move(bytes), websocketpp::frame::opcode::binary, droppable);
  }
  int port() const override { return port_; }

 private:
  bool Validate(Handle handle) {
    Server::connection_ptr connection = server_.get_con_from_hdl(handle);
    for (const std::string& offered : connection->get_requested_subprotocols()) {
      if (offered == subprotocol_) {
        connection->select_subprotocol(subprotocol_);
        return true;
      }
    }
    connection->set_status(websocketpp::http::status_code::bad_request);
    connection->set_body("this server speaks the WebSocket subprotocol " + subprotocol_ + "\n");
    return false;
  }

  void Forget(Handle handle) {
    const auto it = ids_.find(handle);
    if (it == ids_.end()) return;
    const ConnectionId id = it->second;
    connections_.erase(id);
    ids_.erase(it);
    if (handlers_.on_close) handlers_.on_close(id);
    if (stopping_ && connections_.empty()) server_.stop();
  }

  void ServeHttp(Handle handle) {
    Server::connection_ptr connection = server_.get_con_from_hdl(handle);
    std::string path = connection->get_resource();
    if (const std::size_t query = path.find('?'); query != std::string::npos) path.resize(query);
    HttpResponse response;
    if (connection->get_request().get_method() == "GET" && handlers_.on_http) {
      response = handlers_.on_http(path);
    } else if (connection->get_request().get_method() != "GET") {
      response = {405, "text/plain; charset=utf-8", "only GET\n"};
    }
    connection->set_status(static_cast<websocketpp::http::status_code::value>(response.status));
    connection->append_header("Content-Type", response.content_type);
    // The page is read from the install each time: no stale copy after an upgrade.
    connection->append_header("Cache-Control", "no-cache");
    connection->set_body(std::move(response.body));
  }

  void Post(ConnectionId id, std::string data, websocketpp::frame::opcode::value opcode,
            bool droppable) {
    asio::post(server_.get_io_service(),
               [this, id, data = std::move(data), opcode, droppable]() mutable {
                 const auto it = connections_.find(id);
                 if (it == connections_.end()) return;
                 websocketpp::lib::error_code error;
                 Server::connection_ptr connection = server_.get_con_from_hdl(it->second, error);
                 if (error || !connection) return;
                 if (droppable && connection->get_buffered_amount() > kMaxBufferedBytes) return;
                 connection->send(data, opcode);
               });
  }

  const std::string subprotocol_;
  const TransportHandlers handlers_;
  Server server_;
  std::thread thread_;
  int port_ = 0;
  // Only the io thread touches these.
  bool stopping_ = false;
  std::unique_ptr<asio::steady_timer> stop_timer_;
  ConnectionId next_id_ = 1;
  std::map<ConnectionId, Handle> connections_;
  std::map<Handle, ConnectionId, std::owner_less<Handle>> ids_;
};

}  // namespace

std::unique_ptr<WebTransport> WebTransport::Start(const std::string& bind, int port,
                                                  const std::string& subprotocol,
                                                  TransportHandlers handlers) {
  auto transport = std::make_unique<WebsocketppTransport>(subprotocol, std::move(handlers));
  transport->Listen(bind, port);
  return transport;
}

}  // namespace sextant::view
