// A grey test image rich enough for SIFT: random blobs and rectangles, slightly blurred.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

namespace sextant::testing {

inline cv::Mat TexturedImage(int width, int height, unsigned seed) {
  cv::Mat image(height, width, CV_8UC1, cv::Scalar(128));
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> x(0, width - 1), y(0, height - 1), r(3, 25), g(0, 255);
  for (int i = 0; i < 300; ++i) {
    cv::circle(image, {x(rng), y(rng)}, r(rng), cv::Scalar(g(rng)), cv::FILLED, cv::LINE_AA);
    cv::rectangle(image, cv::Rect(x(rng), y(rng), r(rng), r(rng)), cv::Scalar(g(rng)), cv::FILLED);
  }
  cv::GaussianBlur(image, image, {0, 0}, 1.0);
  return image;
}

}  // namespace sextant::testing
