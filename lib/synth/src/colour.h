// Colours of shaded surface points as a model or cloud file stores them.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>

namespace sextant::synth {

// The scene shades in BGR (OpenCV's order), in [0, 1]; model and cloud files hold RGB bytes.
inline Eigen::Matrix<std::uint8_t, 3, 1> RgbFromBgr(const Eigen::Vector3d& bgr) {
  Eigen::Matrix<std::uint8_t, 3, 1> rgb;
  for (int k = 0; k < 3; ++k) {
    rgb[k] = static_cast<std::uint8_t>(std::clamp(255.0 * bgr[2 - k] + 0.5, 0.0, 255.0));
  }
  return rgb;
}

}  // namespace sextant::synth
