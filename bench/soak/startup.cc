// Startup: how long sextantd takes from its start to the first pose a subscriber receives (a
// restart after a watchdog kill costs this much tracking), and where the time goes, as the
// daemon reports it when ready: DDS participant, source, map read, index, the wait for readers
// and the first frame. Baseline in the same run: OpenCV's FlannBasedMatcher trained on the same
// map's descriptors, what indexing the map would cost with OpenCV.
//
//   bench_startup --scene DIR [--map FILE] [--runs 5] [--domain 197] [--json OUT]
//
// DIR is a folder made by tests/daemon/make_scene.sh (build/release/test-scenes/daemon); the
// video is its desk replay, the map its desk.smap unless --map names another (a larger map
// shows the index's share; its poses may be lost, the first one still counts).
#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/features2d.hpp>
#include <regex>
#include <thread>

#include "sextant/core/atomic_file.h"
#include "sextant/core/child_process.h"
#include "sextant/dds/subscriber.h"
#include "sextant/map/map_file.h"

namespace {

using Clock = std::chrono::steady_clock;
using sextant::ChildOptions;
using sextant::ExitCodeOf;
using sextant::SpawnChild;

struct Run {
  double first_pose_s = -1;  // spawn to the first pose received
  // From the daemon's "ready" line: seconds.
  double ready = -1, dds = -1, source = -1, read = -1, index = -1, readers = -1, first = -1;
};

// Parses the daemon's log line "first frame published: ready T s after start (DDS participant
// A s, source B s, map read C s and indexed D s ..., waiting for readers E s, first pose F s
// ...)".
bool ParseReady(const std::filesystem::path& log, Run* run) {
  std::ifstream in(log);
  std::string line;
  static const std::regex ready(
      R"(ready ([0-9.]+) s after start \(DDS participant ([0-9.]+) s, source ([0-9.]+) s, map )"
      R"(read ([0-9.]+) s and indexed ([0-9.]+) s.*waiting for readers ([0-9.]+) s, first pose )"
      R"(([0-9.]+) s)");
  while (std::getline(in, line)) {
    std::smatch m;
    if (!std::regex_search(line, m, ready)) continue;
    double* out[] = {&run->ready, &run->dds,     &run->source, &run->read,
                     &run->index, &run->readers, &run->first};
    for (int i = 0; i < 7; ++i) *out[i] = std::stod(m[i + 1].str());
    return true;
  }
  return false;
}

double OpenCvIndexMs(const std::filesystem::path& map_path) {
  const sextant::KeypointMap map = sextant::ReadMap(map_path);
  cv::Mat train(static_cast<int>(map.num_descriptors()), sextant::kDescriptorSize, CV_32F);
  for (int i = 0; i < train.rows; ++i) {
    for (int j = 0; j < train.cols; ++j) {
      train.at<float>(i, j) =
          map.descriptors[static_cast<std::size_t>(i) * sextant::kDescriptorSize +
                          static_cast<std::size_t>(j)];
    }
  }
  cv::FlannBasedMatcher flann;
  const auto start = Clock::now();
  flann.add(train);
  flann.train();
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_startup: sextantd's start to its first pose, and where the time goes"};
  std::filesystem::path scene, map_path, json_path;
  int runs = 5, domain = 197;
  app.add_option("--scene", scene, "folder from tests/daemon/make_scene.sh")->required();
  app.add_option("--map", map_path, "another map (default: the scene's desk.smap)");
  app.add_option("--runs", runs, "starts to measure (default 5)")->check(CLI::Range(1, 100));
  app.add_option("--domain", domain, "DDS domain (loopback only)");
  app.add_option("--json", json_path, "write the results as JSON");
  CLI11_PARSE(app, argc, argv);
  scene = std::filesystem::absolute(scene);
  if (map_path.empty()) map_path = scene / "desk.smap";
  map_path = std::filesystem::absolute(map_path);
  const std::filesystem::path binary_dir =
      std::filesystem::canonical("/proc/self/exe").parent_path().parent_path().parent_path();
  const std::filesystem::path sextantd = binary_dir / "daemon/sextantd";
  const std::filesystem::path source_dir = SEXTANT_SOURCE_DIR;
  const std::filesystem::path scratch = std::filesystem::temp_directory_path();
  const std::filesystem::path config = scratch / "sextant-startup.yaml";
  const std::filesystem::path log = scratch / "sextant-startup.log";
  std::ofstream(config) << "camera_name: startup\nmap: " << map_path << "\n"
                        << "source:\n  type: replay\n  replay:\n    path: "
                        << (scene / "desk/video/rgb.txt").string()
                        << "\n    pacing: fixed\n    fps: 30\n    loop: true\n"
                        << "dds:\n  domain: " << domain
                        << "\n  profiles: " << (source_dir / "config/dds/sextant-loopback.xml")
                        << "\n  wait_for_readers: 1\n";

  std::atomic<bool> received{false};
  Clock::time_point first_pose;
  sextant::dds::SubscriberOptions options;
  options.domain = domain;
  options.camera = "startup";
  options.reliable = true;
  options.profiles = source_dir / "config/dds/sextant-loopback.xml";
  auto subscriber =
      sextant::dds::Subscriber::Create(options, [&](const sextant::dds::ReceivedPose&) {
        if (!received.load()) {
          first_pose = Clock::now();
          received.store(true);
        }
      });

  std::vector<Run> results;
  for (int r = 0; r < runs; ++r) {
    received = false;
    // The log takes stderr, where sextantd logs; its stdout stays this terminal's.
    const int log_fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    ChildOptions child_options;
    child_options.errors_fd = log_fd;
    int error = 0;
    const auto spawned = Clock::now();
    const std::optional<pid_t> child =
        SpawnChild({sextantd.string(), "--config", config.string()}, child_options, &error);
    if (log_fd >= 0) ::close(log_fd);
    if (!child) {
      fmt::print(stderr, "cannot start {}: {}\n", sextantd.string(), std::strerror(error));
      return 1;
    }
    const pid_t pid = *child;
    const auto deadline = spawned + std::chrono::seconds(120);
    int status = 0;
    bool exited = false;
    while (!received.load() && Clock::now() < deadline) {
      if (waitpid(pid, &status, WNOHANG) == pid) {
        exited = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    Run run;
    bool ready = false;
    if (received.load()) {
      run.first_pose_s = std::chrono::duration<double>(first_pose - spawned).count();
      // The daemon notices its first pose on its next pass (every 50 ms) and says where the
      // time went.
      const auto patience = Clock::now() + std::chrono::seconds(5);
      while (!exited && !(ready = ParseReady(log, &run)) && Clock::now() < patience) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
    if (!exited) {
      kill(pid, SIGTERM);
      waitpid(pid, &status, 0);
    }
    if (run.first_pose_s < 0 || !ready) {
      fmt::print(stderr, "run {}: no first pose or no ready line; the daemon's log is {}\n", r + 1,
                 log.string());
      return 1;
    }
    results.push_back(run);
  }
  subscriber.reset();
  const double opencv_ms = OpenCvIndexMs(map_path);

  fmt::print(
      "map {}\n\n| run | start to first pose received ms | ready (daemon) ms | DDS participant "
      "ms | source ms | map read ms | index ms | waiting for readers ms | first pose ms | "
      "OpenCV FLANN index of the map ms |\n|---|---|---|---|---|---|---|---|---|---|\n",
      map_path.string());
  nlohmann::json out = {{"map", map_path.string()},
                        {"opencv_flann_index_ms", opencv_ms},
                        {"runs", nlohmann::json::array()}};
  for (std::size_t r = 0; r < results.size(); ++r) {
    const Run& x = results[r];
    fmt::print(
        "| {} | {:.0f} | {:.0f} | {:.0f} | {:.0f} | {:.0f} | {:.0f} | {:.0f} | {:.0f} | "
        "{:.0f} |\n",
        r + 1, x.first_pose_s * 1e3, x.ready * 1e3, x.dds * 1e3, x.source * 1e3, x.read * 1e3,
        x.index * 1e3, x.readers * 1e3, x.first * 1e3, opencv_ms);
    out["runs"].push_back({{"first_pose_received_ms", x.first_pose_s * 1e3},
                           {"ready_ms", x.ready * 1e3},
                           {"dds_participant_ms", x.dds * 1e3},
                           {"source_ms", x.source * 1e3},
                           {"map_read_ms", x.read * 1e3},
                           {"index_ms", x.index * 1e3},
                           {"waiting_for_readers_ms", x.readers * 1e3},
                           {"first_pose_ms", x.first * 1e3}});
  }
  if (!json_path.empty()) {
    sextant::WriteFileAtomically(json_path, [&](std::ostream& o) { o << out.dump(2) << "\n"; });
  }
  return 0;
}
