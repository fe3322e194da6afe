// The server behind `sextant view`: the page and three.js over HTTP, and the Foxglove
// WebSocket protocol on the same port. Data comes in through On*(): from DDS, from a map file,
// from tests.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>

#include "sextant/dds/samples.h"
#include "sextant/dds/subscriber.h"

namespace sextant::view {

struct ViewServerOptions {
  std::string bind = "127.0.0.1";   // an IP address; 0.0.0.0 opens it to the network
  int port = 8080;                  // 1..65535
  std::filesystem::path web_dir;    // the page; empty: FindWebDir()
  std::filesystem::path three_dir;  // Debian's libjs-three; empty: its installed folder
  // Tracked poses kept per camera for the trajectory; beyond it every other one is dropped,
  // so that a long session keeps its whole path, coarser.
  std::size_t max_trajectory = 4000;
  void Check() const;  // throws InputError naming the field
};

class ViewServer {
 public:
  // Listens (throws InputError, or IoError when the port is taken) and serves on its own thread.
  static std::unique_ptr<ViewServer> Start(const ViewServerOptions& options);
  ~ViewServer();
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;

  // Thread-safe; each sample goes to the clients subscribed to its channel, and the latest one
  // to those who subscribe later (the trajectory and map points whole).
  void OnPose(const dds::ReceivedPose& pose);
  void OnStatus(const std::string& camera, const dds::StatusSample& status);
  // Map points of `camera`'s map (empty: a map of no camera in particular), x, y, z float32
  // per point in frame_id.
  void OnMapPoints(const std::string& camera, const std::string& frame_id,
                   std::span<const float> xyz);

  int port() const;
  std::size_t clients() const;

 private:
  struct Impl;
  explicit ViewServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace sextant::view
