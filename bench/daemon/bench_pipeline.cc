// The tracker's speed on this machine (640x480, or the scene's size: docs/performance.md has
// 1280x720 and 1920x1080 too), against a single-threaded OpenCV loop (SIFT,
// FlannBasedMatcher, solvePnPRansac) on the same frames in the same run:
//   1. baseline: the OpenCV loop, frame after frame;
//   2. max: sextantd's pipeline (threads, rings, DDS writers on loopback), lossless, as fast as
//      it goes: frames per second with SIFT on every frame;
//   3. paced: the pipeline at 30 fps (newest wins), looping the video: capture-to-publish
//      latency percentiles and drops;
// 2 and 3 for each design of extraction: extract workers taking frames in turn
// (--extract-workers, default 1 and 2) times threads on each frame (--extract-threads).
// Each run's poses are compared with the scene's ground truth. Several cameras at once, as
// sextantd runs them (each its own pipeline, a row each): --cameras N splits the video into N
// cameras, --with-video LIST --with-truth GT adds another camera (a rig's).
//
//   bench_pipeline --scene DIR [--map MAP] [--extract-workers N...] [--extract-threads N...]
//                  [--max-features N] [--paced-seconds S] [--json OUT] [--plot DIR]
//                  [--cameras N | --with-video LIST --with-truth GT ...]
//
// --plot writes into DIR (PNG, SVG and JSON each): pipeline_fps (frames per second of each
// lossless run and the OpenCV loop), pipeline_latency (the paced runs' capture-to-publish
// latency, sorted: a distribution per design) and pipeline_stages (where the median latency of
// each run goes, stage by stage).
//
// DIR is a folder made by tests/daemon/make_scene.sh (desk/video/ and desk.smap), for example
// build/release/test-scenes/daemon after ctest, or scripts/bench-scene.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <sstream>
#include <thread>

#include "dds_sink.h"
#include "opencv_baseline.h"
#include "sextant/capture/replay.h"
#include "sextant/core/atomic_file.h"
#include "sextant/core/error.h"
#include "sextant/core/statistics.h"
#include "sextant/dds/participant.h"
#include "sextant/evaluation/tum_trajectory.h"
#include "sextant/experiment/run_plots.h"
#include "sextant/map/map_file.h"
#include "sextant/pipeline/pipeline.h"
#include "sextant/plot/chart.h"
#include "sextant/testing/alloc_counter.h"

namespace sextant {
namespace {

using Clock = std::chrono::steady_clock;

struct RunResult {
  std::string name;
  std::string design;  // "2 workers x 1 thread"; empty for the OpenCV loop
  std::string camera;  // with --cameras: "camera 1 of 2"
  bool paced = false;
  std::size_t frames = 0;     // frames captured
  std::size_t published = 0;  // poses out (tracked or not)
  std::size_t tracked = 0;
  std::uint64_t dropped = 0;          // while running: what newest-wins gave up
  std::uint64_t dropped_at_stop = 0;  // frames in flight when a timed run was stopped
  double seconds = 0;
  std::vector<double> latency_ms;      // capture to publish
  std::vector<double> position_err_m;  // tracked frames against the ground truth
  std::vector<double> rotation_err_deg;
  double allocations_per_frame = -1;  // steady state (after the first 20 frames), all threads
  // Where the latency goes, ms per frame: waiting for an extract worker, extraction, waiting
  // for locate (order restored), locate, waiting for publish.
  std::vector<double> wait_extract_ms, extract_ms, wait_locate_ms, locate_ms, wait_publish_ms;
  std::vector<double> matching_ms, pose_ms, keypoints, matches;  // inside locate
  std::vector<RunFrame> timeline;  // each pose out at its video time: the tracking gaps
  double longest_gap_s() const { return LongestTrackingGap(timeline).seconds; }
  double fps() const { return seconds > 0 ? static_cast<double>(published) / seconds : 0; }
};

void Score(const Rigid3& world_from_cam, std::size_t frame, const std::vector<Rigid3>& truth,
           RunResult* run) {
  const Rigid3& t = truth[frame % truth.size()];
  run->position_err_m.push_back((world_from_cam.translation - t.translation).norm());
  run->rotation_err_deg.push_back(world_from_cam.rotation.angularDistance(t.rotation) * 180 / M_PI);
}

// Publishes to DDS and records into storage reserved up front.
class RecordingSink : public PoseSink {
 public:
  RecordingSink(dds::Publisher* publisher, std::size_t capacity) : dds_(publisher) {
    records_.reserve(capacity);
  }
  void Publish(const Frame& frame) noexcept override {
    dds_.Publish(frame);
    if (records_.size() < records_.capacity()) {
      records_.push_back(
          {frame.stamp.sequence, frame.result.pose.verdict != PoseVerdict::kLost,
           frame.result.pose.cam_from_world,
           static_cast<double>(frame.times.publish_ns - frame.stamp.capture_monotonic_ns) * 1e-6,
           testing::AllocationCount(), frame.stamp.capture_monotonic_ns, frame.times,
           frame.result.timings, frame.result.keypoints, frame.result.matches,
           frame.stamp.source_time_s});
    }
  }
  struct Record {
    std::uint64_t sequence;
    bool tracked;
    Rigid3 cam_from_world;
    double latency_ms;
    std::uint64_t allocations;  // by every thread of the process so far
    std::int64_t capture_ns;
    StageTimes times;
    LocalizationTimings locate;
    int keypoints, matches;
    double video_s;
  };
  const std::vector<Record>& records() const { return records_; }

 private:
  daemon::DdsSink dds_;
  std::vector<Record> records_;
};

// One camera of a run: its replay, its sink and its pipeline, and the truth of its frames.
struct CameraRun {
  std::string name, camera;
  std::unique_ptr<FrameSource> source;
  std::unique_ptr<RecordingSink> sink;
  std::unique_ptr<Pipeline> pipeline;
  const std::vector<Rigid3>* truth = nullptr;
  PipelineCounters before_stop;
};

struct CameraVideo {
  std::filesystem::path video;
  std::vector<Rigid3> truth;
  dds::Publisher* publisher = nullptr;
};

RunResult ResultOf(const CameraRun& c, double seconds) {
  RunResult run;
  run.name = c.name;
  run.camera = c.camera;
  run.seconds = seconds;
  const PipelineCounters counters = c.pipeline->Counters();
  run.frames = counters.stages[0].processed;
  for (const StageCounters& s : c.before_stop.stages) run.dropped += s.dropped;
  for (const StageCounters& s : counters.stages) run.dropped_at_stop += s.dropped;
  run.dropped_at_stop -= run.dropped;
  const auto& records = c.sink->records();
  if (records.size() > 40) {
    run.allocations_per_frame =
        static_cast<double>(records.back().allocations - records[20].allocations) /
        static_cast<double>(records.size() - 21);
  }
  const auto ms = [](std::int64_t from, std::int64_t to) {
    return static_cast<double>(to - from) * 1e-6;
  };
  for (const auto& r : records) {
    ++run.published;
    run.latency_ms.push_back(r.latency_ms);
    run.wait_extract_ms.push_back(ms(r.capture_ns, r.times.extract_start_ns));
    run.extract_ms.push_back(ms(r.times.extract_start_ns, r.times.extract_end_ns));
    run.wait_locate_ms.push_back(ms(r.times.extract_end_ns, r.times.locate_start_ns));
    run.locate_ms.push_back(ms(r.times.locate_start_ns, r.times.locate_end_ns));
    run.wait_publish_ms.push_back(ms(r.times.locate_end_ns, r.times.publish_ns));
    run.matching_ms.push_back(r.locate.matching_ms);
    run.pose_ms.push_back(r.locate.pose_ms);
    run.keypoints.push_back(r.keypoints);
    run.matches.push_back(r.matches);
    run.timeline.push_back({.time = r.video_s, .posed = r.tracked});
    if (!r.tracked) continue;
    ++run.tracked;
    Score(r.cam_from_world.Inverse(), r.sequence, *c.truth, &run);
  }
  return run;
}

// Runs one pipeline per video at once (as sextantd runs several cameras, each with its own
// threads), until every replay ended or `seconds` passed; one result per camera.
std::vector<RunResult> RunPipelines(const std::string& name, const std::vector<CameraVideo>& videos,
                                    std::shared_ptr<const KeypointMap> map,
                                    const LocalizerOptions& localizer, const Camera& camera,
                                    DropPolicy policy, int extract_workers, int extract_threads,
                                    ReplayPacing pacing, bool loop, double seconds) {
  std::vector<CameraRun> cameras(videos.size());
  for (std::size_t i = 0; i < videos.size(); ++i) {
    ReplayOptions replay;
    replay.path = videos[i].video;
    replay.pacing = pacing;
    replay.fps = 30;
    replay.loop = loop;
    replay.preload = true;  // decoding is the camera's job, not the tracker's
    CameraRun& c = cameras[i];
    c.camera = videos.size() > 1 ? fmt::format("camera {} of {}", i + 1, videos.size()) : "";
    c.name = c.camera.empty() ? name : name + ", " + c.camera;
    c.truth = &videos[i].truth;
    c.source = OpenReplay(replay);
    PipelineOptions options;
    options.policy = policy;
    options.extract_workers = extract_workers;
    options.extract_threads = extract_threads;
    c.sink = std::make_unique<RecordingSink>(videos[i].publisher, 100000);
    c.pipeline = std::make_unique<Pipeline>(
        options, c.source.get(),
        MakeExtractStages(localizer.extractor, options.extract_workers, options.extract_threads),
        std::make_unique<LocateStage>(std::make_unique<Localizer>(map, localizer), camera,
                                      TrackingOptions{}),
        c.sink.get());
  }
  const auto start = Clock::now();
  for (CameraRun& c : cameras) c.pipeline->Start();
  const auto all_finished = [&] {
    return std::all_of(cameras.begin(), cameras.end(),
                       [](const CameraRun& c) { return c.pipeline->Finished(); });
  };
  while (!all_finished()) {
    if (seconds > 0 && Clock::now() - start > std::chrono::duration<double>(seconds)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  // Stop() drops what the stages still hold; those are not frames the running pipeline lost.
  for (CameraRun& c : cameras) c.before_stop = c.pipeline->Counters();
  for (CameraRun& c : cameras) c.pipeline->Stop();
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  std::vector<RunResult> runs;
  for (CameraRun& c : cameras) runs.push_back(ResultOf(c, elapsed));
  return runs;
}

// The frames of a TUM-style rgb.txt list ("stamp file" lines, paths relative to its folder).
std::vector<std::filesystem::path> ListedFrames(const std::filesystem::path& list) {
  std::ifstream in(list);
  if (!in || list.extension() != ".txt") {
    throw InputError(fmt::format("{}: --cameras splits an rgb.txt list", list.string()));
  }
  std::vector<std::filesystem::path> files;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string stamp, file;
    if (fields >> stamp >> file)
      files.push_back(std::filesystem::absolute(list.parent_path() / file));
  }
  return files;
}

// The single-threaded OpenCV loop on the same frames.
RunResult RunOpenCvBaseline(const std::vector<cv::Mat>& frames, const KeypointMap& map,
                            const Camera& camera, const std::vector<Rigid3>& truth) {
  bench::OpenCvBaseline baseline(map, camera, /*every_descriptor=*/false);
  RunResult run;
  run.name = "opencv loop";
  const auto start = Clock::now();
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const auto frame_start = Clock::now();
    bench::OpenCvBaseline::Frame frame;
    baseline.Extract(frames[f], &frame);
    baseline.MatchAndSolve(&frame);
    ++run.frames;
    ++run.published;
    run.latency_ms.push_back(
        std::chrono::duration<double, std::milli>(Clock::now() - frame_start).count());
    run.timeline.push_back({.time = static_cast<double>(f) / 30, .posed = frame.tracked});
    if (!frame.tracked) continue;
    ++run.tracked;
    Score(bench::OpenCvBaseline::CamFromWorld(frame).Inverse(), f, truth, &run);
  }
  run.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return run;
}

std::string Label(const RunResult& r) {
  return r.camera.empty() ? r.design : r.design + ", " + r.camera;
}

// The charts of --plot: speed, the paced latency distributions, and the stages' shares.
void WriteCharts(const std::vector<RunResult>& runs, const std::string& scene_label,
                 const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  const double baseline_fps = runs.front().fps();
  plot::Chart fps;
  fps.title = fmt::format("{}: frames per second, lossless (OpenCV loop {:.1f})", scene_label,
                          baseline_fps);
  fps.y_label = "frames per second";
  std::vector<double> fps_values;
  for (const RunResult& r : runs) {
    if (r.paced) continue;
    fps.categories.push_back(r.design.empty()
                                 ? std::string("OpenCV loop")
                                 : fmt::format("{} ({:.1f}x)", Label(r), r.fps() / baseline_fps));
    fps_values.push_back(r.fps());
  }
  fps.series.push_back(plot::BarSeries("", fps_values));
  plot::WriteChart(fps, dir / "pipeline_fps", plot::ChartFormats::kPngAndSvg);

  // Each paced run's latencies sorted, against their rank: the percentile curve (p99 at 0.99).
  plot::Chart latency;
  latency.title = fmt::format("{}: capture to publish, paced at 30 fps", scene_label);
  latency.x_label = "share of frames";
  latency.y_label = "latency ms";
  for (const RunResult& r : runs) {
    if (!r.paced || r.latency_ms.empty()) continue;
    std::vector<double> sorted = r.latency_ms, share(sorted.size());
    std::sort(sorted.begin(), sorted.end());
    for (std::size_t i = 0; i < sorted.size(); ++i) {
      share[i] = static_cast<double>(i + 1) / static_cast<double>(sorted.size());
    }
    latency.series.push_back(plot::XYLineSeries(Label(r), std::move(share), std::move(sorted)));
  }
  if (!latency.series.empty()) {
    plot::WriteChart(latency, dir / "pipeline_latency", plot::ChartFormats::kPngAndSvg);
  }

  plot::Chart stages;
  stages.title = fmt::format("{}: where the median latency goes", scene_label);
  stages.y_label = "ms (p50 of each stage)";
  std::vector<double> wait_extract, extract, wait_locate, locate, wait_publish;
  for (const RunResult& r : runs) {
    if (r.extract_ms.empty()) continue;
    stages.categories.push_back(fmt::format("{} {}", r.paced ? "paced" : "max", Label(r)));
    wait_extract.push_back(Percentile(r.wait_extract_ms, 50));
    extract.push_back(Percentile(r.extract_ms, 50));
    wait_locate.push_back(Percentile(r.wait_locate_ms, 50));
    locate.push_back(Percentile(r.locate_ms, 50));
    wait_publish.push_back(Percentile(r.wait_publish_ms, 50));
  }
  if (!stages.categories.empty()) {
    stages.width = 1000;
    stages.series = {plot::StackedBarSeries("wait for extract", wait_extract),
                     plot::StackedBarSeries("extract", extract),
                     plot::StackedBarSeries("wait for locate", wait_locate),
                     plot::StackedBarSeries("locate", locate),
                     plot::StackedBarSeries("wait for publish", wait_publish)};
    plot::WriteChart(stages, dir / "pipeline_stages", plot::ChartFormats::kPngAndSvg);
  }
  fmt::print("charts: {}/pipeline_fps.png, pipeline_latency.png, pipeline_stages.png\n",
             dir.string());
}

nlohmann::json Quantiles(const std::vector<double>& values) {
  return {{"p50", Percentile(values, 50)}, {"p99", Percentile(values, 99)}};
}

nlohmann::json Json(const RunResult& r, double baseline_fps) {
  return {{"name", r.name},
          {"camera", r.camera},
          {"frames", r.frames},
          {"published", r.published},
          {"tracked", r.tracked},
          {"longest_gap_s", r.longest_gap_s()},
          {"dropped", r.dropped},
          {"dropped_at_stop", r.dropped_at_stop},
          {"seconds", r.seconds},
          {"fps", r.fps()},
          {"fps_ratio_to_opencv", baseline_fps > 0 ? r.fps() / baseline_fps : 0},
          {"latency_ms",
           {{"p50", Percentile(r.latency_ms, 50)},
            {"p90", Percentile(r.latency_ms, 90)},
            {"p99", Percentile(r.latency_ms, 99)},
            {"max", Percentile(r.latency_ms, 100)}}},
          {"allocations_per_frame", r.allocations_per_frame},
          {"stage_ms",
           {{"wait_extract", Quantiles(r.wait_extract_ms)},
            {"extract", Quantiles(r.extract_ms)},
            {"wait_locate", Quantiles(r.wait_locate_ms)},
            {"locate", Quantiles(r.locate_ms)},
            {"wait_publish", Quantiles(r.wait_publish_ms)},
            {"matching", Quantiles(r.matching_ms)},
            {"pose", Quantiles(r.pose_ms)}}},
          {"keypoints", Quantiles(r.keypoints)},
          {"matches", Quantiles(r.matches)},
          {"median_position_error_mm", Percentile(r.position_err_m, 50) * 1000},
          {"median_rotation_error_deg", Percentile(r.rotation_err_deg, 50)}};
}

int Run(int argc, char** argv) {
  CLI::App app{"bench_pipeline: sextantd's pipeline against a single-threaded OpenCV loop"};
  std::filesystem::path scene, map_path, json_path, plot_dir, video, truth_path;
  std::string extractor = "opencv-sift";
  double paced_seconds = 10;
  int domain = 199;
  bool best_effort = false;
  std::vector<int> workers = {1, 2}, threads = {1};
  int max_features = -1;
  int cameras = 1;
  auto* scene_option = app.add_option("--scene", scene, "folder from tests/daemon/make_scene.sh");
  auto* video_option = app.add_option(
      "--video", video, "another video: a TUM rgb.txt (with --truth and --map), e.g. real video");
  app.add_option("--truth", truth_path, "with --video: its TUM groundtruth.txt, one line per frame")
      ->needs(video_option);
  scene_option->excludes(video_option);
  app.add_option("--map", map_path, "map (default SCENE/desk.smap)");
  app.add_option("--extractor", extractor, "ignored: the map's own extractor is used");
  app.add_option("--paced-seconds", paced_seconds, "length of the paced 30 fps run");
  app.add_option("--extract-workers", workers,
                 "extract worker counts to run the pipeline with, each a max and a paced run")
      ->check(CLI::Range(1, kMaxExtractWorkers));
  app.add_option("--extract-threads", threads,
                 "threads per frame in each worker (sextant-sift), each count with each worker "
                 "count")
      ->check(CLI::Range(1, kMaxExtractWorkers));
  app.add_option("--max-features", max_features,
                 "keep the strongest N keypoints per frame (sextantd's extractor.max_features; "
                 "default the map's extractor default, 0 = all)");
  app.add_option("--cameras", cameras,
                 "split the video into N consecutive parts, each a camera with its own pipeline, "
                 "all running at once (sextantd with N cameras); one row per camera")
      ->check(CLI::Range(1, 8));
  std::vector<std::filesystem::path> with_videos, with_truths;
  app.add_option("--with-video", with_videos,
                 "another camera running at once, a TUM rgb.txt (e.g. a rig's other camera), "
                 "with its --with-truth; repeatable");
  app.add_option("--with-truth", with_truths, "the --with-video's groundtruth.txt, in order");
  app.add_option("--domain", domain, "DDS domain of the writers (loopback only)");
  app.add_flag("--best-effort", best_effort,
               "BEST_EFFORT pose writers (dds.pose_reliability: best_effort); default RELIABLE");
  app.add_option("--json", json_path, "write the results as JSON");
  app.add_option("--plot", plot_dir, "write speed and latency charts (PNG, SVG, JSON) here");
  CLI11_PARSE(app, argc, argv);
  if (with_videos.size() != with_truths.size() || (!with_videos.empty() && cameras > 1)) {
    std::fprintf(stderr,
                 "bench_pipeline: a --with-truth for each --with-video, and not with --cameras\n");
    return 2;
  }
  if (!with_videos.empty()) cameras = 1 + static_cast<int>(with_videos.size());
  if (scene.empty() == video.empty() ||
      (!video.empty() && (truth_path.empty() || map_path.empty()))) {
    std::fprintf(stderr, "bench_pipeline: give --scene, or --video with --truth and --map\n");
    return 2;
  }
  if (map_path.empty()) map_path = scene / "desk.smap";
  if (video.empty()) {
    video = scene / "desk/video/rgb.txt";
    truth_path = scene / "desk/video/groundtruth.txt";
  }
  // Before minutes of runs, not after them.
  if (!json_path.empty() &&
      !std::filesystem::is_directory(json_path.parent_path().empty() ? std::filesystem::path(".")
                                                                     : json_path.parent_path())) {
    throw IoError(fmt::format("{}: its folder does not exist", json_path.string()));
  }
  if (!plot_dir.empty()) std::filesystem::create_directories(plot_dir);
  const std::vector<Rigid3> truth = ReadWorldFromCam(truth_path);
  auto map = std::make_shared<const KeypointMap>(ReadMap(map_path));
  const Camera camera = map->images.front().camera;
  LocalizerOptions localizer;
  // What the map was built with (its settings: contrast), at first octave 0 or above, as
  // sextantd does.
  localizer.extractor = TrackerExtractorOptions(map->extractor);
  if (max_features >= 0) localizer.extractor.max_features = max_features;
  extractor = localizer.extractor.implementation;

  // The same frames for the baseline, decoded once.
  std::vector<cv::Mat> frames;
  std::vector<std::filesystem::path> frame_files;  // for --cameras: the lists of the parts
  {
    ReplayOptions replay;
    replay.path = video;
    replay.pacing = ReplayPacing::kAsFastAsPossible;
    auto source = OpenReplay(replay);
    cv::Mat gray;
    FrameStamp stamp;
    while (true) {
      const ReadStatus status = source->Read(&gray, &stamp);
      if (status == ReadStatus::kEndOfStream) break;
      if (status == ReadStatus::kFrame) frames.push_back(gray.clone());
    }
  }
  if (cameras > 1 && with_videos.empty()) frame_files = ListedFrames(video);
  // --cameras N: the video split into N consecutive parts, each a camera of its own with its
  // own publisher on one participant, all running at once (sextantd with N cameras).
  dds::ParticipantOptions participant;
  participant.domain = domain;
  participant.name = "sextant/bench";
  const std::shared_ptr<dds::Participant> shared = dds::Participant::Create(participant);
  std::vector<std::unique_ptr<dds::Publisher>> publishers;
  std::vector<CameraVideo> videos;
  const std::filesystem::path parts_dir =
      std::filesystem::temp_directory_path() / fmt::format("bench_pipeline_{}", getpid());
  for (int k = 0; k < cameras; ++k) {
    dds::PublisherOptions dds_options;
    dds_options.domain = domain;
    dds_options.camera = cameras > 1 ? fmt::format("bench{}", k) : "bench";
    dds_options.pose_reliability =
        best_effort ? dds::PoseReliability::kBestEffort : dds::PoseReliability::kReliable;
    publishers.push_back(dds::Publisher::Create(dds_options, shared));
    CameraVideo part;
    part.publisher = publishers.back().get();
    if (k == 0 && (cameras == 1 || !with_videos.empty())) {
      part.video = video;
      part.truth = truth;
    } else if (!with_videos.empty()) {
      part.video = with_videos[static_cast<std::size_t>(k - 1)];
      part.truth = ReadWorldFromCam(with_truths[static_cast<std::size_t>(k - 1)]);
    } else {
      std::filesystem::create_directories(parts_dir);
      part.video = parts_dir / fmt::format("camera{}.txt", k);
      const std::size_t first = frame_files.size() * static_cast<std::size_t>(k) / cameras;
      const std::size_t last = frame_files.size() * static_cast<std::size_t>(k + 1) / cameras;
      WriteFileAtomically(part.video, [&](std::ostream& o) {
        for (std::size_t f = first; f < last; ++f) {
          o << fmt::format("{:.6f} {}\n", static_cast<double>(f - first) / 30.0,
                           frame_files[f].string());
        }
      });
      part.truth.assign(truth.begin() + static_cast<std::ptrdiff_t>(first % truth.size()),
                        truth.begin() + static_cast<std::ptrdiff_t>(std::min(last, truth.size())));
    }
    videos.push_back(std::move(part));
  }

  fmt::print(
      "bench_pipeline: {} frames {}x{}{}, map {} ({} keypoints), extractor {} ({}, at most {} "
      "keypoints), {} pose writers, {} cores\n",
      frames.size(), camera.width, camera.height,
      cameras == 1          ? std::string()
      : with_videos.empty() ? fmt::format(", split into {} cameras running at once", cameras)
                            : fmt::format(", with {} more cameras running at once", cameras - 1),
      map_path.string(), map->size(), extractor, map->extractor.settings,
      localizer.extractor.max_features, best_effort ? "best-effort" : "reliable",
      std::thread::hardware_concurrency());
  const RunResult baseline = RunOpenCvBaseline(frames, *map, camera, truth);
  std::vector<RunResult> runs = {baseline};
  for (const int n : workers) {
    for (const int t : threads) {
      const std::string design =
          fmt::format("{} worker{} x {} thread{}", n, n > 1 ? "s" : "", t, t > 1 ? "s" : "");
      for (RunResult& run :
           RunPipelines(fmt::format("max (lossless), {}", design), videos, map, localizer, camera,
                        DropPolicy::kLossless, n, t, ReplayPacing::kAsFastAsPossible, false, 0)) {
        run.design = design;
        runs.push_back(std::move(run));
      }
      for (RunResult& run :
           RunPipelines(fmt::format("paced 30 fps ({} s), {}", paced_seconds, design), videos, map,
                        localizer, camera, DropPolicy::kNewestWins, n, t, ReplayPacing::kFixedRate,
                        true, paced_seconds)) {
        run.design = design;
        run.paced = true;
        runs.push_back(std::move(run));
      }
    }
  }
  if (cameras > 1) std::filesystem::remove_all(parts_dir);

  fmt::print(
      "\n| run | frames | poses | tracked | longest gap s | dropped (in flight at stop) | fps | x "
      "OpenCV | latency p50 / p99 / max ms | median err mm / deg | allocations / frame "
      "|\n|---|---|---|---|---|---|---|---|---|---|---|\n");
  nlohmann::json out = {{"frames", frames.size()},
                        {"max_features", localizer.extractor.max_features},
                        {"extractor_settings", map->extractor.settings},
                        {"width", camera.width},
                        {"height", camera.height},
                        {"extractor", extractor},
                        {"map_keypoints", map->size()},
                        {"best_effort", best_effort},
                        {"runs", nlohmann::json::array()}};
  for (const RunResult& run : runs) {
    const RunResult* r = &run;
    fmt::print(
        "| {} | {} | {} | {} | {:.2f} | {} ({}) | {:.1f} | {:.2f} | {:.1f} / {:.1f} / {:.1f} | "
        "{:.2f} / {:.3f} | {} |\n",
        r->name, r->frames, r->published, r->tracked, r->longest_gap_s(), r->dropped,
        r->dropped_at_stop, r->fps(), r->fps() / baseline.fps(), Percentile(r->latency_ms, 50),
        Percentile(r->latency_ms, 99), Percentile(r->latency_ms, 100),
        Percentile(r->position_err_m, 50) * 1000, Percentile(r->rotation_err_deg, 50),
        r->allocations_per_frame < 0 ? std::string("-")
                                     : fmt::format("{:.1f}", r->allocations_per_frame));
    out["runs"].push_back(Json(*r, baseline.fps()));
  }
  fmt::print(
      "\nWhere the latency goes (ms, p50 / p99): wait for extract | extract | wait for locate | "
      "locate (matching + pose) | wait for publish | keypoints | matches\n");
  for (const RunResult& r : runs) {
    if (r.extract_ms.empty()) continue;
    fmt::print(
        "| {} | {:.1f} / {:.1f} | {:.1f} / {:.1f} | {:.1f} / {:.1f} | {:.1f} / {:.1f} "
        "({:.1f} + {:.1f}) | {:.1f} / {:.1f} | {:.0f} | {:.0f} |\n",
        r.name, Percentile(r.wait_extract_ms, 50), Percentile(r.wait_extract_ms, 99),
        Percentile(r.extract_ms, 50), Percentile(r.extract_ms, 99),
        Percentile(r.wait_locate_ms, 50), Percentile(r.wait_locate_ms, 99),
        Percentile(r.locate_ms, 50), Percentile(r.locate_ms, 99), Percentile(r.matching_ms, 50),
        Percentile(r.pose_ms, 50), Percentile(r.wait_publish_ms, 50),
        Percentile(r.wait_publish_ms, 99), Percentile(r.keypoints, 50), Percentile(r.matches, 50));
  }
  if (!json_path.empty()) {
    WriteFileAtomically(json_path, [&](std::ostream& o) { o << out.dump(2) << "\n"; });
    fmt::print("\nwrote {}\n", json_path.string());
  }
  if (!plot_dir.empty()) {
    const std::string label =
        scene.empty() ? video.parent_path().filename().string() : std::string("desk video");
    WriteCharts(runs, label, plot_dir);
  }
  return 0;
}

}  // namespace
}  // namespace sextant

int main(int argc, char** argv) {
  try {
    return sextant::Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_pipeline: %s\n", e.what());
    return 1;
  }
}
