// Soak: sextantd replays the built-in scene's video in a loop, paced at 30 fps, for a set time
// with a subscriber attached. Reports the daemon's resident memory at start and end, poses
// received, drops, and latency percentiles per minute; memory and latency must stay flat.
//
//   bench_soak --scene DIR [--minutes 10] [--fps 30] [--domain 198] [--json OUT] [--plot DIR]
//              [--keep-late] [--reload-every S] [--camera --unplug-every S --unplug-ms MS]
//
// --reload-every sends SIGHUP (a map reload) every S seconds. --camera replaces the replay by
// the fake V4L2 camera cycling the same video, unplugged every --unplug-every seconds for
// --unplug-ms (then replugged).
// --plot writes soak_latency and soak_memory (PNG, SVG and JSON) per minute into DIR.
// --keep-late sets replay.drop_late: false (every frame delivered however late; the default
// drops the frames the daemon is late for, as a camera would).
//
// DIR is a folder made by tests/daemon/make_scene.sh (build/release/test-scenes/daemon after
// ctest). The daemon is this build's daemon/sextantd.
#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "sextant/core/child_process.h"
#include "sextant/core/statistics.h"
#include "sextant/dds/subscriber.h"
#include "sextant/plot/chart.h"

namespace {

using Clock = std::chrono::steady_clock;
using sextant::ExitCodeOf;
using sextant::Percentile;
using sextant::SpawnChild;

long ResidentKiB(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  long value = 0;
  while (in >> key) {
    if (key == "VmRSS:") {
      in >> value;
      return value;
    }
    in.ignore(1 << 12, '\n');
  }
  return -1;
}

struct Minute {
  std::vector<double> latency_ms;  // capture to publish, from the rich sample
  std::size_t poses = 0, tracked = 0;
  long rss_kib = 0;
  int reloads = 0;          // SIGHUPs sent
  int camera_lost = 0;      // status changes to camera_lost
  std::uint64_t drops = 0;  // all stages, during the minute
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_soak: sextantd under a long paced replay with a subscriber"};
  std::filesystem::path scene, json_path, plot_dir;
  double minutes = 10, fps = 30;
  int domain = 198;
  app.add_option("--scene", scene, "folder from tests/daemon/make_scene.sh")->required();
  app.add_option("--minutes", minutes, "how long (default 10)");
  app.add_option("--fps", fps, "replay rate (default 30)");
  app.add_option("--domain", domain, "DDS domain (loopback only)");
  app.add_option("--json", json_path, "write the results as JSON");
  app.add_option("--plot", plot_dir, "write latency and memory charts (PNG, SVG, JSON) here");
  bool keep_late = false;
  app.add_flag("--keep-late", keep_late, "replay.drop_late: false");
  double reload_every_s = 0, unplug_every_s = 30;
  int unplug_ms = 1000;
  bool camera = false;
  app.add_option("--reload-every", reload_every_s, "send SIGHUP every S seconds (0: never)");
  app.add_flag("--camera", camera, "the fake V4L2 camera instead of the replay");
  app.add_option("--unplug-every", unplug_every_s, "--camera: unplug every S seconds (30)");
  app.add_option("--unplug-ms", unplug_ms, "--camera: for this long (1000)");
  CLI11_PARSE(app, argc, argv);
  scene = std::filesystem::absolute(scene);
  const std::filesystem::path binary_dir =
      std::filesystem::canonical("/proc/self/exe").parent_path().parent_path().parent_path();
  const std::filesystem::path sextantd = binary_dir / "daemon/sextantd";
  const std::filesystem::path source_dir = SEXTANT_SOURCE_DIR;
  const std::filesystem::path config = std::filesystem::temp_directory_path() / "sextant-soak.yaml";
  std::string source;
  if (camera) {
    const auto frames = static_cast<long>(unplug_every_s * fps);
    source = fmt::format(
        "source:\n  type: v4l2\n  v4l2:\n    device: \"fake:{}?formats=YUYV&unplug_at={}&"
        "unplug_ms={}&unplug_every={}\"\n    fps: {}\n    reopen_min_ms: 50\n"
        "    reopen_max_ms: 400\n",
        (scene / "desk/video/rgb.txt").string(), frames, unplug_ms, frames, fps);
  } else {
    source = fmt::format(
        "source:\n  type: replay\n  replay:\n    path: {}\n    pacing: fixed\n    fps: {}\n"
        "    loop: true\n    drop_late: {}\n",
        (scene / "desk/video/rgb.txt").string(), fps, keep_late ? "false" : "true");
  }
  std::ofstream(config) << "camera_name: soak\nmap: " << (scene / "desk.smap") << "\n"
                        << source << "dds:\n  domain: " << domain
                        << "\n  profiles: " << (source_dir / "config/dds/sextant-loopback.xml")
                        << "\n  wait_for_readers: 1\nstatus:\n  period_ms: 1000\n";

  std::mutex mutex;
  std::vector<Minute> per_minute(static_cast<std::size_t>(std::ceil(minutes)) + 1);
  sextant::dds::StatusSample last_status;
  Clock::time_point start;
  std::atomic<bool> started{false};
  sextant::dds::SubscriberOptions options;
  options.domain = domain;
  options.camera = "soak";
  options.reliable = true;
  options.profiles = source_dir / "config/dds/sextant-loopback.xml";
  auto subscriber = sextant::dds::Subscriber::Create(
      options,
      [&](const sextant::dds::ReceivedPose& p) {
        if (!started.load()) return;
        std::lock_guard lock(mutex);
        const double elapsed_s = std::chrono::duration<double>(Clock::now() - start).count();
        if (elapsed_s >= minutes * 60) return;  // in flight at the end: no full minute
        Minute& minute = per_minute[static_cast<std::size_t>(elapsed_s / 60)];
        ++minute.poses;
        minute.tracked += p.pose.state != sextant::dds::TrackingState::kLost;
        minute.latency_ms.push_back(p.pose.latency.total_ms);
      },
      [&](const std::string&, const sextant::dds::StatusSample& s) {
        std::lock_guard lock(mutex);
        if (started.load() && s.state == "camera_lost" && last_status.state != "camera_lost") {
          const double elapsed_s = std::chrono::duration<double>(Clock::now() - start).count();
          if (elapsed_s < minutes * 60)
            ++per_minute[static_cast<std::size_t>(elapsed_s / 60)].camera_lost;
        }
        last_status = s;
      });

  int error = 0;
  const std::optional<pid_t> child = SpawnChild(
      {sextantd.string(), "--config", config.string(), "--log-level", "warn"}, {}, &error);
  if (!child) {
    fmt::print(stderr, "cannot start {}: {}\n", sextantd.string(), std::strerror(error));
    return 1;
  }
  const pid_t pid = *child;
  std::this_thread::sleep_for(std::chrono::seconds(3));  // map load, index, first frames
  int early = 0;
  if (waitpid(pid, &early, WNOHANG) == pid) {
    fmt::print(stderr, "sextantd exited at start (code {}); see its log above\n",
               ExitCodeOf(early));
    return 1;
  }
  start = Clock::now();
  started = true;
  const long rss_start = ResidentKiB(pid);
  fmt::print("bench_soak: {} for {} min at {} fps, resident {} KiB at start\n", sextantd.string(),
             minutes, fps, rss_start);
  const auto end = start + std::chrono::duration<double>(minutes * 60);
  std::size_t shown = 0;
  auto next_reload = start + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(reload_every_s));
  auto total_drops = [&] {
    std::uint64_t n = 0;
    for (std::uint64_t d : last_status.drops) n += d;
    return n;
  };
  std::uint64_t drops_before = 0;
  while (Clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    const auto now = Clock::now();
    const auto m =
        std::min(static_cast<std::size_t>(std::chrono::duration<double>(now - start).count() / 60),
                 per_minute.size() - 1);
    std::lock_guard lock(mutex);
    if (reload_every_s > 0 && now >= next_reload) {
      kill(pid, SIGHUP);
      ++per_minute[m].reloads;
      next_reload += std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double>(reload_every_s));
    }
    per_minute[m].rss_kib = ResidentKiB(pid);
    if (m > shown) {
      Minute& done = per_minute[shown];
      done.drops = total_drops() - drops_before;
      drops_before = total_drops();
      fmt::print(
          "minute {}: {} poses, p50 {:.1f} p99 {:.1f} ms, {} drops, {} reloads, {} camera "
          "losses, resident {} KiB\n",
          shown + 1, done.poses, Percentile(done.latency_ms, 50), Percentile(done.latency_ms, 99),
          done.drops, done.reloads, done.camera_lost, done.rss_kib);
      std::fflush(stdout);
      shown = m;
    }
  }
  {
    std::lock_guard lock(mutex);
    per_minute[shown].drops = total_drops() - drops_before;
  }
  const long rss_end = ResidentKiB(pid);
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  subscriber.reset();

  nlohmann::json out = {{"minutes", minutes},
                        {"fps", fps},
                        {"rss_start_kib", rss_start},
                        {"rss_end_kib", rss_end},
                        {"exit_code", ExitCodeOf(status)},
                        {"frames_captured", last_status.frames_captured},
                        {"poses_published", last_status.poses_published},
                        {"drops", last_status.drops},
                        {"per_minute", nlohmann::json::array()}};
  fmt::print(
      "\n| minute | poses | tracked | latency p50 / p90 / p99 / max ms | drops | reloads | "
      "camera losses | resident KiB |\n|---|---|---|---|---|---|---|---|\n");
  for (std::size_t i = 0; i < per_minute.size(); ++i) {
    const Minute& m = per_minute[i];
    if (m.poses == 0) continue;
    fmt::print("| {} | {} | {} | {:.1f} / {:.1f} / {:.1f} / {:.1f} | {} | {} | {} | {} |\n", i + 1,
               m.poses, m.tracked, Percentile(m.latency_ms, 50), Percentile(m.latency_ms, 90),
               Percentile(m.latency_ms, 99), Percentile(m.latency_ms, 100), m.drops, m.reloads,
               m.camera_lost, m.rss_kib);
    out["per_minute"].push_back({{"minute", i + 1},
                                 {"poses", m.poses},
                                 {"tracked", m.tracked},
                                 {"p50_ms", Percentile(m.latency_ms, 50)},
                                 {"p90_ms", Percentile(m.latency_ms, 90)},
                                 {"p99_ms", Percentile(m.latency_ms, 99)},
                                 {"max_ms", Percentile(m.latency_ms, 100)},
                                 {"drops", m.drops},
                                 {"reloads", m.reloads},
                                 {"camera_losses", m.camera_lost},
                                 {"rss_kib", m.rss_kib}});
  }
  fmt::print(
      "\nresident memory {} KiB at start, {} KiB at end; {} frames captured, {} poses "
      "published, drops capture/extract/locate/publish {}/{}/{}/{}; exit code {}; last status "
      "message: {}\n",
      rss_start, rss_end, last_status.frames_captured, last_status.poses_published,
      last_status.drops[0], last_status.drops[1], last_status.drops[2], last_status.drops[3],
      ExitCodeOf(status), last_status.message);
  if (!json_path.empty()) std::ofstream(json_path) << out.dump(2) << "\n";
  if (!plot_dir.empty()) {
    sextant::plot::Chart latency, memory;
    std::vector<double> p50, p90, p99, rss;
    for (const auto& m : out["per_minute"]) {
      latency.x.push_back(m["minute"].get<double>());
      p50.push_back(m["p50_ms"].get<double>());
      p90.push_back(m["p90_ms"].get<double>());
      p99.push_back(m["p99_ms"].get<double>());
      rss.push_back(m["rss_kib"].get<double>() / 1024);
    }
    if (!latency.x.empty()) {
      memory.x = latency.x;
      latency.title = fmt::format("sextantd soak at {} fps: capture-to-publish latency", fps);
      latency.x_label = "minute";
      latency.y_label = "ms";
      latency.series = {sextant::plot::LineSeries("p50", p50),
                        sextant::plot::LineSeries("p90", p90),
                        sextant::plot::LineSeries("p99", p99)};
      memory.title = "sextantd soak: resident memory";
      memory.x_label = "minute";
      memory.y_label = "MiB";
      memory.series = {sextant::plot::LineSeries("resident", rss)};
      std::filesystem::create_directories(plot_dir);
      sextant::plot::WriteChart(latency, plot_dir / "soak_latency",
                                sextant::plot::ChartFormats::kPngAndSvg);
      sextant::plot::WriteChart(memory, plot_dir / "soak_memory",
                                sextant::plot::ChartFormats::kPngAndSvg);
      fmt::print("charts: {}/soak_latency.png, soak_memory.png\n", plot_dir.string());
    }
  }
  return 0;
}
