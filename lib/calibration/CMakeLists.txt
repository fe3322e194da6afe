# Camera intrinsics from views of a printed board (OpenCV's calibration; ChArUco from the
# contrib aruco module of libopencv-contrib-dev, which libopencv-dev pulls in).
find_package(OpenCV 4 REQUIRED COMPONENTS calib3d aruco)
sextant_add_library(calibration
  SOURCES src/board.cc src/frames.cc src/calibrate.cc src/lens_fit.cc src/writers.cc
  DEPS sextant::core opencv_core
  PRIVATE_DEPS Eigen3::Eigen sextant::image sextant::capture opencv_imgproc opencv_calib3d opencv_aruco
               spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json)
