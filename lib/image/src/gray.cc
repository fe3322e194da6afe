#include "sextant/image/gray.h"

#include <opencv2/imgproc.hpp>

namespace sextant {

bool ToGray(const cv::Mat& image, cv::Mat* gray) {
  if (image.depth() != CV_8U) return false;
  switch (image.channels()) {
    case 1:
      image.copyTo(*gray);
      return true;
    case 3:
      cv::cvtColor(image, *gray, cv::COLOR_BGR2GRAY);
      return true;
    case 4:
      cv::cvtColor(image, *gray, cv::COLOR_BGRA2GRAY);
      return true;
    default:
      return false;
  }
}

void EnsureGray(int width, int height, cv::Mat* gray) {
  if (gray->rows != height || gray->cols != width || gray->type() != CV_8UC1) {
    gray->create(height, width, CV_8UC1);
  }
}

}  // namespace sextant
