// Options of Sextant's own SIFT ("sextant-sift") beyond those every SIFT shares.
#pragma once

namespace sextant {

struct SextantSiftOptions {
  // Resolution of the first octave: 0 = the image itself (4x fewer pyramid pixels than -1,
  // the real-time default); -1 = the image doubled first, as Lowe and OpenCV do (more small
  // keypoints, docs/features.md measures both); 1 = the image halved by 2x2 means (4x fewer
  // again, no keypoint below a sigma of about 3.6 px: for 1280x720 and larger frames,
  // docs/daemon.md).
  int first_octave = 0;
  // Threads working on one image (the caller's and threads - 1 helpers): the blurs split by
  // rows and the descriptors by keypoints, with output identical to one thread's. Cuts one
  // frame's latency; it does not change the features, so a map does not record it.
  int threads = 1;

  void Check() const;  // throws InputError naming the bad field
};

}  // namespace sextant
