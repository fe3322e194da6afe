// Conversion of decoded images to the 8-bit grey that every extractor takes: one rule for the
// replay, the fake camera and the map builder, so that a frame and a training image of the same
// scene give the same pixels.
#pragma once

#include <opencv2/core/mat.hpp>

namespace sextant {

// 8-bit grey, BGR or BGRA into *gray (OpenCV's BT.601 weights; grey is copied); false for any
// other depth or channel count. *gray is reused when it already has the size.
bool ToGray(const cv::Mat& image, cv::Mat* gray);

// Makes *gray a width x height 8-bit grey image, reusing its buffer when it already is one.
void EnsureGray(int width, int height, cv::Mat* gray);

}  // namespace sextant
