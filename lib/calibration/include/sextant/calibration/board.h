// Calibration boards: the --board spec, the printable sheet, and finding the board's corners in
// a grey image (OpenCV's detectors).
//
//   chessboard:COLSxROWS:SQUARE            inner corners across x down, square side in metres
//   charuco:COLSxROWS:SQUARE:MARKER[:DICT] squares across x down, square and marker side in
//                                          metres, an OpenCV dictionary (default DICT_4X4_50)
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>
#include <string>
#include <vector>

namespace sextant::calibration {

enum class BoardKind : std::uint8_t { kChessboard, kCharuco };

struct BoardSpec {
  BoardKind kind = BoardKind::kChessboard;
  int cols = 9, rows = 6;  // chessboard: inner corners; ChArUco: squares
  double square = 0.025;   // metres
  double marker = 0;       // ChArUco: marker side, metres
  std::string dictionary;  // ChArUco: e.g. "DICT_4X4_50"

  std::string ToString() const;  // the spec that parses back into this board
  // Corners a full view shows, and their board coordinates (metres, z = 0) by corner id.
  std::vector<cv::Point3f> CornerPositions() const;
};

// Throws InputError "board 'TEXT': what is wrong" for a malformed or impossible spec.
BoardSpec ParseBoardSpec(const std::string& text);

// The printable sheet: white, with `margin_squares` of white around the board.
cv::Mat DrawBoardSheet(const BoardSpec& board, int pixels_per_square, int margin_squares = 1);

// The corners found in one image: pixel positions (OpenCV's convention, Sextant's) and their
// ids in CornerPositions().
struct BoardCorners {
  std::vector<cv::Point2f> pixels;
  std::vector<int> ids;
};

// Finds the board in an 8-bit grey image, to sub-pixel accuracy. A chessboard must be whole; a
// ChArUco board may be partly hidden (at least 6 corners). False when it is not found.
bool DetectBoard(const BoardSpec& board, const cv::Mat& gray, BoardCorners* corners);

// A frame in which the board was found.
struct BoardView {
  std::string name;
  BoardCorners corners;
  double sharpness = 0;  // variance of the Laplacian inside the board's outline
};

}  // namespace sextant::calibration
