// Does a flood of rt/initialpose slow tracking? sextantd replays the scene's video paced at 30
// fps (looping) and this program reads its poses; each run measures the capture-to-publish
// latency (the pose's latency.total_ms) over the same stretch of seconds:
//   1. baseline: no flood;
//   2. bad: flood_initial_pose (another process) sends 1 kHz of samples sextantd must refuse;
//   3. valid: the same rate of valid initial poses at the video's first true pose.
// Each run is a fresh sextantd, all in one invocation; --repeats N runs the three in turn N
// times and prints the median of each (a shared machine's load drifts). It also reads
// sextantd's rt/diagnostics (the input counters), its CPU time (/proc) and counts the initial
// poses it applied (its log).
//
//   bench_flood --scene DIR [--seconds S] [--repeats N] [--rate HZ] [--domain 210..217]
//               [--json OUT]
//
// DIR is a folder made by tests/daemon/make_scene.sh (desk/video/ and desk.smap), for example
// build/release/test-scenes/daemon after ctest.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "qos.h"  // lib/dds/src
#include "sextant/core/error.h"
#include "sextant/core/statistics.h"
#include "sextant/dds/subscriber.h"
#include "sextant/dds/topics.h"
#include "sextantPubSubTypes.h"

namespace sextant {
namespace {

namespace fs = std::filesystem;
namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// A child process, its stdout and stderr into `log`; SIGKILLed if still running at the end.
class Process {
 public:
  // Everything the child needs is made before fork: DDS threads run in this process, and the
  // child only calls dup2 and execv.
  Process(const std::vector<std::string>& argv, const fs::path& log) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) throw IoError(log.string() + ": cannot be written");
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      execv(args[0], args.data());
      _exit(127);
    }
    close(fd);
    if (pid_ < 0) throw IoError("fork failed");
  }
  ~Process() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  // SIGTERM, then the exit code (SIGKILL after `timeout`).
  int Stop(std::chrono::seconds timeout) {
    if (exited_) return code_;
    kill(pid_, SIGTERM);
    return Wait(timeout);
  }
  bool Running() {
    if (exited_) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == 0) return true;
    exited_ = true;
    code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return false;
  }
  int Wait(std::chrono::seconds timeout) {
    const auto deadline = Clock::now() + timeout;
    int status = 0;
    while (waitpid(pid_, &status, WNOHANG) == 0) {
      if (Clock::now() > deadline) {
        kill(pid_, SIGKILL);
        waitpid(pid_, &status, 0);
        break;
      }
      std::this_thread::sleep_for(10ms);
    }
    exited_ = true;
    code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return code_;
  }

 private:
  pid_t pid_ = -1;

 public:
  // CPU seconds the process has used (user + system), from /proc.
  double CpuSeconds() const {
    std::ifstream in(fmt::format("/proc/{}/stat", pid_));
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t close = text.rfind(')');
    if (close == std::string::npos) return 0;
    std::istringstream fields(text.substr(close + 2));
    std::string field;
    double utime = 0, stime = 0;
    for (int i = 3; i <= 15 && fields >> field; ++i) {  // fields 14 and 15: utime, stime
      if (i == 14) utime = std::stod(field);
      if (i == 15) stime = std::stod(field);
    }
    return (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  }

 private:
  bool exited_ = false;
  int code_ = -1;
};

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// The newest rt/diagnostics values of one camera, from a raw reader.
class DiagnosticsReader : public fdds::DataReaderListener {
 public:
  DiagnosticsReader(int domain, std::string name) : name_(std::move(name)) {
    participant_ = dds::internal::CreateParticipant(
        domain, dds::internal::ParticipantQos(domain, {}, false, "bench_flood_diagnostics"));
    type_.register_type(participant_);
    fdds::Topic* topic = participant_->create_topic(std::string(dds::kDiagnosticsTopic),
                                                    type_.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    fdds::Subscriber* subscriber = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    subscriber->create_datareader(topic, dds::internal::PoseReaderQos(true, 8), this);
  }
  ~DiagnosticsReader() override { dds::internal::DeleteParticipant(participant_); }
  DiagnosticsReader(const DiagnosticsReader&) = delete;
  DiagnosticsReader& operator=(const DiagnosticsReader&) = delete;

  void on_data_available(fdds::DataReader* reader) override {
    fdds::SampleInfo info;
    while (reader->take_next_sample(&message_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      for (const auto& status : message_.status()) {
        if (status.name() != name_) continue;
        std::lock_guard lock(mutex_);
        values_.clear();
        for (const auto& kv : status.values()) values_[kv.key()] = kv.value();
      }
    }
  }
  std::map<std::string, std::string> values() const {
    std::lock_guard lock(mutex_);
    return values_;
  }

 private:
  using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;
  std::string name_;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::TypeSupport type_{new diagnostic_msgs::msg::dds_::DiagnosticArray_PubSubType()};
  diagnostic_msgs::msg::dds_::DiagnosticArray_ message_;
  mutable std::mutex mutex_;
  std::map<std::string, std::string> values_;
};

struct Run {
  std::string name;
  std::string flood;  // "", "bad", "valid"
  std::size_t poses = 0, lost = 0;
  double fps = 0, p50 = 0, p99 = 0, max = 0;
  double flooder_cpu = 0;    // the flooder's, the same way
  double cpu = 0;            // sextantd's CPU seconds per second over the measured stretch
  std::string flood_report;  // the flooder's "sent N in S s"
  std::size_t initial_poses_applied = 0;
  std::map<std::string, std::string> diagnostics;
};

struct Setup {
  fs::path scene, sextantd, flooder, work;
  int domain = 216;
  double seconds = 20, warmup = 3, rate = 1000;
  std::vector<double> first_pose;  // x y z qx qy qz qw
};

fs::path WriteConfig(const Setup& s) {
  const fs::path path = s.work / "sextant.yaml";
  std::ofstream out(path);
  out << "camera_name: flood\nmap: " << (s.scene / "desk.smap").string()
      << "\nsource:\n  type: replay\n  replay:\n    path: "
      << (s.scene / "desk/video/rgb.txt").string()
      << "\n    pacing: fixed\n    fps: 30\n    loop: true\n"
      << "dds:\n  domain: " << s.domain << "\n  wait_for_readers: 1\n"
      << "status:\n  period_ms: 500\n";
  return path;
}

Run Measure(const Setup& s, const std::string& name, const std::string& flood) {
  Run run;
  run.name = name;
  run.flood = flood;
  struct Received {
    std::mutex mutex;
    std::vector<std::pair<Clock::time_point, dds::PoseSample>> poses;
  } received;
  received.poses.reserve(100000);
  DiagnosticsReader diagnostics(s.domain, "sextant: flood");
  dds::SubscriberOptions options;
  options.domain = s.domain;
  options.camera = "flood";
  options.reliable = true;
  auto subscriber = dds::Subscriber::Create(options, [&](const dds::ReceivedPose& p) {
    if (!p.rich) return;
    std::lock_guard lock(received.mutex);
    received.poses.emplace_back(Clock::now(), p.pose);
  });
  const fs::path log = s.work / fmt::format("sextantd-{}.log", flood.empty() ? "none" : flood);
  Process daemon({s.sextantd.string(), "--config", WriteConfig(s).string()}, log);
  const auto first_deadline = Clock::now() + 60s;
  while (true) {
    {
      std::lock_guard lock(received.mutex);
      if (!received.poses.empty()) break;
    }
    if (Clock::now() > first_deadline || !daemon.Running()) {
      throw IoError("sextantd published no pose: " + log.string());
    }
    std::this_thread::sleep_for(20ms);
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(s.warmup));
  std::unique_ptr<Process> flooder;
  const fs::path flood_log = s.work / fmt::format("flood-{}.log", flood);
  if (!flood.empty()) {
    std::vector<std::string> argv = {s.flooder.string(),
                                     "--domain",
                                     std::to_string(s.domain),
                                     "--kind",
                                     flood,
                                     "--rate",
                                     fmt::format("{}", s.rate),
                                     "--seconds",
                                     fmt::format("{}", s.seconds + 2),
                                     "--pose"};
    for (double v : s.first_pose) argv.push_back(fmt::format("{:.17g}", v));
    flooder = std::make_unique<Process>(argv, flood_log);
    // Until it runs at its rate: "ready" in its log.
    const auto deadline = Clock::now() + 20s;
    while (ReadFile(flood_log).find("ready") == std::string::npos && Clock::now() < deadline) {
      std::this_thread::sleep_for(10ms);
    }
    std::this_thread::sleep_for(500ms);
  }
  const Clock::time_point start = Clock::now();
  const double cpu_start = daemon.CpuSeconds();
  const double flooder_cpu_start = flooder ? flooder->CpuSeconds() : 0;
  std::this_thread::sleep_for(std::chrono::duration<double>(s.seconds));
  const Clock::time_point end = Clock::now();
  const double measured_s = std::chrono::duration<double>(end - start).count();
  run.cpu = (daemon.CpuSeconds() - cpu_start) / measured_s;
  if (flooder) run.flooder_cpu = (flooder->CpuSeconds() - flooder_cpu_start) / measured_s;
  if (flooder) {
    flooder->Wait(10s);
    run.flood_report = ReadFile(flood_log);
    run.flood_report.erase(0, run.flood_report.find("sent"));
    while (!run.flood_report.empty() && run.flood_report.back() == '\n') {
      run.flood_report.pop_back();
    }
  }
  // The counters once the flood is over (the status period is 500 ms).
  std::this_thread::sleep_for(1200ms);
  run.diagnostics = diagnostics.values();
  daemon.Stop(20s);
  subscriber.reset();
  std::vector<double> latencies;
  {
    std::lock_guard lock(received.mutex);
    for (const auto& [at, pose] : received.poses) {
      if (at < start || at >= end) continue;
      ++run.poses;
      if (pose.state == dds::TrackingState::kLost) ++run.lost;
      latencies.push_back(pose.latency.total_ms);
    }
  }
  run.fps = static_cast<double>(run.poses) / std::chrono::duration<double>(end - start).count();
  if (!latencies.empty()) {
    run.p50 = Percentile(latencies, 50);
    run.p99 = Percentile(latencies, 99);
    run.max = *std::max_element(latencies.begin(), latencies.end());
  }
  run.initial_poses_applied = Count(ReadFile(log), "initial pose received: the next frame");
  return run;
}

std::vector<double> FirstTruePose(const fs::path& truth) {
  std::ifstream in(truth);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    double t = 0;
    std::vector<double> pose(7);
    fields >> t;
    for (double& v : pose) fields >> v;
    if (fields) return pose;
  }
  throw InputError(truth.string() + ": no pose");
}

}  // namespace
}  // namespace sextant

int main(int argc, char** argv) {
  using namespace sextant;
  CLI::App app{"sextantd's capture-to-publish latency with and without a 1 kHz /initialpose flood"};
  Setup s;
  std::string json;
  app.add_option("--scene", s.scene, "folder with desk/video/ and desk.smap")->required();
  app.add_option("--seconds", s.seconds, "measured seconds per run")->check(CLI::PositiveNumber);
  app.add_option("--rate", s.rate, "flood rate, samples per second")->check(CLI::PositiveNumber);
  app.add_option("--domain", s.domain, "DDS domain")->check(CLI::Range(210, 217));
  app.add_option("--json", json, "write the results here");
  int repeats = 1;
  app.add_option("--repeats", repeats, "rounds of the three runs")->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  try {
    const fs::path self = fs::canonical("/proc/self/exe").parent_path();
    s.sextantd = self.parent_path().parent_path() / "daemon/sextantd";
    s.flooder = self / "flood_initial_pose";
    for (const fs::path& p : {s.sextantd, s.flooder}) {
      if (!fs::exists(p)) throw IoError(p.string() + ": not built");
    }
    s.scene = fs::absolute(s.scene);  // the config lives elsewhere
    s.first_pose = FirstTruePose(s.scene / "desk/video/groundtruth.txt");
    char dir[] = "/tmp/bench_flood.XXXXXX";
    if (mkdtemp(dir) == nullptr) throw IoError("cannot make a folder in /tmp");
    s.work = dir;
    // The three kinds in turn, `repeats` times: a machine whose load drifts shifts all three.
    std::vector<Run> runs;
    for (int i = 0; i < repeats; ++i) {
      const std::string round = repeats > 1 ? fmt::format(" #{}", i + 1) : "";
      runs.push_back(Measure(s, "baseline: no flood" + round, ""));
      runs.push_back(Measure(s, fmt::format("{:.0f} Hz bad poses{}", s.rate, round), "bad"));
      runs.push_back(Measure(s, fmt::format("{:.0f} Hz valid poses{}", s.rate, round), "valid"));
    }

    fmt::print("sextantd, paced replay at 30 fps, {:.0f} s measured per run (logs in {})\n\n",
               s.seconds, s.work.string());
    fmt::print("{:<30} {:>6} {:>6} {:>5} {:>8} {:>8} {:>8} {:>6} {:>8} {:>9} {:>9}\n", "run",
               "poses", "fps", "lost", "p50 ms", "p99 ms", "max ms", "cpu", "applied", "accepted",
               "refused");
    nlohmann::json out = nlohmann::json::array();
    for (const Run& r : runs) {
      const auto value = [&](const std::string& key) {
        const auto it = r.diagnostics.find(key);
        return it == r.diagnostics.end() ? std::uint64_t{0} : std::stoull(it->second);
      };
      std::uint64_t refused = 0;
      nlohmann::json counters = nlohmann::json::object();
      for (const auto& [key, v] : r.diagnostics) {
        if (key.rfind("initial_pose_", 0) != 0) continue;
        counters[key] = std::stoull(v);
        if (key != "initial_pose_accepted") refused += std::stoull(v);
      }
      fmt::print(
          "{:<30} {:>6} {:>6.1f} {:>5} {:>8.1f} {:>8.1f} {:>8.1f} {:>6.2f} {:>8} {:>9} {:>9}\n",
          r.name, r.poses, r.fps, r.lost, r.p50, r.p99, r.max, r.cpu, r.initial_poses_applied,
          value("initial_pose_accepted"), refused);
      if (!r.flood_report.empty()) {
        fmt::print("    flooder: {}, {:.2f} CPU s/s\n", r.flood_report, r.flooder_cpu);
      }
      out.push_back({{"run", r.name},
                     {"flood", r.flood},
                     {"poses", r.poses},
                     {"fps", r.fps},
                     {"lost", r.lost},
                     {"latency_p50_ms", r.p50},
                     {"latency_p99_ms", r.p99},
                     {"latency_max_ms", r.max},
                     {"sextantd_cpu_s_per_s", r.cpu},
                     {"flooder_cpu_s_per_s", r.flooder_cpu},
                     {"initial_poses_applied", r.initial_poses_applied},
                     {"flooder", r.flood_report},
                     {"diagnostics_counters", counters}});
    }
    // Per kind, the median over the rounds.
    if (repeats > 1) {
      fmt::print("\nmedian of {} rounds:\n{:<30} {:>8} {:>8} {:>6}\n", repeats, "flood", "p50 ms",
                 "p99 ms", "cpu");
      for (const std::string kind : {"", "bad", "valid"}) {
        std::vector<double> p50, p99, cpu;
        for (const Run& r : runs) {
          if (r.flood != kind) continue;
          p50.push_back(r.p50);
          p99.push_back(r.p99);
          cpu.push_back(r.cpu);
        }
        fmt::print("{:<30} {:>8.1f} {:>8.1f} {:>6.2f}\n", kind.empty() ? "none (baseline)" : kind,
                   Median(p50), Median(p99), Median(cpu));
      }
    }
    fmt::print(
        "\n(cpu: sextantd's CPU seconds per second; applied: initial poses sextantd offered to "
        "tracking; accepted/refused: its "
        "rt/diagnostics counters after the flood, counted since sextantd started)\n");
    fmt::print("{}\n", out.dump(2));
    if (!json.empty()) std::ofstream(json) << out.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_flood: %s\n", e.what());
    return 1;
  }
  return 0;
}
