// OpenCV's way to track a frame against a map, the baseline the benches compare Sextant with:
// cv::SIFT, FLANN's two nearest map descriptors with Lowe's ratio 0.8, then solvePnPRansac
// (AP3P, 4 px, 10000 iterations); a frame counts as tracked with 12 inliers.
#pragma once

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "sextant/core/camera.h"
#include "sextant/core/rigid3.h"
#include "sextant/features/features.h"
#include "sextant/map/keypoint_map.h"

namespace sextant::bench {

class OpenCvBaseline {
 public:
  struct Frame {
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
    std::vector<cv::Point3d> objects;  // the ratio test's matches
    std::vector<cv::Point2d> pixels;
    std::vector<int> inliers;
    cv::Mat rvec, tvec;
    bool tracked = false;
  };

  // every_descriptor: FLANN indexes every descriptor row of the map (a keypoint has one per
  // training view); else each keypoint's first row only.
  OpenCvBaseline(const KeypointMap& map, const Camera& camera, bool every_descriptor)
      : map_(map),
        sift_(cv::SIFT::create()),
        K_(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1) {
    std::vector<std::uint32_t> rows;  // the map's descriptor rows that FLANN indexes
    for (std::uint32_t k = 0; k < map.size(); ++k) {
      const std::uint32_t first = map.descriptor_offsets[k];
      const std::uint32_t end = every_descriptor ? map.descriptor_offsets[k + 1] : first + 1;
      for (std::uint32_t r = first; r < end; ++r) {
        rows.push_back(r);
        keypoint_of_row_.push_back(k);
      }
    }
    cv::Mat train(static_cast<int>(rows.size()), kDescriptorSize, CV_32F);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const std::uint8_t* d = map.descriptors.data() + std::size_t{rows[i]} * kDescriptorSize;
      for (int j = 0; j < kDescriptorSize; ++j) train.at<float>(static_cast<int>(i), j) = d[j];
    }
    flann_.add(train);
    flann_.train();
  }

  void Extract(const cv::Mat& gray, Frame* frame) {
    sift_->detectAndCompute(gray, cv::noArray(), frame->keypoints, frame->descriptors);
  }

  // Matches and solves the frame that Extract filled; refine: solvePnPRefineLM on the inliers.
  void MatchAndSolve(Frame* frame, bool refine = false) {
    std::vector<std::vector<cv::DMatch>> knn;
    if (!frame->keypoints.empty()) flann_.knnMatch(frame->descriptors, knn, 2);
    for (const auto& m : knn) {
      if (m.size() < 2 || m[0].distance >= 0.8f * m[1].distance) continue;
      const cv::KeyPoint& k = frame->keypoints[static_cast<std::size_t>(m[0].queryIdx)];
      const Eigen::Vector3d& X =
          map_.positions[keypoint_of_row_[static_cast<std::size_t>(m[0].trainIdx)]];
      frame->pixels.emplace_back(k.pt.x, k.pt.y);  // OpenCV's pixel centres, as Sextant's
      frame->objects.emplace_back(X.x(), X.y(), X.z());
    }
    frame->tracked = frame->objects.size() >= 6 &&
                     cv::solvePnPRansac(frame->objects, frame->pixels, K_, cv::noArray(),
                                        frame->rvec, frame->tvec, false, 10000, 4.0f, 0.9999,
                                        frame->inliers, cv::SOLVEPNP_AP3P) &&
                     frame->inliers.size() >= 12;
    if (!frame->tracked || !refine) return;
    std::vector<cv::Point3d> objects;
    std::vector<cv::Point2d> pixels;
    for (int i : frame->inliers) {
      objects.push_back(frame->objects[static_cast<std::size_t>(i)]);
      pixels.push_back(frame->pixels[static_cast<std::size_t>(i)]);
    }
    cv::solvePnPRefineLM(objects, pixels, K_, cv::noArray(), frame->rvec, frame->tvec);
  }

  // The pose a tracked frame's rvec and tvec give.
  static Rigid3 CamFromWorld(const Frame& frame) {
    cv::Matx33d R;
    cv::Rodrigues(frame.rvec, R);
    Eigen::Matrix3d r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r(i, j) = R(i, j);
    return {Eigen::Quaterniond(r),
            Eigen::Vector3d(frame.tvec.at<double>(0), frame.tvec.at<double>(1),
                            frame.tvec.at<double>(2))};
  }

 private:
  const KeypointMap& map_;
  cv::Ptr<cv::SIFT> sift_;
  cv::Matx33d K_;
  std::vector<std::uint32_t> keypoint_of_row_;  // the keypoint each FLANN row belongs to
  cv::FlannBasedMatcher flann_;
};

}  // namespace sextant::bench
