// The calibration module: board specs, detection in the pixel convention, view selection,
// calibrateCamera on exact corners (and that a broken corner order is caught), the writers and
// the frame reader's errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "intrinsics_match.h"
#include "sextant/calibration/board.h"
#include "sextant/calibration/calibrate.h"
#include "sextant/calibration/frames.h"
#include "sextant/calibration/writers.h"
#include "sextant/core/error.h"
#include "sextant/core/intrinsics.h"
#include "sextant/synth/board.h"
#include "sextant/synth/random.h"
#include "sextant/testing/data.h"
#include "sextant/testing/errors.h"

namespace sextant::calibration {
namespace {

using ::testing::HasSubstr;

Camera TrueCamera() {
  return {.model = CameraModel::kOpenCV,
          .width = 640,
          .height = 480,
          .fx = 520,
          .fy = 522,
          .cx = 327.5,
          .cy = 236,
          .k1 = -0.12,
          .k2 = 0.05,
          .p1 = 0.001,
          .p2 = -0.0008};
}

using testing::InputErrorOf;

// Views of the board whose corners are the exact projections through `camera` (plus 0.05 px
// of noise), from the synthetic board's poses: no rendering, no detector.
std::vector<BoardView> ProjectedViews(const BoardSpec& board, const Camera& camera, int count) {
  synth::BoardViewsOptions o;
  o.camera = camera;
  o.sheet = DrawBoardSheet(board, 10);
  o.texel = board.square / 10;
  o.views = count;
  const std::vector<Rigid3> poses = synth::BoardViewPoses(o);
  const std::vector<cv::Point3f> positions = board.CornerPositions();
  synth::Rng noise(7);
  std::vector<BoardView> views;
  for (std::size_t v = 0; v < poses.size(); ++v) {
    BoardView view;
    view.name = fmt::format("view {}", v);
    view.sharpness = 100;
    for (std::size_t id = 0; id < positions.size(); ++id) {
      // The sheet's first row lies towards world +y (synth/board.h), its centre at the origin.
      const Eigen::Vector3d world(positions[id].x - (board.cols - 1) * board.square / 2,
                                  -(positions[id].y - (board.rows - 1) * board.square / 2), 0.003);
      const Eigen::Vector2d px = camera.ImageFromCam(poses[v] * world);
      view.corners.pixels.emplace_back(static_cast<float>(px.x() + 0.05 * noise.Normal()),
                                       static_cast<float>(px.y() + 0.05 * noise.Normal()));
      view.corners.ids.push_back(static_cast<int>(id));
    }
    views.push_back(std::move(view));
  }
  return views;
}

TEST(BoardSpecTest, ParsesAndRoundTrips) {
  const BoardSpec chess = ParseBoardSpec("chessboard:9x6:0.025");
  EXPECT_EQ(chess.kind, BoardKind::kChessboard);
  EXPECT_EQ(chess.cols, 9);
  EXPECT_EQ(chess.rows, 6);
  EXPECT_DOUBLE_EQ(chess.square, 0.025);
  EXPECT_EQ(chess.ToString(), "chessboard:9x6:0.025");
  EXPECT_EQ(chess.CornerPositions().size(), 54u);
  const BoardSpec charuco = ParseBoardSpec("charuco:7x5:0.04:0.03");
  EXPECT_EQ(charuco.kind, BoardKind::kCharuco);
  EXPECT_EQ(charuco.dictionary, "DICT_4X4_50");
  EXPECT_EQ(charuco.CornerPositions().size(), 24u);  // (7-1) x (5-1) inner corners
  EXPECT_EQ(ParseBoardSpec(charuco.ToString()).ToString(), charuco.ToString());
}

TEST(BoardSpecTest, BadSpecsNameTheBoardAndTheProblem) {
  for (auto [text, problem] :
       {std::pair{"", "kind must be"},
        {"chess:9x6:0.025", "kind must be"},
        {"chessboard:9x6", "3 fields"},
        {"chessboard:9x6:0.025:1", "3 fields"},
        {"chessboard:9*6:0.025", "is not COLSxROWS"},
        {"chessboard:x6:0.025", "is not COLSxROWS"},
        {"chessboard:1x6:0.025", "in [2, 100]"},
        {"chessboard:9x6:0", "square side"},
        {"chessboard:9x6:25mm", "square side"},
        {"chessboard:9x6:-1", "square side"},
        {"charuco:7x5:0.04", "4 or 5 fields"},
        {"charuco:7x5:0.04:0.05", "marker side"},
        {"charuco:7x5:0.04:0.03:DICT_9X9_1", "unknown dictionary"},
        {"charuco:20x20:0.04:0.03:DICT_4X4_50", "fewer than the 200 markers"}}) {
    const std::string message = InputErrorOf([&] { ParseBoardSpec(text); });
    EXPECT_THAT(message, HasSubstr(fmt::format("board '{}'", text))) << text;
    EXPECT_THAT(message, HasSubstr(problem)) << text;
  }
}

TEST(OptionsTest, CheckNamesTheField) {
  CalibrationOptions o;
  EXPECT_NO_THROW(o.Check());
  o.step = 0;
  EXPECT_THAT(InputErrorOf([&] { o.Check(); }), HasSubstr("step"));
  o = {};
  o.min_views = 50;  // above max_frames
  EXPECT_THAT(InputErrorOf([&] { o.Check(); }), HasSubstr("max_frames"));
  o = {};
  o.min_relative_sharpness = 2;
  EXPECT_THAT(InputErrorOf([&] { o.Check(); }), HasSubstr("min_relative_sharpness"));
}

// The sheet itself, flat and undistorted: its corners are found where the squares meet, in
// OpenCV's convention (the centre of the top-left pixel is (0, 0)), which is Sextant's.
TEST(DetectBoardTest, FindsTheSheetsCornersInThePixelConvention) {
  constexpr int kPixels = 20;
  for (const char* text : {"chessboard:9x6:0.025", "charuco:7x5:0.04:0.03"}) {
    const BoardSpec board = ParseBoardSpec(text);
    const cv::Mat sheet = DrawBoardSheet(board, kPixels);
    BoardCorners corners;
    ASSERT_TRUE(DetectBoard(board, sheet, &corners)) << text;
    const std::vector<cv::Point3f> positions = board.CornerPositions();
    ASSERT_EQ(corners.ids.size(), positions.size()) << text;
    // A chessboard's numbering may start at either end (it is symmetric under a half turn).
    double forward = 0, reversed = 0;
    const double offset = board.kind == BoardKind::kChessboard ? 2 * kPixels : kPixels;
    for (std::size_t i = 0; i < corners.ids.size(); ++i) {
      const auto expected = [&](std::size_t id) {
        return cv::Point2d(offset + positions[id].x / board.square * kPixels - 0.5,
                           offset + positions[id].y / board.square * kPixels - 0.5);
      };
      const cv::Point2d found = corners.pixels[i];
      const auto id = static_cast<std::size_t>(corners.ids[i]);
      forward = std::max(forward, cv::norm(found - expected(id)));
      reversed = std::max(reversed, cv::norm(found - expected(positions.size() - 1 - id)));
    }
    if (board.kind == BoardKind::kChessboard) {
      EXPECT_LT(std::min(forward, reversed), 0.1) << text;
    } else {
      // interpolateCornersCharuco's refinement is up to ~0.75 px off on this binary, unblurred
      // sheet (the nearby marker edges); on rendered, anti-aliased views it is far better.
      EXPECT_LT(forward, 1.0) << text;
    }
  }
  BoardCorners none;
  EXPECT_FALSE(DetectBoard(ParseBoardSpec("chessboard:8x6:0.025"),
                           DrawBoardSheet(ParseBoardSpec("chessboard:9x6:0.025"), kPixels), &none));
}

TEST(CalibrateViewsTest, RecoversTheCameraFromExactCorners) {
  const BoardSpec board = ParseBoardSpec("chessboard:9x6:0.025");
  const Camera truth = TrueCamera();
  CalibrationReport report;
  CalibrateViews(board, ProjectedViews(board, truth, 20), {640, 480}, LensModel::kAuto, &report);
  EXPECT_TRUE(testing::IntrinsicsMatch(truth, report.camera));
  EXPECT_LT(std::abs(report.camera.fx - truth.fx), 0.5);
  EXPECT_LT(std::abs(report.camera.k1 - truth.k1), 0.002);
  EXPECT_LT(report.rms_px, 0.1);
  EXPECT_GT(report.std_dev.at("fx"), 0);
  EXPECT_LT(report.std_dev.at("fx"), 2);
  EXPECT_EQ(report.views.size(), 20u);
  EXPECT_EQ(report.model, LensModel::kPinhole4);  // the truth's model: no k3, no fisheye
  EXPECT_EQ(report.camera.model, CameraModel::kOpenCV);
  EXPECT_EQ(report.fits.size(), 4u);
}

// The auto rule finds each lens's model family from the corners alone: an undistorted pinhole
// (which a fisheye model fits as well), a k3 lens (TUM's Kinect), a rational wide lens and a
// 190-degree fisheye; the chosen camera maps rays as the truth does.
TEST(CalibrateViewsTest, AutoChoosesEachLensModel) {
  const BoardSpec board = ParseBoardSpec("chessboard:9x6:0.025");
  for (auto [intrinsics, width, height, expected] :
       {std::tuple{"525,525,319.5,239.5", 640, 480, LensModel::kPinhole4},
        {"517.3,516.5,318.6,255.3,0.2624,-0.9531,-0.0054,0.0026,1.1633", 640, 480,
         LensModel::kPinhole5},
        {"532,532,479.5,359.5,0.1,0.002,0.001,-0.0005,0,0.5,0.01,0", 960, 720,
         LensModel::kRational},
        {"fisheye:360,360,639.5,479.5,-0.01,0.002,0,0", 1280, 960, LensModel::kFisheye}}) {
    SCOPED_TRACE(intrinsics);
    Camera truth = ParseIntrinsics(intrinsics);
    truth.width = width;
    truth.height = height;
    CalibrationReport report;
    CalibrateViews(board, ProjectedViews(board, truth, 20), {width, height}, LensModel::kAuto,
                   &report);
    EXPECT_EQ(LensModelName(report.model), LensModelName(expected)) << report.choice;
    EXPECT_LT(report.rms_px, 0.1);
    // Within a 10 % border; the fisheye's frame corners there are 102 degrees off its axis,
    // beyond its 190-degree field where no board can be: a 20 % border for it.
    const double border = truth.IsFisheye() ? 0.2 : 0.1;
    EXPECT_LT(testing::MaxMappingErrorPx(truth, report.camera, border), 1.0);
    // A pinhole's fits are all alike; k3 matters beyond the boards mostly.
    if (expected == LensModel::kPinhole4 || expected == LensModel::kPinhole5) continue;
    // Asked for, a pinhole too simple for the wide lenses shows in its error.
    CalibrationReport simple;
    CalibrateViews(board, ProjectedViews(board, truth, 20), {width, height}, LensModel::kPinhole4,
                   &simple);
    EXPECT_GT(simple.rms_px, 2 * report.rms_px);
  }
}

// The standard deviations (Sextant's model, poses marginalised) agree with OpenCV's own.
TEST(CalibrateViewsTest, StandardDeviationsAgreeWithOpenCvs) {
  const BoardSpec board = ParseBoardSpec("chessboard:9x6:0.025");
  const std::vector<BoardView> views = ProjectedViews(board, TrueCamera(), 20);
  const LensFit fit = FitLens(LensModel::kPinhole4, board, views, {640, 480});
  ASSERT_TRUE(fit.ok) << fit.failure;
  std::vector<std::vector<cv::Point3f>> objects;
  std::vector<std::vector<cv::Point2f>> images;
  for (const BoardView& v : views) {
    std::vector<cv::Point3f> points;
    for (int id : v.corners.ids)
      points.push_back(board.CornerPositions()[static_cast<std::size_t>(id)]);
    objects.push_back(points);
    images.push_back(v.corners.pixels);
  }
  cv::Mat k, d, std_intrinsics, std_extrinsics, per_view;
  std::vector<cv::Mat> rvecs, tvecs;
  cv::calibrateCamera(objects, images, {640, 480}, k, d, rvecs, tvecs, std_intrinsics,
                      std_extrinsics, per_view, cv::CALIB_FIX_K3);
  // OpenCV scales its covariance by RSS / (points - terms), counting a corner once; Sextant by
  // RSS / (coordinates - terms), each corner's two residuals. Otherwise they must agree.
  const double points = 20 * 54, terms = 8 + 6 * 20;
  const double convention = std::sqrt((points - terms) / (2 * points - terms));
  const char* names[] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"};
  for (int i = 0; i < 8; ++i) {
    const double theirs = convention * std_intrinsics.at<double>(i);
    EXPECT_NEAR(fit.std_dev.at(names[i]), theirs, 0.05 * theirs) << names[i];
  }
}

// The square side scales the board's poses, not the intrinsics: a wrong one cannot be seen.
TEST(CalibrateViewsTest, TheSquareSideDoesNotChangeTheIntrinsics) {
  const Camera truth = TrueCamera();
  const BoardSpec board = ParseBoardSpec("chessboard:9x6:0.025");
  CalibrationReport wrong;
  CalibrateViews(ParseBoardSpec("chessboard:9x6:0.05"), ProjectedViews(board, truth, 20),
                 {640, 480}, LensModel::kPinhole4, &wrong);
  EXPECT_TRUE(testing::IntrinsicsMatch(truth, wrong.camera));
}

// The check of the end-to-end tests must fail when the corners are numbered wrongly.
TEST(CalibrateViewsTest, ACorruptedCornerOrderIsCaught) {
  const BoardSpec board = ParseBoardSpec("chessboard:9x6:0.025");
  const Camera truth = TrueCamera();
  std::vector<BoardView> views = ProjectedViews(board, truth, 20);
  for (BoardView& v : views) std::swap(v.corners.ids[0], v.corners.ids[10]);
  CalibrationReport report;
  CalibrateViews(board, views, {640, 480}, LensModel::kPinhole4, &report);
  EXPECT_GT(report.rms_px, 0.3);
  EXPECT_FALSE(testing::IntrinsicsMatch(truth, report.camera));
}

TEST(SelectViewsTest, DropsBlurredAndDuplicateViewsAndCoversTheImage) {
  const BoardSpec board = ParseBoardSpec("chessboard:9x6:0.025");
  std::vector<BoardView> views = ProjectedViews(board, TrueCamera(), 30);
  BoardView duplicate = views[3];
  for (cv::Point2f& p : duplicate.corners.pixels) p += cv::Point2f(2, -1);
  duplicate.sharpness = 90;  // the original is the sharper: it stays
  duplicate.name = "duplicate";
  views.push_back(duplicate);
  views[5].sharpness = 10;  // under 0.3 x the median
  CalibrationOptions o;
  o.min_views = 3;
  o.max_frames = 10;
  SelectionCounts counts;
  const std::vector<std::size_t> kept = SelectViews(views, {640, 480}, o, &counts);
  EXPECT_EQ(counts.blurred, 1u);
  EXPECT_EQ(counts.duplicate, 1u);
  EXPECT_EQ(counts.over_cap, 19u);
  ASSERT_EQ(kept.size(), 10u);
  EXPECT_EQ(std::count(kept.begin(), kept.end(), 5u), 0);
  EXPECT_EQ(std::count(kept.begin(), kept.end(), views.size() - 1), 0);
  std::vector<BoardView> chosen, first;
  for (std::size_t i : kept) chosen.push_back(views[i]);
  for (std::size_t i = 0; i < 10; ++i) first.push_back(views[i]);
  EXPECT_GT(CoverageFraction(chosen, {640, 480}), CoverageFraction(first, {640, 480}));
}

TEST(WritersTest, TheFormsSextantTakes) {
  CalibrationReport report;
  report.board = ParseBoardSpec("chessboard:9x6:0.025");
  report.camera = TrueCamera();
  report.rms_px = 0.12;
  report.views.push_back({"a.png", 0.1, 50, 54});
  EXPECT_EQ(FormatIntrinsics(report.camera), "520,522,327.5,236,-0.12,0.05,0.001,-0.0008");
  const std::string yaml = IntrinsicsYaml(report);
  EXPECT_THAT(yaml, HasSubstr("\nintrinsics:\n  model: OPENCV\n  fx: 520\n  fy: 522\n  cx: 327.5\n"
                              "  cy: 236\n  k1: -0.12\n  k2: 0.05\n  p1: 0.001\n  p2: -0.0008\n"));
  // A fisheye's section names its model and its terms, and reads back as sextantd reads it.
  CalibrationReport fisheye = report;
  fisheye.camera = ParseIntrinsics("fisheye:360,361,639.5,479.5,-0.01,0.002,0.0003,-0.0001");
  fisheye.camera.width = 1280;
  fisheye.camera.height = 960;
  fisheye.model = LensModel::kFisheye;
  EXPECT_THAT(IntrinsicsYaml(fisheye),
              HasSubstr("\nintrinsics:\n  model: OPENCV_FISHEYE\n  fx: 360\n  fy: 361\n  cx: "
                        "639.5\n  cy: 479.5\n  k1: -0.01\n  k2: 0.002\n  k3: 0.0003\n"
                        "  k4: -0.0001\n"));
  const nlohmann::json j = nlohmann::json::parse(ReportJson(report));
  EXPECT_EQ(j["image_size"]["width"], 640);
  EXPECT_EQ(j["intrinsics"]["cy"], 236.0);
  EXPECT_EQ(j["views"][0]["name"], "a.png");
  EXPECT_EQ(j["frames"]["kept"], 1);
  testing::ScratchDir dir;
  WriteCalibration(report, dir / "out");
  for (const char* name : {"intrinsics.yaml", "intrinsics.txt", "calibration.json"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "out" / name)) << name;
  }
}

TEST(FrameReaderTest, BadInputsNameThePath) {
  testing::ScratchDir dir;
  EXPECT_THAT(InputErrorOf([&] { FrameReader::Open(dir / "missing", 1); }),
              HasSubstr("missing: no such file or folder"));
  std::filesystem::create_directories(dir / "empty");
  EXPECT_THAT(InputErrorOf([&] { FrameReader::Open(dir / "empty", 1); }),
              HasSubstr("the folder has no images"));
  testing::WriteText(dir / "video.mp4", "not a video at all");
  EXPECT_THAT(InputErrorOf([&] { FrameReader::Open(dir / "video.mp4", 1); }),
              HasSubstr("video.mp4: cannot open as a video"));
  cv::imwrite((dir / "one.png").string(), cv::Mat(8, 8, CV_8UC1, cv::Scalar(0)));
  EXPECT_THAT(InputErrorOf([&] { FrameReader::Open(dir / "one.png", 1); }),
              HasSubstr("one image cannot calibrate"));
}

TEST(FrameReaderTest, FoldersAreSampledEveryStepInNameOrder) {
  testing::ScratchDir dir;
  for (int i = 0; i < 7; ++i) {
    cv::imwrite((dir / fmt::format("f{}.png", i)).string(), cv::Mat(8, 8, CV_8UC1, cv::Scalar(i)));
  }
  testing::WriteText(dir / "f9.png", "broken");
  const auto reader = FrameReader::Open(dir.path(), 3);
  EXPECT_EQ(reader->expected_frames(), 3u);  // f0 f3 f6 of the 8 files: the broken f9 is not read
  cv::Mat gray;
  std::string name;
  std::vector<int> values;
  FrameStatus status;
  while ((status = reader->Read(&gray, &name)) != FrameStatus::kEnd) {
    if (status == FrameStatus::kFrame) values.push_back(gray.at<std::uint8_t>(0, 0));
  }
  EXPECT_EQ(values, (std::vector<int>{0, 3, 6}));
}

}  // namespace
}  // namespace sextant::calibration
