// sextantd's answer to signals in each of its states. For every state one run gets a SIGHUP,
// then a burst of ten, then SIGTERM; a second run gets SIGINT. In every cell the status keeps
// its period, the watchdog its pings, a stop exits 0 within a second, and a refused map leaves
// the old one serving. Each cell is printed as a row of the table in docs/daemon.md.
#include <cctype>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <random>

#include "daemon_fixture.h"
#include "notify_socket.h"
#include "sextant/map/map_file.h"
#include "sextant/testing/data.h"

namespace sextant {
namespace {

using Clock = std::chrono::steady_clock;

#ifdef SEXTANT_SANITIZED
// Sanitized Debug builds run several times slower; the release suite holds the real bounds.
constexpr double kSlowdown = 4;
#else
constexpr double kSlowdown = 1;
#endif
constexpr int kStatusPeriodMs = 200;
constexpr int kWatchdogUsec = 400'000;  // pings every 200 ms
const auto kCellWindow = std::chrono::milliseconds(1500);

enum class State {
  kStarting,
  kTracking,
  kLost,
  kCameraUnplugged,
  kCameraGone,
  kReplayEnded,
  kMapMissing,
  kMapCorrupt,
  kMapRewritten,
  kBigMapLoading,
};

const char* StateName(State state) {
  switch (state) {
    case State::kStarting:
      return "starting (waiting for readers)";
    case State::kTracking:
      return "tracking";
    case State::kLost:
      return "lost";
    case State::kCameraUnplugged:
      return "camera unplugged";
    case State::kCameraGone:
      return "camera unplugged for good";
    case State::kReplayEnded:
      return "replay ended (no exit_at_end)";
    case State::kMapMissing:
      return "map file missing";
    case State::kMapCorrupt:
      return "map file corrupt";
    case State::kMapRewritten:
      return "map rewritten in place during reads";
    case State::kBigMapLoading:
      return "1M-keypoint map still loading";
  }
  return "?";
}

// The state's name as a test name: its words before any parenthesis, capitalised and joined
// ("camera unplugged for good" -> CameraUnpluggedForGood).
std::string TestNameOf(const std::string& state_name) {
  std::string name;
  bool word_start = true;
  for (const char c : state_name.substr(0, state_name.find(" ("))) {
    if (!std::isalnum(static_cast<unsigned char>(c))) {
      word_start = true;
      continue;
    }
    name += word_start ? static_cast<char>(std::toupper(static_cast<unsigned char>(c))) : c;
    word_start = false;
  }
  return name;
}

bool MapIsRefusedThere(State state) {
  return state == State::kMapMissing || state == State::kMapCorrupt;
}

// The largest gap between consecutive times within [from, to], counting the edges: a process
// that falls silent shows as a gap up to `to`.
double MaxGapMs(const std::vector<Clock::time_point>& times, Clock::time_point from,
                Clock::time_point to) {
  Clock::time_point last = from;
  double gap = 0;
  for (const Clock::time_point t : times) {
    if (t < from) {
      continue;
    }
    if (t > to) break;
    gap = std::max(gap, std::chrono::duration<double, std::milli>(t - last).count());
    last = t;
  }
  return std::max(gap, std::chrono::duration<double, std::milli>(to - last).count());
}

// VmRSS of a process, in KiB.
long ResidentKib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::strtol(line.c_str() + 6, nullptr, 10);
  }
  return -1;
}

struct Cell {
  std::string signal;
  double status_gap_ms = 0;
  double watchdog_gap_ms = 0;
  double exit_ms = -1;  // stops only
  std::string result;
};

class SignalsTest : public DaemonTest, public ::testing::WithParamInterface<State> {
 protected:
  // One run in `state` on its own DDS domain: `stop` ends it (SIGTERM after the SIGHUPs, or
  // SIGINT alone). Appends the run's cells.
  void RunInState(State state, int domain, int stop, std::vector<Cell>* cells) {
    rich_.reset();
    {
      std::lock_guard lock(received_.mutex);
      received_.poses.clear();
      received_.statuses.clear();
      received_.status_times.clear();
    }
    const std::string camera = "sig" + std::to_string(domain);
    Subscribe(domain, camera);
    const std::string config = PrepareState(state, domain, camera);
    testing::NotifySocket notify(scratch_.path() / ("notify" + std::to_string(domain)));
    ASSERT_TRUE(notify.bound());
    setenv("NOTIFY_SOCKET", (scratch_.path() / ("notify" + std::to_string(domain))).c_str(), 1);
    setenv("WATCHDOG_USEC", std::to_string(kWatchdogUsec).c_str(), 1);
    auto daemon = Start(config);
    unsetenv("NOTIFY_SOCKET");
    unsetenv("WATCHDOG_USEC");
    ASSERT_TRUE(WaitFor([&] { return Reached(state); }, 60s))
        << "never reached " << StateName(state) << "\n"
        << daemon->Log();
    const std::string map_id = LatestStatus().map_id;
    const std::vector<std::string> shm = testing::DevShmFilesOfProcess(daemon->pid());
    std::atomic<bool> rewriting{state == State::kMapRewritten};
    std::thread rewriter;
    if (state == State::kMapMissing) std::filesystem::remove(map_);
    if (state == State::kMapCorrupt) {
      std::fstream file(map_, std::ios::in | std::ios::out | std::ios::binary);
      file.seekp(static_cast<std::streamoff>(std::filesystem::file_size(map_) / 2));
      file.write("corrupt", 7);
    }
    if (state == State::kMapRewritten) {
      // The same bytes written again and again in place, in small pieces: a reload reads a
      // file that is being written (refused) or complete (the same map).
      rewriter = std::thread([this, &rewriting] {
        const std::string bytes = testing::ReadFile(scene_ / "desk.smap");
        while (rewriting.load()) {
          std::ofstream out(map_, std::ios::binary | std::ios::in | std::ios::out);
          for (std::size_t at = 0; at < bytes.size() && rewriting.load(); at += 16384) {
            out.write(bytes.data() + at, static_cast<std::streamsize>(
                                             std::min<std::size_t>(16384, bytes.size() - at)));
            out.flush();
            std::this_thread::sleep_for(1ms);
          }
        }
      });
    }

    auto measure = [&](const std::string& name, Clock::time_point from, Clock::time_point to) {
      Cell cell;
      cell.signal = name;
      {
        std::lock_guard lock(received_.mutex);
        cell.status_gap_ms = MaxGapMs(received_.status_times, from, to);
      }
      std::vector<Clock::time_point> pings;
      for (const auto& m : notify.messages()) {
        if (m.text.find("WATCHDOG=1") != std::string::npos) pings.push_back(m.time);
      }
      cell.watchdog_gap_ms = MaxGapMs(pings, from, to);
      return cell;
    };
    auto check_serving = [&](Cell* cell) {
      EXPECT_TRUE(daemon->running()) << daemon->Log();
      const dds::StatusSample status = LatestStatus();
      // The map in use is still the first one: a refused or rewritten file changes nothing.
      EXPECT_EQ(status.map_id, map_id) << StateName(state) << "\n" << daemon->Log();
      if (MapIsRefusedThere(state)) {
        EXPECT_NE(status.message.find("refused"), std::string::npos) << status.message << "\n"
                                                                     << daemon->Log();
        const std::size_t poses = received_.pose_count();
        EXPECT_TRUE(WaitFor([&] { return received_.pose_count() >= poses + 5; }, 10s))
            << "no poses on the old map after a refused reload\n"
            << daemon->Log();
        cell->result = "refused, old map serving";
      } else if (!status.pending_map_id.empty()) {
        cell->result = "map pending (no frames)";
      } else if (status.map_loading) {
        cell->result = "still loading";
      } else {
        cell->result = status.message.empty() ? "no change" : status.message;
      }
    };

    if (stop == SIGTERM) {
      auto sent = Clock::now();
      daemon->Signal(SIGHUP);
      std::this_thread::sleep_for(kCellWindow);
      Cell hup = measure("SIGHUP", sent, Clock::now());
      check_serving(&hup);
      cells->push_back(hup);
      sent = Clock::now();
      for (int i = 0; i < 10; ++i) {
        daemon->Signal(SIGHUP);
        std::this_thread::sleep_for(2ms);  // ten signals, not one merged pending SIGHUP
      }
      std::this_thread::sleep_for(kCellWindow);
      Cell burst = measure("10 x SIGHUP", sent, Clock::now());
      check_serving(&burst);
      cells->push_back(burst);
    }
    const auto sent = Clock::now();
    daemon->Signal(stop);
    const std::optional<int> code = daemon->Wait(10s);
    const auto exited = Clock::now();
    rewriting.store(false);
    if (rewriter.joinable()) rewriter.join();
    Cell cell = measure(stop == SIGTERM ? "SIGTERM" : "SIGINT", sent, exited);
    cell.exit_ms = std::chrono::duration<double, std::milli>(exited - sent).count();
    ASSERT_TRUE(code.has_value()) << StateName(state) << ": no exit\n" << daemon->Log();
    EXPECT_EQ(*code, 0) << daemon->Log();
    EXPECT_LT(cell.exit_ms, 1000 * kSlowdown) << StateName(state) << "\n" << daemon->Log();
    cell.result = "exit " + std::to_string(*code);
    cells->push_back(cell);
    // Nothing of this process left in /dev/shm (other DDS programs may have files there).
    for (const std::string& file : shm) {
      EXPECT_FALSE(std::filesystem::exists(file)) << "left behind: " << file;
    }
    if (state == State::kMapMissing || state == State::kMapCorrupt) RestoreMap();
  }

  std::string PrepareState(State state, int domain, const std::string& camera) {
    RestoreMap();
    std::string source;  // empty: the scene's video in a loop
    const std::string rgb = (scene_ / "desk/video/rgb.txt").string();
    switch (state) {
      case State::kLost:
        source = ReplaySource(NoiseFrames(), true);
        break;
      case State::kCameraUnplugged:
      case State::kCameraGone: {
        const std::string device =
            "fake:" + rgb + "?formats=YUYV&unplug_at=15&unplug_ms=" +
            (state == State::kCameraGone ? std::string("0") : std::string("20000"));
        source = "source:\n  type: v4l2\n  v4l2:\n    device: \"" + device +
                 "\"\n    fps: 30\n    reopen_min_ms: 50\n    reopen_max_ms: 200\n";
        break;
      }
      case State::kReplayEnded:
        source = ReplaySource(rgb, false) + "    exit_at_end: false\n";
        break;
      case State::kBigMapLoading:
        WriteBigMap(1'000'000);
        break;
      default:
        break;
    }
    const std::filesystem::path config = WriteConfig(domain, camera, true, "", source);
    if (state == State::kStarting) {
      // Two readers wanted, one present: the daemon waits.
      std::string text = testing::ReadFile(config);
      const std::string from = "wait_for_readers: 1\n";
      text.replace(text.find(from), from.size(),
                   "wait_for_readers: 2\n  wait_for_readers_s: 600\n");
      std::ofstream(config, std::ios::trunc) << text;
    }
    return config.string();
  }

  bool Reached(State state) {
    const dds::StatusSample s = LatestStatus();
    switch (state) {
      case State::kStarting:
        return s.state == "starting" && !s.map_loading && !s.map_id.empty();
      case State::kLost:
        return s.state == "lost";
      case State::kCameraUnplugged:
      case State::kCameraGone:
        return s.state == "camera_lost";
      case State::kReplayEnded:
        return s.poses_published >= VideoFrames() && s.state == "ok";
      case State::kBigMapLoading:
        return s.state == "starting" && s.map_loading;
      default:
        return s.state == "ok";
    }
  }

  dds::StatusSample LatestStatus() {
    std::lock_guard lock(received_.mutex);
    return received_.statuses.empty() ? dds::StatusSample{} : received_.statuses.back();
  }

  void RestoreMap() {
    std::filesystem::copy_file(scene_ / "desk.smap", map_,
                               std::filesystem::copy_options::overwrite_existing);
  }

  std::uint64_t VideoFrames() {
    std::ifstream in(scene_ / "desk/video/rgb.txt");
    std::string line;
    std::uint64_t n = 0;
    while (std::getline(in, line)) n += !line.empty() && line[0] != '#';
    return n;
  }

  // Frames with nothing of the map in them: every pose is lost.
  std::filesystem::path NoiseFrames() {
    const std::filesystem::path folder = scratch_.path() / "noise";
    std::filesystem::create_directories(folder);
    cv::Mat image(480, 640, CV_8UC1);
    for (int i = 0; i < 10; ++i) {
      cv::randu(image, 0, 255);
      cv::imwrite((folder / ("frame" + std::to_string(i) + ".png")).string(), image);
    }
    return folder;
  }

  // The scene's map padded with random keypoints up to `count`: a map that takes seconds to
  // load, with the scene's camera and extractor so that it would be usable. Without its KD-trees
  // (they would not fit the new rows): the load builds them, the slow part.
  void WriteBigMap(std::size_t count) {
    KeypointMap map = DeserializeMap(testing::ReadFile(scene_ / "desk.smap"), "desk.smap");
    map.forest = {};
    std::mt19937 random(7);
    std::uniform_real_distribution<double> position(-5, 5);
    std::uniform_int_distribution<int> byte(0, 255);
    const std::size_t first = map.size();
    map.positions.reserve(count);
    map.descriptors.reserve(count * kDescriptorSize);
    for (std::size_t i = first; i < count; ++i) {
      map.positions.emplace_back(position(random), position(random), position(random) + 10);
      map.normals.emplace_back(0, 0, 0);
      map.num_visible.push_back(10);
      map.num_detected.push_back(10);
      for (int b = 0; b < kDescriptorSize; ++b) {
        map.descriptors.push_back(static_cast<std::uint8_t>(byte(random)));
      }
      map.descriptor_offsets.push_back(
          static_cast<std::uint32_t>(map.descriptors.size() / kDescriptorSize));
      map.observation_offsets.push_back(map.observation_offsets.back());
    }
    WriteMap(map, map_);
  }
};

TEST_P(SignalsTest, EveryCellKeepsStatusWatchdogAndAFastCleanStop) {
  const State state = GetParam();
  const int domain = 160 + 2 * static_cast<int>(state);
  std::vector<Cell> cells;
  RunInState(state, domain, SIGTERM, &cells);
  RunInState(state, domain + 1, SIGINT, &cells);
  for (const Cell& cell : cells) {
    // The status period is 200 ms and the watchdog pings every 200 ms; a gap of a second means
    // the main loop was held.
    EXPECT_LT(cell.status_gap_ms, 1000 * kSlowdown) << StateName(state) << ", " << cell.signal;
    EXPECT_LT(cell.watchdog_gap_ms, 1000 * kSlowdown) << StateName(state) << ", " << cell.signal;
    std::printf(
        "| %s | %s | %.0f ms | %.0f ms | %s | %s |\n", StateName(state), cell.signal.c_str(),
        cell.status_gap_ms, cell.watchdog_gap_ms,
        cell.exit_ms < 0 ? "" : (std::to_string(static_cast<int>(cell.exit_ms)) + " ms").c_str(),
        cell.result.c_str());
  }
}

INSTANTIATE_TEST_SUITE_P(States, SignalsTest,
                         ::testing::Values(State::kStarting, State::kTracking, State::kLost,
                                           State::kCameraUnplugged, State::kCameraGone,
                                           State::kReplayEnded, State::kMapMissing,
                                           State::kMapCorrupt, State::kMapRewritten,
                                           State::kBigMapLoading),
                         [](const ::testing::TestParamInfo<State>& test_param) {
                           return TestNameOf(StateName(test_param.param));
                         });

// A hundred reloads, each awaited: resident memory after the last is what it was after the
// tenth (old localizers are freed, none piles up).
TEST_F(DaemonTest, ResidentMemoryStaysFlatOverAHundredReloads) {
  Subscribe(190, "rss");
  auto daemon = Start(WriteConfig(190, "rss", true));
  ASSERT_TRUE(WaitFor([&] { return received_.HasStatus("ok"); }, 60s)) << daemon->Log();
  auto reloads = [&] {
    const std::string log = daemon->Log();
    std::size_t n = 0;
    for (std::size_t at = log.find("map reloaded"); at != std::string::npos;
         at = log.find("map reloaded", at + 1)) {
      ++n;
    }
    return n;
  };
  long after_ten = 0;
  for (std::size_t i = 1; i <= 100; ++i) {
    daemon->Signal(SIGHUP);
    ASSERT_TRUE(WaitFor([&] { return reloads() >= i; }, 20s)) << "reload " << i << "\n"
                                                              << daemon->Log();
    if (i == 10) after_ten = ResidentKib(daemon->pid());
  }
  const long after_hundred = ResidentKib(daemon->pid());
  std::printf("resident memory: %ld KiB after 10 reloads, %ld KiB after 100\n", after_ten,
              after_hundred);
#ifndef SEXTANT_SANITIZED
  // Resident memory wanders by several MiB from reload to reload (allocator, DDS); a leaked
  // localizer of this map would add megabytes per reload, hundreds over 90.
  EXPECT_LT(after_hundred - after_ten, 16 * 1024) << "KiB grown over 90 reloads";
#else
  // AddressSanitizer keeps freed memory in quarantine (256 MiB), so resident memory says
  // nothing here; its leak check at the daemon's exit (code 0 below) does instead.
#endif
  daemon->Signal(SIGTERM);
  const std::optional<int> code = daemon->Wait(10s);
  ASSERT_TRUE(code.has_value()) << daemon->Log();
  EXPECT_EQ(*code, 0) << daemon->Log();
}

}  // namespace
}  // namespace sextant
