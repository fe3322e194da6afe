// Whether estimated intrinsics are the true ones, to the tolerances a good calibration of the
// synthetic board reaches: focal lengths within 0.5 %, principal point within 1.5 px, k1 and
// k2 within 0.02 (of the same model), and the two cameras mapping rays to pixels within 1 px over
// the image but for a 10 % border (the distortion terms trade off against each other, so the
// mapping is what matters; the outermost band, which few whole boards reach, is extrapolation:
// 1-1.4 px off at a 5 % border with the synthetic views).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sextant/core/camera.h"

namespace sextant::testing {

// Over the image but for a border of `border` (a fraction of each side).
inline double MaxMappingErrorPx(const Camera& truth, const Camera& estimate, double border = 0.1) {
  double worst = 0;
  for (int y = 0; y <= 10; ++y) {
    for (int x = 0; x <= 10; ++x) {
      const double step = (1 - 2 * border) / 10;
      const Eigen::Vector2d pixel((truth.width - 1) * (border + step * x),
                                  (truth.height - 1) * (border + step * y));
      const Eigen::Vector2d mapped = estimate.ImageFromCam(truth.CamRayFromImage(pixel));
      worst = std::max(worst, (mapped - pixel).norm());
    }
  }
  return worst;
}

// `border`: MaxMappingErrorPx's (a 190-degree fisheye's frame corners lie outside its field).
inline ::testing::AssertionResult IntrinsicsMatch(const Camera& truth, const Camera& estimate,
                                                  double border = 0.1) {
  auto failure = ::testing::AssertionFailure();
  bool ok = true;
  const auto check = [&](const char* name, double t, double e, double tolerance) {
    if (!(std::abs(e - t) <= tolerance)) {
      failure << name << " " << e << " (true " << t << ", tolerance " << tolerance << "); ";
      ok = false;
    }
  };
  check("fx", truth.fx, estimate.fx, 0.005 * truth.fx);
  check("fy", truth.fy, estimate.fy, 0.005 * truth.fy);
  check("cx", truth.cx, estimate.cx, 1.5);
  check("cy", truth.cy, estimate.cy, 1.5);
  if (truth.model == estimate.model) {  // another model's terms are other terms
    check("k1", truth.k1, estimate.k1, 0.02);
    check("k2", truth.k2, estimate.k2, 0.02);
  }
  check("mapping error px", 0, MaxMappingErrorPx(truth, estimate, border), 1.0);
  if (ok) return ::testing::AssertionSuccess();
  return failure;
}

}  // namespace sextant::testing
