// `sextant view`: a web page of the live poses, status and map, fed from DDS and served on
// localhost, in the Foxglove WebSocket protocol (the page and Foxglove are its clients).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <memory>
#include <thread>
#include <vector>

#include "command.h"
#include "dds_options.h"
#include "sextant/core/error.h"
#include "sextant/dds/subscriber.h"
#include "sextant/map/map_file.h"
#include "sextant/view/view_server.h"

namespace sextant::cli {
namespace {

struct ViewArguments {
  DdsReaderArguments dds;
  std::string map;
  std::string map_frame = "map";
  view::ViewServerOptions server;
};

}  // namespace

void RegisterViewCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ViewArguments>();
  CLI::App* command = app.add_subcommand(
      "view",
      "Serve a live web page of the map, the camera's trajectory, its state and latency, fed "
      "from DDS; Foxglove can connect to the same port (Foxglove WebSocket protocol)");
  AddDdsReaderOptions(command, &args->dds);
  command->add_option("--port", args->server.port, "TCP port of the page and the WebSocket")
      ->capture_default_str();
  command
      ->add_option("--bind", args->server.bind,
                   "address to listen on; 0.0.0.0 opens the page to the network")
      ->capture_default_str();
  command->add_option("--map", args->map,
                      "also show this map file's points (until the daemon publishes its own)");
  command->add_option("--map-frame", args->map_frame, "frame_id of --map's points")
      ->capture_default_str();
  OnRun(command, exit_code, [args] {
    args->server.Check();
    const dds::SubscriberOptions options = SubscriberOptionsFrom(args->dds, "/sextant/view");
    options.Check();

    std::vector<float> map_xyz;
    if (!args->map.empty()) {
      const KeypointMap map = ReadMap(args->map);
      map_xyz.reserve(3 * map.size());
      for (const Eigen::Vector3d& p : map.positions) {
        for (int i = 0; i < 3; ++i) map_xyz.push_back(static_cast<float>(p[i]));
      }
    }

    StopOnSignals();

    std::unique_ptr<view::ViewServer> server = view::ViewServer::Start(args->server);
    if (!map_xyz.empty()) {
      server->OnMapPoints(options.camera, args->map_frame, map_xyz);
      spdlog::info("view: {} map points from {}", map_xyz.size() / 3, args->map);
    }
    {
      dds::SubscriberCallbacks callbacks;
      callbacks.pose = [&server](const dds::ReceivedPose& pose) { server->OnPose(pose); };
      callbacks.status = [&server](const std::string& camera, const dds::StatusSample& status) {
        server->OnStatus(camera, status);
      };
      // The daemon's own map (rt/<camera>/map_points, latched), which follows its reloads.
      callbacks.map_points = [&server](const std::string& camera, const std::string& frame_id,
                                       const std::vector<float>& xyz) {
        spdlog::info("view: {} map points of camera {}", xyz.size() / 3, camera);
        server->OnMapPoints(camera, frame_id, xyz);
      };
      auto subscriber = dds::Subscriber::Create(options, std::move(callbacks));
      const std::string host = args->server.bind == "0.0.0.0" ? "localhost" : args->server.bind;
      // Printed on stdout, so that scripts and tests learn when the page is up.
      fmt::print("sextant view: http://{}:{}/ (Foxglove: ws://{}:{}), DDS domain {}, camera {}\n",
                 host, server->port(), host, server->port(), args->dds.domain, args->dds.camera);
      std::fflush(stdout);
      // Signal handlers cannot notify anyone, so poll the flag.
      while (!StopRequested()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }  // no callback runs after the subscriber is gone
    spdlog::info("view: stopping");
  });
}

}  // namespace sextant::cli
