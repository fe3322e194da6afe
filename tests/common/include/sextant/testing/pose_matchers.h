// GoogleMock matchers for rigid poses, so that every test compares poses the same way and a
// failure says how far off the pose was.
#pragma once

#include <gmock/gmock.h>

#include <cmath>

#include "sextant/core/rigid3.h"

namespace sextant::testing {

// The angle between two rotations, in radians.
inline double RotationDistance(const Rigid3& a, const Rigid3& b) {
  return a.rotation.angularDistance(b.rotation);
}
inline double TranslationDistance(const Rigid3& a, const Rigid3& b) {
  return (a.translation - b.translation).norm();
}

// A Rigid3 whose rotation is within max_rotation_rad of `expected`'s and whose translation is
// within max_translation of it (both poses in the same convention, e.g. cam_from_world).
MATCHER_P3(IsNearPose, expected, max_rotation_rad, max_translation,
           "is within " + ::testing::PrintToString(max_rotation_rad) + " rad and " +
               ::testing::PrintToString(max_translation) + " of the expected pose") {
  const double rotation = RotationDistance(arg, expected);
  const double translation = TranslationDistance(arg, expected);
  *result_listener << "is " << rotation << " rad and " << translation << " away";
  return rotation <= max_rotation_rad && translation <= max_translation;
}

}  // namespace sextant::testing
