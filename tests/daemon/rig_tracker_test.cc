// The rig's thread in process: frames of a simulated three-camera rig handed over as the locate
// stages hand them, the body pose and each camera's pose out, and nothing allocated per frame
// set in steady state (the operator new counter, over every thread).
#include "rig_tracker.h"

#include <gtest/gtest.h>

#include <random>

#include "sextant/testing/alloc_counter.h"

namespace sextant::daemon {
namespace {

using namespace std::chrono_literals;

constexpr double kFocal = 525;

// Records every pose into storage reserved up front, with the allocations so far.
class RecordingOutput : public PoseOutput {
 public:
  explicit RecordingOutput(std::size_t capacity) { records_.reserve(capacity); }
  void Publish(const dds::PoseSample& sample) noexcept override {
    if (records_.size() == records_.capacity()) return;
    records_.push_back({sample, testing::AllocationCount()});
    count_.store(records_.size(), std::memory_order_release);
  }
  std::size_t count() const { return count_.load(std::memory_order_acquire); }
  struct Record {
    dds::PoseSample sample;
    std::uint64_t allocations;
  };
  const std::vector<Record>& records() const { return records_; }

 private:
  std::vector<Record> records_;
  std::atomic<std::size_t> count_{0};
};

// Three cameras 120 degrees apart looking out, in a room of random points; the body moves.
struct SimulatedRig {
  std::vector<Rigid3> cam_from_body;
  std::vector<Eigen::Vector3d> points;
  SimulatedRig() {
    for (int c = 0; c < 3; ++c) {
      const double yaw = 2 * M_PI * c / 3;
      // Optical axis along the body's (cos yaw, sin yaw, 0); y down.
      Eigen::Matrix3d body_from_cam;
      const Eigen::Vector3d z(std::cos(yaw), std::sin(yaw), 0), y(0, 0, -1);
      body_from_cam.col(0) = y.cross(z);
      body_from_cam.col(1) = y;
      body_from_cam.col(2) = z;
      const Rigid3 mount{Eigen::Quaterniond(body_from_cam), 0.05 * z};
      cam_from_body.push_back(mount.Inverse());
    }
    std::mt19937 random(3);
    std::uniform_real_distribution<double> u(-4, 4);
    for (int i = 0; i < 3000; ++i) points.emplace_back(u(random), u(random), 0.5 * u(random));
  }
  static Rigid3 BodyFromWorld(int frame) {
    const double t = frame / 30.0;
    const Rigid3 world_from_body{
        Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * t, Eigen::Vector3d::UnitZ())),
        Eigen::Vector3d(0.2 * t, 0.1 * std::sin(t), 0)};
    return world_from_body.Inverse();
  }
  // Camera c's correspondences at `frame`: the points in front of it, within the image.
  void Observe(int camera, int frame, std::vector<BearingObservation>* observations,
               std::vector<Eigen::Vector3d>* world) const {
    const Rigid3 cam_from_world =
        cam_from_body[static_cast<std::size_t>(camera)] * BodyFromWorld(frame);
    for (const Eigen::Vector3d& p : points) {
      const Eigen::Vector3d x = cam_from_world * p;
      if (x.z() < 0.3 || std::abs(x.x() / x.z()) > 0.6 || std::abs(x.y() / x.z()) > 0.45) continue;
      observations->push_back(PinholeObservation({x.x() / x.z(), x.y() / x.z()}, kFocal, kFocal));
      world->push_back(p);
      if (world->size() == 150) return;
    }
  }
};

double Degrees(const Rigid3& a, const Rigid3& b) {
  return a.rotation.angularDistance(b.rotation) * 180 / M_PI;
}

TEST(RigTrackerTest, SolvesEachFrameSetAndAllocatesNothingInSteadyState) {
  constexpr int kFrames = 200;
  const SimulatedRig rig;
  // Every frame's correspondences made before the rig runs: the test's own thread then
  // allocates nothing either.
  std::vector<std::array<std::vector<BearingObservation>, 3>> observations(kFrames);
  std::vector<std::array<std::vector<Eigen::Vector3d>, 3>> points(kFrames);
  for (int f = 0; f < kFrames; ++f) {
    for (int c = 0; c < 3; ++c) {
      rig.Observe(c, f, &observations[f][static_cast<std::size_t>(c)],
                  &points[f][static_cast<std::size_t>(c)]);
      ASSERT_GE(points[f][static_cast<std::size_t>(c)].size(), 30u) << f;
    }
  }
  RecordingOutput body(kFrames);
  std::vector<std::unique_ptr<RecordingOutput>> outputs;
  std::vector<RigCamera> cameras;
  for (int c = 0; c < 3; ++c) {
    outputs.push_back(std::make_unique<RecordingOutput>(kFrames));
    cameras.push_back(
        {outputs.back().get(), nullptr, rig.cam_from_body[static_cast<std::size_t>(c)]});
  }
  FrameSetOptions sets;
  sets.cameras = 3;
  RigTracker tracker(sets, PoseEstimationOptions{}, cameras, &body, 1024, /*lossless=*/true);
  tracker.Start();
  Frame frame;
  for (int f = 0; f < kFrames; ++f) {
    frame.stamp.sequence = static_cast<std::uint64_t>(f);
    frame.stamp.source_time_s = f / 30.0;
    for (int c = 0; c < 3; ++c) {
      tracker.sink(static_cast<std::size_t>(c))
          ->OnLocated(frame, observations[f][static_cast<std::size_t>(c)],
                      points[f][static_cast<std::size_t>(c)]);
    }
  }
  for (int c = 0; c < 3; ++c) tracker.sink(static_cast<std::size_t>(c))->OnEnded();
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (body.count() < kFrames && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(1ms);
  }
  tracker.Stop();
  ASSERT_EQ(body.count(), static_cast<std::size_t>(kFrames));
  double worst_deg = 0, worst_m = 0;
  for (int f = 0; f < kFrames; ++f) {
    const dds::PoseSample& s = body.records()[static_cast<std::size_t>(f)].sample;
    EXPECT_EQ(s.state, dds::TrackingState::kTracking) << f;
    const Rigid3 truth = SimulatedRig::BodyFromWorld(f).Inverse();
    worst_deg = std::max(worst_deg, Degrees(s.world_from_cam, truth));
    worst_m = std::max(worst_m, (s.world_from_cam.translation - truth.translation).norm());
    // Each camera's pose is the body's through its mounting.
    for (int c = 0; c < 3; ++c) {
      const dds::PoseSample& cam =
          outputs[static_cast<std::size_t>(c)]->records()[static_cast<std::size_t>(f)].sample;
      const Rigid3 expected =
          s.world_from_cam * rig.cam_from_body[static_cast<std::size_t>(c)].Inverse();
      EXPECT_LT(Degrees(cam.world_from_cam, expected), 1e-9);
      EXPECT_LT((cam.world_from_cam.translation - expected.translation).norm(), 1e-9);
    }
  }
  EXPECT_LT(worst_deg, 1e-6);  // exact correspondences
  EXPECT_LT(worst_m, 1e-6);
  const std::uint64_t at40 = body.records()[40].allocations;
  const std::uint64_t at190 = body.records()[190].allocations;
  EXPECT_EQ(at190 - at40, 0u) << "allocations over 150 frame sets of three cameras";
  const FrameSetCounters counters = tracker.counters();
  EXPECT_EQ(counters.sets, static_cast<std::uint64_t>(kFrames));
  EXPECT_EQ(counters.complete, static_cast<std::uint64_t>(kFrames));
}

// The counter sees allocations (the test above could not pass by a dead counter).
TEST(RigTrackerTest, TheAllocationCounterCounts) {
  const std::uint64_t before = testing::AllocationCount();
  auto* p = new int(3);
  EXPECT_GT(testing::AllocationCount(), before);
  delete p;
}

}  // namespace
}  // namespace sextant::daemon
