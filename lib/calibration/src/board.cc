#include "sextant/calibration/board.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string_view>

#include "sextant/core/error.h"

namespace sextant::calibration {
namespace {

// OpenCV's predefined dictionaries, in the order of cv::aruco::PREDEFINED_DICTIONARY_NAME.
constexpr std::array<std::string_view, 17> kDictionaries = {
    "DICT_4X4_50",   "DICT_4X4_100",       "DICT_4X4_250",  "DICT_4X4_1000", "DICT_5X5_50",
    "DICT_5X5_100",  "DICT_5X5_250",       "DICT_5X5_1000", "DICT_6X6_50",   "DICT_6X6_100",
    "DICT_6X6_250",  "DICT_6X6_1000",      "DICT_7X7_50",   "DICT_7X7_100",  "DICT_7X7_250",
    "DICT_7X7_1000", "DICT_ARUCO_ORIGINAL"};
constexpr std::array<int, 17> kDictionarySizes = {50,  100, 250,  1000, 50,  100, 250,  1000, 50,
                                                  100, 250, 1000, 50,   100, 250, 1000, 1024};
// A ChArUco view with fewer corners says little about the intrinsics.
constexpr int kMinCharucoCorners = 6;

int DictionaryIndex(const std::string& name) {
  const auto it = std::find(kDictionaries.begin(), kDictionaries.end(), name);
  return it == kDictionaries.end() ? -1 : static_cast<int>(it - kDictionaries.begin());
}

cv::Ptr<cv::aruco::CharucoBoard> MakeCharuco(const BoardSpec& board) {
  return cv::aruco::CharucoBoard::create(
      board.cols, board.rows, static_cast<float>(board.square), static_cast<float>(board.marker),
      cv::aruco::getPredefinedDictionary(DictionaryIndex(board.dictionary)));
}

std::vector<std::string> Split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::stringstream s(text);
  std::string part;
  while (std::getline(s, part, separator)) parts.push_back(part);
  if (!text.empty() && text.back() == separator) parts.emplace_back();
  return parts;
}

bool ParseNumber(const std::string& text, double* value) {
  std::size_t used = 0;
  try {
    *value = std::stod(text, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == text.size() && std::isfinite(*value);
}

bool ParseCount(const std::string& text, int* value) {
  if (text.empty() || text.size() > 4 ||
      !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return false;
  }
  *value = std::stoi(text);
  return true;
}

// The window of cornerSubPix: under half the spacing of neighbouring corners, so that it never
// reaches the next corner.
cv::Size SubPixWindow(const std::vector<cv::Point2f>& corners, int cols) {
  double spacing = 1e9;
  for (std::size_t i = 0; i + 1 < corners.size(); ++i) {
    if ((i + 1) % static_cast<std::size_t>(cols) == 0) continue;
    spacing = std::min(spacing, static_cast<double>(cv::norm(corners[i + 1] - corners[i])));
  }
  const int half = std::clamp(static_cast<int>(spacing * 0.4), 2, 11);
  return {half, half};
}

}  // namespace

std::string BoardSpec::ToString() const {
  if (kind == BoardKind::kChessboard) return fmt::format("chessboard:{}x{}:{}", cols, rows, square);
  return fmt::format("charuco:{}x{}:{}:{}:{}", cols, rows, square, marker, dictionary);
}

std::vector<cv::Point3f> BoardSpec::CornerPositions() const {
  if (kind == BoardKind::kCharuco) return MakeCharuco(*this)->chessboardCorners;
  std::vector<cv::Point3f> positions;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      positions.emplace_back(static_cast<float>(c * square), static_cast<float>(r * square), 0.f);
    }
  }
  return positions;
}

BoardSpec ParseBoardSpec(const std::string& text) {
  auto fail = [&](const std::string& what) -> void {
    throw InputError(fmt::format(
        "board '{}': {} (expected chessboard:COLSxROWS:SQUARE, e.g. chessboard:9x6:0.025, or "
        "charuco:COLSxROWS:SQUARE:MARKER[:DICT], e.g. charuco:7x5:0.04:0.03:DICT_4X4_50)",
        text, what));
  };
  const std::vector<std::string> parts = Split(text, ':');
  BoardSpec board;
  if (parts.empty() || (parts[0] != "chessboard" && parts[0] != "charuco")) {
    fail("the kind must be chessboard or charuco");
  }
  board.kind = parts[0] == "chessboard" ? BoardKind::kChessboard : BoardKind::kCharuco;
  const bool charuco = board.kind == BoardKind::kCharuco;
  if (!charuco && parts.size() != 3) fail("a chessboard has 3 fields");
  if (charuco && parts.size() != 4 && parts.size() != 5) fail("a ChArUco board has 4 or 5 fields");
  const std::vector<std::string> size = Split(parts[1], 'x');
  if (size.size() != 2 || !ParseCount(size[0], &board.cols) || !ParseCount(size[1], &board.rows)) {
    fail(fmt::format("'{}' is not COLSxROWS", parts[1]));
  }
  const int min_count = charuco ? 3 : 2;
  if (board.cols < min_count || board.rows < min_count || board.cols > 100 || board.rows > 100) {
    fail(fmt::format("COLS and ROWS must be in [{}, 100]", min_count));
  }
  if (!ParseNumber(parts[2], &board.square) || !(board.square > 0 && board.square < 10)) {
    fail(fmt::format("the square side '{}' must be a number of metres in (0, 10)", parts[2]));
  }
  if (charuco) {
    if (!ParseNumber(parts[3], &board.marker) ||
        !(board.marker > 0 && board.marker < board.square)) {
      fail(fmt::format("the marker side '{}' must be in (0, square side)", parts[3]));
    }
    board.dictionary = parts.size() == 5 ? parts[4] : "DICT_4X4_50";
    const int index = DictionaryIndex(board.dictionary);
    if (index < 0) fail(fmt::format("unknown dictionary '{}'", board.dictionary));
    const int markers = board.cols * board.rows / 2;
    if (markers > kDictionarySizes[static_cast<std::size_t>(index)]) {
      fail(fmt::format("{} has fewer than the {} markers the board needs", board.dictionary,
                       markers));
    }
  }
  return board;
}

cv::Mat DrawBoardSheet(const BoardSpec& board, int pixels_per_square, int margin_squares) {
  const int margin = margin_squares * pixels_per_square;
  cv::Mat squares;
  if (board.kind == BoardKind::kChessboard) {
    squares.create((board.rows + 1) * pixels_per_square, (board.cols + 1) * pixels_per_square,
                   CV_8UC1);
    for (int y = 0; y < squares.rows; ++y) {
      auto* row = squares.ptr<std::uint8_t>(y);
      for (int x = 0; x < squares.cols; ++x) {
        row[x] = (x / pixels_per_square + y / pixels_per_square) % 2 == 0 ? 0 : 255;
      }
    }
  } else {
    MakeCharuco(board)->draw({board.cols * pixels_per_square, board.rows * pixels_per_square},
                             squares, 0, 1);
  }
  cv::Mat sheet;
  cv::copyMakeBorder(squares, sheet, margin, margin, margin, margin, cv::BORDER_CONSTANT, 255);
  return sheet;
}

bool DetectBoard(const BoardSpec& board, const cv::Mat& gray, BoardCorners* corners) {
  corners->pixels.clear();
  corners->ids.clear();
  if (board.kind == BoardKind::kCharuco) {
    const cv::Ptr<cv::aruco::CharucoBoard> charuco = MakeCharuco(board);
    std::vector<std::vector<cv::Point2f>> marker_corners;
    std::vector<int> marker_ids;
    cv::aruco::detectMarkers(gray, charuco->dictionary, marker_corners, marker_ids);
    if (marker_ids.empty()) return false;
    cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, gray, charuco, corners->pixels,
                                         corners->ids);
    return static_cast<int>(corners->ids.size()) >= kMinCharucoCorners;
  }
  const cv::Size pattern(board.cols, board.rows);
  // OpenCV's quick test for a chessboard of about this size: frames without the board (most of
  // a video, often) then cost milliseconds instead of the sector detector's half second.
  if (!cv::checkChessboard(gray, pattern)) return false;
  // The sector-based detector is the more accurate and robust; the classic one (with
  // cornerSubPix) catches some views it misses.
  bool found = cv::findChessboardCornersSB(gray, pattern, corners->pixels,
                                           cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY);
  if (!found) {
    found = cv::findChessboardCorners(
        gray, pattern, corners->pixels,
        cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
    if (found) {
      cv::cornerSubPix(gray, corners->pixels, SubPixWindow(corners->pixels, board.cols), {-1, -1},
                       {cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001});
    }
  }
  if (!found) {
    corners->pixels.clear();
    return false;
  }
  corners->ids.resize(corners->pixels.size());
  for (std::size_t i = 0; i < corners->ids.size(); ++i) corners->ids[i] = static_cast<int>(i);
  return true;
}

}  // namespace sextant::calibration
