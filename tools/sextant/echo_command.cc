// `sextant echo`: prints the poses Sextant publishes over DDS, then a summary of rate and
// latency.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "command.h"
#include "dds_options.h"
#include "sextant/core/clock.h"
#include "sextant/core/error.h"
#include "sextant/core/statistics.h"
#include "sextant/dds/publisher.h"
#include "sextant/dds/subscriber.h"
#include "sextant/dds/topics.h"
#include "sextant/evaluation/tum_trajectory.h"
#include "sextant/record/ros2_recorder.h"
#include "sextant/view/messages.h"

namespace sextant::cli {
namespace {

struct EchoArguments {
  DdsReaderArguments dds;
  std::string topic;
  std::string format = "text";
  int count = 0;         // 0: no limit
  double timeout_s = 0;  // 0: none
  bool reliable = false;
  std::string tum;   // write the tracked poses as a TUM trajectory here
  std::string mcap;  // record every sample received to this MCAP file
  int mcap_chunk_kib = 1024;
};

std::string StampText(std::int64_t ns) {
  const std::int64_t sec = ns >= 0 ? ns / 1'000'000'000 : (ns + 1) / 1'000'000'000 - 1;
  return fmt::format("{}.{:09d}", sec, ns - sec * 1'000'000'000);
}

// Prints the samples in one format and keeps what the summary needs. The callbacks come from
// Fast DDS's threads, so everything goes through one mutex.
class Printer {
 public:
  Printer(std::string format, int count) : format_(std::move(format)), count_(count) {
    if (format_ == "csv") {
      std::fputs(
          "camera,topic,frame_id,stamp_ns,receive_ns,x,y,z,qw,qx,qy,qz,frame,state,mode,inliers,"
          "matches,keypoints,rms_px,queue_ms,extract_ms,match_ms,pose_ms,total_ms\n",
          stdout);
      std::fflush(stdout);
    }
  }

  void OnPose(const dds::ReceivedPose& r) {
    std::lock_guard lock(mutex_);
    if (Full()) return;
    const double latency_ms = 1e-6 * static_cast<double>(r.receive_realtime_ns - r.pose.stamp_ns);
    capture_to_receive_ms_.push_back(latency_ms);
    if (r.rich) publisher_total_ms_.push_back(r.pose.latency.total_ms);
    if (received_ == 0) first_ns_ = r.receive_realtime_ns;
    last_ns_ = r.receive_realtime_ns;
    ++received_;
    if (format_ != "none") {
      const std::string line = format_ == "jsonl" ? Json(r, latency_ms)
                               : format_ == "csv" ? Csv(r)
                                                  : Text(r, latency_ms);
      std::fputs(line.c_str(), stdout);
      std::fputc('\n', stdout);
      std::fflush(stdout);
    }
    if (Full()) done_.notify_all();
  }

  void OnStatus(const std::string& camera, const dds::StatusSample& s) {
    std::lock_guard lock(mutex_);
    if (Full()) return;
    ++received_;
    if (format_ == "none") {
    } else if (format_ == "jsonl") {
      // Stamped with the receive time, as the view's status channel is.
      std::fputs((view::StatusJson(camera, RealtimeNs(), s) + "\n").c_str(), stdout);
    } else {
      fmt::print(
          stdout,
          "{} status {}{}{} fps {:.1f} captured {} published {} drops {}/{}/{}/{} skipped {} "
          "uptime {:.0f} s{}\n",
          camera, s.state, s.stalled_stage.empty() ? "" : " (stalled: " + s.stalled_stage + ")",
          s.map_loading              ? " (loading a map)"
          : s.pending_map_id.empty() ? ""
                                     : " (map " + s.pending_map_id + " pending)",
          s.fps, s.frames_captured, s.poses_published, s.drops[0], s.drops[1], s.drops[2],
          s.drops[3], s.skipped_frames, s.uptime_s, s.message.empty() ? "" : " " + s.message);
    }
    std::fflush(stdout);
    if (Full()) done_.notify_all();
  }

  // Until `count` samples arrived (true), a signal, Stop() or `deadline` (false).
  bool Wait(std::optional<std::chrono::steady_clock::time_point> deadline) {
    std::unique_lock lock(mutex_);
    while (!Full()) {
      if (StopRequested() || stopped_) return false;
      if (deadline && std::chrono::steady_clock::now() >= *deadline) return false;
      // Signal handlers cannot notify a condition variable, so poll the flag.
      done_.wait_for(lock, std::chrono::milliseconds(50));
    }
    return true;
  }

  int received() const {
    std::lock_guard lock(mutex_);
    return received_;
  }

  // --count samples have arrived: what comes after is neither printed nor recorded.
  bool done() const {
    std::lock_guard lock(mutex_);
    return Full();
  }

  void Stop() {
    std::lock_guard lock(mutex_);
    stopped_ = true;
    done_.notify_all();
  }

  void PrintSummary() const {
    std::lock_guard lock(mutex_);
    std::string text = fmt::format("{} sample(s)", received_);
    if (received_ >= 2 && last_ns_ > first_ns_) {
      text += fmt::format(", {:.2f} Hz",
                          (received_ - 1) * 1e9 / static_cast<double>(last_ns_ - first_ns_));
    }
    if (!capture_to_receive_ms_.empty()) {
      text += "; capture to receive " + Percentiles(capture_to_receive_ms_);
    }
    if (!publisher_total_ms_.empty()) {
      text += "; publisher's capture to publish " + Percentiles(publisher_total_ms_);
    }
    std::fputs(("summary: " + text + "\n").c_str(), stderr);
  }

 private:
  bool Full() const { return count_ > 0 && received_ >= count_; }

  static std::string Percentiles(const std::vector<double>& v) {
    return fmt::format("p50 {:.2f} / p90 {:.2f} / p99 {:.2f} / max {:.2f} ms", Percentile(v, 50),
                       Percentile(v, 90), Percentile(v, 99), Percentile(v, 100));
  }

  static std::string Text(const dds::ReceivedPose& r, double latency_ms) {
    const Rigid3& p = r.pose.world_from_cam;
    std::string line = fmt::format(
        "{} {} stamp {} pos {:.4f} {:.4f} {:.4f} q(wxyz) {:.5f} {:.5f} {:.5f} {:.5f} latency "
        "{:.1f} ms",
        r.camera, r.rich ? fmt::format("frame {}", r.pose.frame) : r.topic,
        StampText(r.pose.stamp_ns), p.translation.x(), p.translation.y(), p.translation.z(),
        p.rotation.w(), p.rotation.x(), p.rotation.y(), p.rotation.z(), latency_ms);
    if (r.rich) {
      line += fmt::format(" (publisher {:.1f} ms) {} {} inliers {}/{} rms {:.2f} px",
                          r.pose.latency.total_ms, dds::TrackingStateName(r.pose.state),
                          r.pose.mode == 1 ? "guided" : "global", r.pose.inliers, r.pose.matches,
                          r.pose.rms_px);
    }
    return line;
  }

  static std::string Csv(const dds::ReceivedPose& r) {
    const Rigid3& p = r.pose.world_from_cam;
    std::string line = fmt::format(
        "{},{},{},{},{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}", r.camera, r.topic,
        r.frame_id, r.pose.stamp_ns, r.receive_realtime_ns, p.translation.x(), p.translation.y(),
        p.translation.z(), p.rotation.w(), p.rotation.x(), p.rotation.y(), p.rotation.z());
    if (r.rich) {
      const dds::StageLatencies& l = r.pose.latency;
      line += fmt::format(",{},{},{},{},{},{},{:.17g},{},{},{},{},{}", r.pose.frame,
                          dds::TrackingStateName(r.pose.state), r.pose.mode, r.pose.inliers,
                          r.pose.matches, r.pose.keypoints, r.pose.rms_px, l.queue_ms, l.extract_ms,
                          l.match_ms, l.pose_ms, l.total_ms);
    } else {
      line += ",,,,,,,,,,,,";
    }
    return line;
  }

  static std::vector<double> RowMajor(const Eigen::Matrix<double, 6, 6>& m) {
    std::vector<double> row_major;
    for (int i = 0; i < 6; ++i)
      for (int k = 0; k < 6; ++k) row_major.push_back(m(i, k));
    return row_major;
  }

  static std::string Json(const dds::ReceivedPose& r, double latency_ms) {
    const Rigid3& p = r.pose.world_from_cam;
    nlohmann::json j = {
        {"camera", r.camera},
        {"topic", r.topic},
        {"frame_id", r.frame_id},
        {"stamp_ns", r.pose.stamp_ns},
        {"receive_ns", r.receive_realtime_ns},
        {"capture_to_receive_ms", latency_ms},
        {"position", {p.translation.x(), p.translation.y(), p.translation.z()}},
        {"q_wxyz", {p.rotation.w(), p.rotation.x(), p.rotation.y(), p.rotation.z()}},
    };
    if (!r.rich) {
      // From pose_cov the covariance is there; from pose it is zero, so left out.
      if (!r.pose.covariance.isZero()) j["covariance"] = RowMajor(r.pose.covariance);
      return j.dump();
    }
    const dds::StageLatencies& l = r.pose.latency;
    j["frame"] = r.pose.frame;
    j["source_time_s"] = r.pose.source_time_s;
    j["state"] = dds::TrackingStateName(r.pose.state);
    j["mode"] = r.pose.mode == 1 ? "guided" : "global";
    j["inliers"] = r.pose.inliers;
    j["matches"] = r.pose.matches;
    j["keypoints"] = r.pose.keypoints;
    j["rms_px"] = r.pose.rms_px;
    j["stage_ms"] = {{"queue", l.queue_ms},
                     {"extract", l.extract_ms},
                     {"match", l.match_ms},
                     {"pose", l.pose_ms},
                     {"total", l.total_ms}};
    j["covariance"] = RowMajor(r.pose.covariance);
    return j.dump();
  }

  const std::string format_;
  const int count_;
  mutable std::mutex mutex_;
  std::condition_variable done_;
  int received_ = 0;
  bool stopped_ = false;
  std::int64_t first_ns_ = 0, last_ns_ = 0;
  std::vector<double> capture_to_receive_ms_;
  std::vector<double> publisher_total_ms_;
};

void AddEchoOptions(CLI::App* echo, EchoArguments* args) {
  AddDdsReaderOptions(echo, &args->dds);
  echo->add_option("--topic", args->topic,
                   "explicit DDS topic, type from its suffix: rt/<camera>/pose, "
                   "rt/<camera>/pose_cov, <camera>/camera_pose, <camera>/status");
  echo->add_option("--format", args->format, "text, csv, jsonl, or none (the summary only)")
      ->check(CLI::IsMember({"text", "csv", "jsonl", "none"}));
  echo->add_option("--count", args->count, "exit 0 after this many samples (0: no limit)")
      ->check(CLI::NonNegativeNumber);
  echo->add_option("--timeout", args->timeout_s,
                   "seconds; with --count, exit 1 if they have not all arrived by then; without, "
                   "stop then (exit 1 if nothing arrived). 0: none")
      ->check(CLI::NonNegativeNumber);
  echo->add_flag("--reliable", args->reliable, "RELIABLE readers instead of BEST_EFFORT");
  echo->add_option("--tum", args->tum,
                   "also write the tracked poses as a TUM trajectory (source time, world_from_cam) "
                   "for `sextant eval --truth groundtruth.txt`; needs the rich topic");
  echo->add_option("--mcap", args->mcap,
                   "also record every sample received (and, by camera, its status) to this MCAP "
                   "file, ros2 profile, for Foxglove or `ros2 bag`, with the ROS context: /tf, "
                   "/tf_static, /diagnostics and each camera's map_points; written as FILE.part "
                   "and renamed when echo stops");
  echo->add_option("--mcap-chunk-kib", args->mcap_chunk_kib,
                   "MCAP chunk size: smaller chunks let readers seek finer, larger ones index "
                   "less")
      ->check(CLI::Range(1, 1 << 20));
}

// The --mcap recording: samples from Fast DDS's threads, the first failure kept (the recording
// is then abandoned and echo stops).
class Recording {
 public:
  // Before subscribing: a path that cannot be written fails here, with its name.
  explicit Recording(const EchoArguments& args) : path_(args.mcap) {
    if (args.mcap.empty()) return;
    record::McapWriterOptions mcap_options;
    mcap_options.chunk_size = static_cast<std::size_t>(args.mcap_chunk_kib) * 1024;
    recorder_.emplace(args.mcap, mcap_options);
  }
  bool active() const { return recorder_.has_value(); }

  void Write(const dds::SerializedSample& s, Printer* printer) {
    if (printer->done()) return;  // the --count-th sample was the last
    try {
      recorder_->Write(s.ros_topic, s.ros_type, s.cdr, s.receive_realtime_ns, s.source_realtime_ns);
    } catch (const std::exception& e) {
      std::lock_guard lock(mutex_);
      if (error_.empty()) error_ = e.what();
      printer->Stop();
    }
  }

  // After the subscriber is gone: closes the file, or throws the failure.
  void Finish() {
    if (!recorder_) return;
    if (!error_.empty()) {
      throw IoError(fmt::format("echo: recording to {} failed, nothing kept: {}", path_, error_));
    }
    recorder_->Close();
    spdlog::info("echo: {} message(s) on {} topic(s) recorded to {} ({} bytes)",
                 recorder_->message_count(), recorder_->topic_count(), path_,
                 recorder_->bytes_written());
  }

 private:
  std::string path_;
  std::optional<record::Ros2Recorder> recorder_;
  std::mutex mutex_;
  std::string error_;
};

// Sorted by time, one pose per instant (several cameras would collide: use --camera).
void WriteTrajectory(std::vector<TimedPose> trajectory, const std::string& path) {
  std::sort(trajectory.begin(), trajectory.end(),
            [](const TimedPose& a, const TimedPose& b) { return a.timestamp < b.timestamp; });
  trajectory.erase(std::unique(trajectory.begin(), trajectory.end(),
                               [](const TimedPose& a, const TimedPose& b) {
                                 return a.timestamp == b.timestamp;
                               }),
                   trajectory.end());
  WriteTumTrajectory(trajectory, path);
  spdlog::info("echo: {} tracked poses written to {}", trajectory.size(), path);
}

// Exit 1 when --count samples did not all arrive, or nothing did without --count.
void CheckArrivals(const EchoArguments& args, bool complete, int received) {
  if (StopRequested()) return;
  if (args.count > 0 && !complete) {
    throw IoError(fmt::format("echo: {} of {} samples arrived within {} s", received, args.count,
                              args.timeout_s));
  }
  if (args.count == 0 && received == 0) {
    throw IoError(fmt::format("echo: nothing arrived within {} s on domain {}", args.timeout_s,
                              args.dds.domain));
  }
}

void RunEcho(const EchoArguments& args) {
  // The recorder is echo with --mcap: the same reader enclave by default.
  dds::SubscriberOptions options = SubscriberOptionsFrom(args.dds, "/sextant/echo");
  options.topic = args.topic;
  options.reliable = args.reliable;
  options.ros_context = !args.mcap.empty();
  options.Check();
  const std::optional<dds::ParsedTopic> topic =
      args.topic.empty() ? std::nullopt : dds::ParseTopicName(args.topic);
  const bool status_topic = topic && topic->kind == dds::TopicKind::kStatus;
  Recording recording(args);
  Printer printer(args.format, args.count);
  std::optional<std::chrono::steady_clock::time_point> deadline;
  if (args.timeout_s > 0) {
    deadline = std::chrono::steady_clock::now() +
               std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                   std::chrono::duration<double>(args.timeout_s));
  }
  StopOnSignals();

  dds::StatusCallback on_status;
  if (status_topic) {
    on_status = [&printer](const std::string& camera, const dds::StatusSample& s) {
      printer.OnStatus(camera, s);
    };
  } else if (recording.active() && !topic) {
    // Recording by camera: the status too, recorded but neither printed nor counted.
    on_status = [](const std::string&, const dds::StatusSample&) {};
  }
  dds::SerializedCallback on_serialized;
  if (recording.active()) {
    on_serialized = [&](const dds::SerializedSample& s) { recording.Write(s, &printer); };
  }
  bool complete = false;
  std::mutex trajectory_mutex;
  std::vector<TimedPose> trajectory;
  {
    auto subscriber = dds::Subscriber::Create(
        options,
        [&](const dds::ReceivedPose& r) {
          printer.OnPose(r);
          if (!args.tum.empty() && r.rich && r.pose.state != dds::TrackingState::kLost) {
            std::lock_guard lock(trajectory_mutex);
            trajectory.push_back({r.pose.source_time_s, r.pose.world_from_cam.Inverse()});
          }
        },
        on_status, on_serialized);
    spdlog::debug("echo: listening on domain {}", args.dds.domain);
    complete = printer.Wait(deadline);
  }  // no callback runs after the subscriber is gone
  printer.PrintSummary();
  recording.Finish();
  if (!args.tum.empty()) WriteTrajectory(std::move(trajectory), args.tum);
  CheckArrivals(args, complete, printer.received());
}

}  // namespace

void RegisterEchoCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<EchoArguments>();
  CLI::App* echo = app.add_subcommand(
      "echo",
      "Print the poses Sextant publishes over DDS (one line each), then rate and latency "
      "(on stderr)");
  AddEchoOptions(echo, args.get());
  OnRun(echo, exit_code, [args] { RunEcho(*args); });
}

}  // namespace sextant::cli
