// The view server's options, its port, and the files it serves over plain HTTP (a raw socket
// client: what any browser sends).
#include <gtest/gtest.h>
#include <sys/socket.h>

#include <string>

#include "sextant/core/error.h"
#include "sextant/testing/errors.h"
#include "sextant/testing/loopback.h"
#include "sextant/view/view_server.h"

namespace sextant::view {
namespace {

// The response to one request: whole (websocketpp closes after every HTTP response), or only
// its head (an accepted WebSocket stays open).
std::string Request(int port, const std::string& request, bool head_only = false) {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(s, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
    close(s);
    return "connect failed";
  }
  send(s, request.data(), request.size(), 0);
  std::string response;
  char buffer[65536];
  for (ssize_t n; (n = recv(s, buffer, sizeof(buffer), 0)) > 0;) {
    response.append(buffer, static_cast<std::size_t>(n));
    if (head_only && response.find("\r\n\r\n") != std::string::npos) break;
  }
  close(s);
  return response;
}

std::string Get(int port, const std::string& path) {
  return Request(port, "GET " + path + " HTTP/1.0\r\nHost: localhost\r\n\r\n");
}

std::string StatusLine(const std::string& response) {
  return response.substr(0, response.find("\r\n"));
}

std::string ErrorOf(const ViewServerOptions& options) {
  return testing::InputErrorOf([&] { options.Check(); });
}

TEST(ViewServerOptions, RefusesPortsOutsideTcpsRange) {
  ViewServerOptions options;
  EXPECT_EQ(ErrorOf(options), "");
  for (const int port : {0, -1, 65536, 70000}) {
    options.port = port;
    EXPECT_NE(ErrorOf(options).find("port: " + std::to_string(port)), std::string::npos) << port;
  }
  options.port = 65535;
  EXPECT_EQ(ErrorOf(options), "");
}

TEST(ViewServerOptions, RefusesABindThatIsNoAddress) {
  ViewServerOptions options;
  for (const char* bind : {"", "localhost", "256.1.1.1", "127.0.0.1:80"}) {
    options.bind = bind;
    EXPECT_EQ(ErrorOf(options).rfind("bind:", 0), 0u) << bind;
  }
  for (const char* bind : {"0.0.0.0", "::1", "127.0.0.1"}) {
    options.bind = bind;
    EXPECT_EQ(ErrorOf(options), "") << bind;
  }
}

TEST(ViewServer, APortInUseIsAClearError) {
  ViewServerOptions options;
  options.port = sextant::testing::FreeLoopbackPort(SOCK_STREAM);
  auto first = ViewServer::Start(options);
  EXPECT_EQ(first->port(), options.port);
  try {
    ViewServer::Start(options);
    FAIL() << "a second server started on port " << options.port;
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("port is in use"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(std::to_string(options.port)), std::string::npos);
  }
  // The first one still serves.
  EXPECT_EQ(StatusLine(Get(options.port, "/")), "HTTP/1.1 200 OK");
}

TEST(ViewServer, ServesThePageAndThreeJs) {
  ViewServerOptions options;
  options.port = sextant::testing::FreeLoopbackPort(SOCK_STREAM);
  auto server = ViewServer::Start(options);
  const std::string page = Get(options.port, "/");
  EXPECT_EQ(StatusLine(page), "HTTP/1.1 200 OK");
  EXPECT_NE(page.find("Content-Type: text/html"), std::string::npos);
  EXPECT_NE(page.find("<title>sextant view</title>"), std::string::npos);
  for (const char* path : {"/view.js", "/charts.js", "/view.css", "/index.html?x=1"}) {
    EXPECT_EQ(StatusLine(Get(options.port, path)), "HTTP/1.1 200 OK") << path;
  }
  const std::string three = Get(options.port, "/three/three.min.js");
  EXPECT_EQ(StatusLine(three), "HTTP/1.1 200 OK");
  EXPECT_NE(three.find("REVISION"), std::string::npos);
  EXPECT_EQ(StatusLine(Get(options.port, "/three/OrbitControls.js")), "HTTP/1.1 200 OK");
}

TEST(ViewServer, UnknownPathsAndTraversalAre404) {
  ViewServerOptions options;
  options.port = sextant::testing::FreeLoopbackPort(SOCK_STREAM);
  auto server = ViewServer::Start(options);
  for (const char* path :
       {"/nope", "/../../../../etc/passwd", "/three/../../../../etc/passwd", "/%2e%2e/etc/passwd",
        "/three/build/three.js", "/view.js/", "//view.js", "/CMakeLists.txt"}) {
    const std::string response = Get(options.port, path);
    EXPECT_EQ(StatusLine(response), "HTTP/1.1 404 Not Found") << path;
    EXPECT_EQ(response.find("root:"), std::string::npos) << path;
  }
  // Only GET: websocketpp itself refuses a POST (400), or the server does (405).
  const std::string post = StatusLine(Request(options.port, "POST / HTTP/1.1\r\nHost: x\r\n\r\n"));
  EXPECT_TRUE(post.starts_with("HTTP/1.1 4")) << post;
}

TEST(ViewServer, AWebSocketWithoutTheFoxgloveSubprotocolIsRefused) {
  ViewServerOptions options;
  options.port = sextant::testing::FreeLoopbackPort(SOCK_STREAM);
  auto server = ViewServer::Start(options);
  const std::string upgrade =
      "GET / HTTP/1.1\r\nHost: localhost\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n";
  EXPECT_EQ(StatusLine(Request(options.port, upgrade + "\r\n")), "HTTP/1.1 400 Bad Request");
  const std::string accepted = Request(
      options.port, upgrade + "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n", true);
  EXPECT_EQ(StatusLine(accepted), "HTTP/1.1 101 Switching Protocols");
  EXPECT_NE(accepted.find("Sec-WebSocket-Protocol: foxglove.websocket.v1"), std::string::npos);
}

}  // namespace
}  // namespace sextant::view
