// Fig. 1 on hand-made scenes whose expected keypoints are known exactly.
#include "sextant/map_builder/builder.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "descriptor_aggregation.h"
#include "sextant/core/error.h"
#include "view_matching.h"

namespace sextant {
namespace {

// A camera at the origin looking down +z: a point (x, y, z) lands on (100 x/z + 99.5, ...).
Camera TestCamera() {
  return Camera::FromColmap(CameraModel::kPinhole, 200, 100, {100, 100, 100, 50});
}

// `num_images` identical views of the given points, with normals toward the camera.
Reconstruction Scene(int num_images, std::vector<Eigen::Vector3d> points) {
  Reconstruction rec;
  rec.cameras[1] = TestCamera();
  for (int j = 0; j < num_images; ++j) {
    Image im;
    im.id = static_cast<std::uint32_t>(j + 1);
    im.camera_id = 1;
    im.name = "view" + std::to_string(j) + ".png";
    rec.images[im.id] = im;
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    Point3D p;
    p.id = i + 1;
    p.xyz = points[i];
    rec.points.push_back(p);
    rec.normals.push_back(-points[i].normalized());
  }
  rec.normal_source = NormalSource::kInput;
  return rec;
}

std::vector<std::uint8_t> Descriptor(std::uint8_t fill) {
  return std::vector<std::uint8_t>(kDescriptorSize, fill);
}

// Features per image name: keypoints with descriptors.
struct FakeFeatures {
  std::map<std::string, Features> by_image;
  void Add(const std::string& image, float x, float y, const std::vector<std::uint8_t>& d,
           float orientation = 0) {
    Features& f = by_image[image];
    f.keypoints.push_back({x, y, 4.0f, orientation, 1.0f});
    f.descriptors.insert(f.descriptors.end(), d.begin(), d.end());
  }
  FeatureSource Source() const {
    return [this](const Image& image, const Camera&, Features* out) {
      auto it = by_image.find(image.name);
      *out = it == by_image.end() ? Features{} : it->second;
    };
  }
};

const ExtractorInfo kInfo{"test", "1", ""};

MapBuilderOptions Options(int th_v, double th_d = 5) {
  MapBuilderOptions o;
  o.th_v = th_v;
  o.th_d = th_d;
  o.th_d_from_model = false;
  o.aggregation = DescriptorAggregation::kMean;  // eq. (2)
  o.min_detection_ratio = 0;  // the paper's rule; the ratio has a test of its own
  o.show_progress = false;
  o.num_threads = 2;
  return o;
}

// One point that ten views see, with one keypoint at its projection in the first `detected`,
// mapped at th_v 7.
MapBuildResult OnePointDetectedIn(int detected) {
  const Reconstruction rec = Scene(10, {{0, 0, 5}});
  FakeFeatures f;
  for (int j = 0; j < detected; ++j) {
    f.Add("view" + std::to_string(j) + ".png", 100.0f, 50.0f, Descriptor(10));
  }
  return BuildKeypointMap(rec, f.Source(), kInfo, Options(7));
}

TEST(BuilderTest, SeenWithOneKeypointInEightImagesIsKeptAtThV7) {
  const MapBuildResult r = OnePointDetectedIn(8);
  ASSERT_EQ(r.map.size(), 1u);
  EXPECT_EQ(r.map.num_visible[0], 10);  // n_i1: all ten views see it
  EXPECT_EQ(r.map.num_detected[0], 8);  // n_i2
  EXPECT_EQ(r.map.observation_offsets.back(), 8u);
  EXPECT_EQ(r.map.points_in, 1u);
}

TEST(BuilderTest, SeenWithOneKeypointInSevenImagesIsNotKeptAtThV7) {
  const MapBuildResult r = OnePointDetectedIn(7);
  EXPECT_EQ(r.map.size(), 0u);
  EXPECT_EQ(r.map.points_in, 1u);
  EXPECT_EQ(r.statistics.num_visible, std::vector<std::uint16_t>{10});
}

TEST(BuilderTest, TwoKeypointsWithinThDRejectTheCorrespondence) {
  const Reconstruction rec = Scene(3, {{0, 0, 5}});
  FakeFeatures f;
  for (int j = 0; j < 3; ++j) {
    const std::string name = "view" + std::to_string(j) + ".png";
    f.Add(name, 99.5f, 49.5f, Descriptor(10));
    f.Add(name, 102.0f, 49.5f, Descriptor(20));  // 2.5 px away: inside th_d = 5
  }
  EXPECT_EQ(BuildKeypointMap(rec, f.Source(), kInfo, Options(0)).map.size(), 0u);
  // With th_d = 2 only the first one is near: accepted.
  const MapBuildResult narrow = BuildKeypointMap(rec, f.Source(), kInfo, Options(0, 2));
  ASSERT_EQ(narrow.map.size(), 1u);
  EXPECT_EQ(narrow.map.num_detected[0], 3);
}

TEST(BuilderTest, AKeypointFartherThanThDIsNoCorrespondence) {
  const Reconstruction rec = Scene(2, {{0, 0, 5}});
  FakeFeatures f;
  f.Add("view0.png", 99.5f + 5.0f, 49.5f, Descriptor(10));  // exactly th_d: not "< th_d"
  f.Add("view1.png", 99.5f + 4.9f, 49.5f, Descriptor(10));
  const MapBuildResult r = BuildKeypointMap(rec, f.Source(), kInfo, Options(0));
  ASSERT_EQ(r.map.size(), 1u);
  EXPECT_EQ(r.map.num_detected[0], 1);
}

TEST(BuilderTest, OrientationDuplicatesCountOnceUnlessTheRuleIsLiteral) {
  const Reconstruction rec = Scene(3, {{0, 0, 5}});
  FakeFeatures f;
  for (int j = 0; j < 3; ++j) {
    const std::string name = "view" + std::to_string(j) + ".png";
    f.Add(name, 99.5f, 49.5f, Descriptor(10), 0);
    f.Add(name, 99.5f, 49.5f, Descriptor(200), 90);  // same position, another orientation
  }
  MapBuilderOptions merge = Options(0);
  ASSERT_EQ(BuildKeypointMap(rec, f.Source(), kInfo, merge).map.size(), 1u);
  MapBuilderOptions literal = Options(0);
  literal.duplicates = DuplicateRule::kLiteral;
  EXPECT_EQ(BuildKeypointMap(rec, f.Source(), kInfo, literal).map.size(), 0u);
}

TEST(BuilderTest, DuplicatesContributeTheDescriptorThatAgreesWithTheOtherViews) {
  const Reconstruction rec = Scene(3, {{0, 0, 5}});
  FakeFeatures f;
  f.Add("view0.png", 99.5f, 49.5f, Descriptor(10));
  f.Add("view1.png", 99.5f, 49.5f, Descriptor(14));
  f.Add("view2.png", 99.5f, 49.5f, Descriptor(200), 90);  // duplicate pair in view 2
  f.Add("view2.png", 99.5f, 49.5f, Descriptor(12), 10);
  const MapBuildResult r = BuildKeypointMap(rec, f.Source(), kInfo, Options(0));
  ASSERT_EQ(r.map.size(), 1u);
  // Mean of 10, 14 and 12 (not 200).
  EXPECT_THAT(r.map.descriptors, ::testing::Each(12));
  EXPECT_FLOAT_EQ(r.map.observations[2].orientation, 10.0f);
}

TEST(BuilderTest, BackFacingAndOutOfImageProjectionsDoNotCount) {
  // Point 0 in view; point 1 behind the camera; point 2 projects outside; point 3 faces away.
  Reconstruction rec = Scene(2, {{0, 0, 5}, {0, 0, -5}, {20, 0, 5}, {0.1, 0, 5}});
  rec.normals[3] = Eigen::Vector3d(0, 0, 1);  // points away from the camera
  FakeFeatures f;
  for (int j = 0; j < 2; ++j) {
    const std::string name = "view" + std::to_string(j) + ".png";
    f.Add(name, 99.5f, 49.5f, Descriptor(1));
    f.Add(name, 99.5f + 2.0f, 49.5f, Descriptor(2));  // where point 3 projects
  }
  MapBuilderOptions o = Options(0, 1.5);
  o.collect_report = true;
  const MapBuildResult r = BuildKeypointMap(rec, f.Source(), kInfo, o);
  EXPECT_EQ(r.statistics.num_visible, (std::vector<std::uint16_t>{2, 0, 0, 0}));
  ASSERT_EQ(r.map.size(), 1u);
  EXPECT_EQ(r.map.positions[0], Eigen::Vector3d(0, 0, 5));
  // Without culling, point 3 counts too.
  o.back_face_culling = false;
  EXPECT_EQ(BuildKeypointMap(rec, f.Source(), kInfo, o).map.size(), 2u);
}

TEST(BuilderTest, EquationOneCullsBeyondTheViewAngle) {
  // The normal is tilted from the direction to the camera by 59 and by 61 degrees.
  auto visible = [](double tilt_deg) {
    Reconstruction rec = Scene(1, {{0, 0, 5}});
    const double t = tilt_deg * M_PI / 180;
    rec.normals[0] = Eigen::Vector3d(std::sin(t), 0, -std::cos(t));
    MapBuilderOptions o = Options(0);
    const ViewMatch m =
        MatchPointsToView({rec.points[0].xyz}, rec.normals, TestCamera(), {}, {}, o);
    return m.visible[0] == 1;
  };
  EXPECT_TRUE(visible(59));
  EXPECT_FALSE(visible(61));
}

TEST(BuilderTest, EquationTwoIsTheMeanOfTheTwoDDescriptors) {
  const Reconstruction rec = Scene(3, {{0, 0, 5}});
  FakeFeatures f;
  std::vector<std::uint8_t> a(kDescriptorSize), b(kDescriptorSize), c(kDescriptorSize);
  for (int d = 0; d < kDescriptorSize; ++d) {
    a[d] = static_cast<std::uint8_t>(d);
    b[d] = static_cast<std::uint8_t>(2 * d % 256);
    c[d] = 7;
  }
  f.Add("view0.png", 99.5f, 49.5f, a);
  f.Add("view1.png", 99.5f, 49.5f, b);
  f.Add("view2.png", 99.5f, 49.5f, c);
  const MapBuildResult r = BuildKeypointMap(rec, f.Source(), kInfo, Options(0));
  ASSERT_EQ(r.map.size(), 1u);
  for (int d = 0; d < kDescriptorSize; ++d) {
    const double mean = (a[d] + b[d] + c[d]) / 3.0;
    EXPECT_NEAR(r.map.descriptors[d], mean, 0.5) << d;
  }
}

TEST(BuilderTest, AggregationsOtherThanTheMean) {
  std::vector<std::uint8_t> rows;
  for (std::uint8_t v : {std::uint8_t{10}, std::uint8_t{20}, std::uint8_t{90}}) {
    const auto d = Descriptor(v);
    rows.insert(rows.end(), d.begin(), d.end());
  }
  EXPECT_THAT(AggregateDescriptors(rows, DescriptorAggregation::kMean), ::testing::Each(40));
  EXPECT_THAT(AggregateDescriptors(rows, DescriptorAggregation::kMedoid), ::testing::Each(20));
  EXPECT_EQ(AggregateDescriptors(rows, DescriptorAggregation::kAll), rows);
  // Renormalised: all bins equal, norm 512 -> 512 / sqrt(128) = 45.25 each.
  EXPECT_THAT(AggregateDescriptors(rows, DescriptorAggregation::kRenormalizedMean),
              ::testing::Each(45));
}

TEST(BuilderTest, MinimumDetectionRatioRelativeToVisibility) {
  const Reconstruction rec = Scene(10, {{0, 0, 5}});
  FakeFeatures f;
  for (int j = 0; j < 4; ++j)
    f.Add("view" + std::to_string(j) + ".png", 99.5f, 49.5f, Descriptor(1));
  MapBuilderOptions o = Options(2);
  o.min_detection_ratio = 0.5;  // 4 of 10 views is below half
  EXPECT_EQ(BuildKeypointMap(rec, f.Source(), kInfo, o).map.size(), 0u);
  o.min_detection_ratio = 0.4;
  EXPECT_EQ(BuildKeypointMap(rec, f.Source(), kInfo, o).map.size(), 1u);
}

TEST(BuilderTest, ExcludedImagesLeaveTrainingAndTracks) {
  Reconstruction rec = Scene(4, {{0, 0, 5}, {0.5, 0, 5}});
  // Point 0 was triangulated from views 0 and 1; point 1 from views 0 and 3.
  rec.points[0].track = {{1, 0}, {2, 0}};
  rec.points[1].track = {{1, 1}, {4, 0}};
  FakeFeatures f;
  for (int j = 0; j < 4; ++j)
    f.Add("view" + std::to_string(j) + ".png", 99.5f, 49.5f, Descriptor(1));
  MapBuilderOptions o = Options(0);
  o.exclude_images = {"view3.png"};
  const MapBuildResult r = BuildKeypointMap(rec, f.Source(), kInfo, o);
  EXPECT_EQ(r.map.images.size(), 3u);
  EXPECT_EQ(r.map.points_in, 1u);  // point 1 lost its second observation
  ASSERT_EQ(r.map.size(), 1u);
  EXPECT_EQ(r.map.num_detected[0], 3);
  o.exclude_images = {"nope.png"};
  EXPECT_THROW(BuildKeypointMap(rec, f.Source(), kInfo, o), InputError);
}

TEST(BuilderTest, ReportCountsEachRadius) {
  const Reconstruction rec = Scene(2, {{0, 0, 5}});
  FakeFeatures f;
  for (int j = 0; j < 2; ++j)
    f.Add("view" + std::to_string(j) + ".png", 99.5f + 2.0f, 49.5f, Descriptor(1));
  MapBuilderOptions o = Options(0);
  o.collect_report = true;
  o.report_radii = {5, 3, 1};
  const BuildStatistics s = BuildKeypointMap(rec, f.Source(), kInfo, o).statistics;
  ASSERT_EQ(s.num_detected_by_radius.size(), 3u);
  EXPECT_EQ(s.num_detected_by_radius[0][0], 2);
  EXPECT_EQ(s.num_detected_by_radius[1][0], 2);
  EXPECT_EQ(s.num_detected_by_radius[2][0], 0);  // 2 px away is outside 1 px
  EXPECT_EQ(s.projected_per_image, (std::vector<std::uint32_t>{1, 1}));
  EXPECT_EQ(s.detected_low_per_image[0], (std::vector<std::uint32_t>{1, 1}));
}

// Scene() with tracks: each point observed in every view, its 2D point `offset_px` below the
// exact projection, so that the model reprojects with exactly that error.
Reconstruction SceneWithTracks(int num_images, std::vector<Eigen::Vector3d> points,
                               double offset_px) {
  Reconstruction rec = Scene(num_images, points);
  for (auto& [id, image] : rec.images) {
    for (std::size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector2d exact = rec.cameras[1].ImageFromCam(points[i]);
      image.points2d.push_back(
          {exact + Eigen::Vector2d(0, offset_px), static_cast<std::int64_t>(i + 1)});
      rec.points[i].track.push_back({id, static_cast<std::uint32_t>(i)});
    }
  }
  return rec;
}

TEST(BuilderTest, ThDFollowsTheModelsReprojectionError) {
  MapBuilderOptions o;
  ModelStatistics model;
  EXPECT_EQ(MatchRadiusFor(o, model), o.th_d);  // nothing measured: as given
  model.observations = 100;
  model.reprojection_median_px = 0.3;  // bundle-adjusted stills: the floor
  EXPECT_EQ(MatchRadiusFor(o, model), 1.5);
  model.reprojection_median_px = 1.2;  // triangulated from given poses
  EXPECT_NEAR(MatchRadiusFor(o, model), 3.6, 1e-12);
  model.reprojection_median_px = 10;  // hopeless: capped
  EXPECT_EQ(MatchRadiusFor(o, model), o.th_d_max);
  o.th_d_from_model = false;  // --th-d given
  EXPECT_EQ(MatchRadiusFor(o, model), 1.5);
}

// A model whose points reproject 1 px off: with a fixed 1.5 px the keypoints found 2.5 px away
// are missed, and the build warns; following the model (3 px) it keeps them, and the map records
// the error level of its keypoints against their observations.
TEST(BuilderTest, AnInaccurateModelWidensTheRadiusOrIsWarnedAbout) {
  const Reconstruction rec = SceneWithTracks(3, {{0, 0, 5}, {0.5, 0, 5}}, 1.0);
  FakeFeatures f;
  for (int j = 0; j < 3; ++j) {
    f.Add("view" + std::to_string(j) + ".png", 99.5f, 49.5f + 2.5f, Descriptor(1));
    f.Add("view" + std::to_string(j) + ".png", 109.5f, 49.5f + 2.5f, Descriptor(2));
  }
  MapBuilderOptions o = Options(1, 1.5);
  o.th_d_from_model = true;
  const MapBuildResult adaptive = BuildKeypointMap(rec, f.Source(), kInfo, o);
  EXPECT_NEAR(adaptive.statistics.model.reprojection_median_px, 1.0, 1e-6);
  EXPECT_NEAR(adaptive.statistics.th_d, 3.0, 1e-6);
  EXPECT_EQ(adaptive.map.size(), 2u);
  EXPECT_NEAR(adaptive.map.observation_rms_px, 2.5, 1e-5);
  EXPECT_NEAR(ObservationRmsError(adaptive.map), 2.5, 1e-5);
  EXPECT_THAT(adaptive.map.settings_json, ::testing::HasSubstr("\"reprojection_median_px\":1"));
  EXPECT_TRUE(BuildWarnings(adaptive.statistics, adaptive.map.size()).empty());

  o.th_d_from_model = false;
  const MapBuildResult fixed = BuildKeypointMap(rec, f.Source(), kInfo, o);
  EXPECT_EQ(fixed.statistics.th_d, 1.5);
  EXPECT_EQ(fixed.map.size(), 0u);
  const std::vector<std::string> warnings = BuildWarnings(fixed.statistics, fixed.map.size());
  ASSERT_EQ(warnings.size(), 1u);  // 0 of 2 kept; the model's 1 px is within 1.5 px
  EXPECT_THAT(warnings[0], ::testing::HasSubstr("only 0 of 2 points"));
  EXPECT_THAT(warnings[0], ::testing::HasSubstr("median error of 1.00 px"));

  o.th_d = 0.8;  // below the model's own error: a second warning says so
  const MapBuildResult tight = BuildKeypointMap(rec, f.Source(), kInfo, o);
  EXPECT_EQ(BuildWarnings(tight.statistics, tight.map.size()).size(), 2u);
}

TEST(BuilderTest, OptionsAreChecked) {
  MapBuilderOptions o;
  o.th_d = -1;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.max_view_angle_deg = 0;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.min_detection_ratio = 2;
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.th_d_max = 1;  // below th_d
  EXPECT_THROW(o.Check(), InputError);
  o = {};
  o.th_d_error_factor = 0;
  EXPECT_THROW(o.Check(), InputError);
  const MapBuilderOptions paper = MapBuilderOptions::Paper();
  EXPECT_EQ(paper.th_d, 5);
  EXPECT_FALSE(paper.th_d_from_model);
  EXPECT_EQ(paper.th_v, 7);
  EXPECT_EQ(paper.duplicates, DuplicateRule::kLiteral);
}

}  // namespace
}  // namespace sextant
