# From a video or a folder of frames to a COLMAP model: frame selection, then COLMAP's own
# pipeline (Debian's colmap binary, run as a subprocess), resumable stage by stage.
find_package(OpenCV 4 REQUIRED COMPONENTS imgproc imgcodecs)
sextant_add_library(reconstruct
  SOURCES src/frame_selection.cc src/subprocess.cc src/stages.cc src/alignment.cc
          src/reconstruct.cc
  DEPS sextant::core sextant::sfm
  PRIVATE_DEPS sextant::image sextant::capture sextant::evaluation opencv_imgproc opencv_imgcodecs
               fmt::fmt nlohmann_json::nlohmann_json)
