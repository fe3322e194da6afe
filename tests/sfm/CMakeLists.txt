sextant_add_test(sfm sfm_test
  SOURCES colmap_test.cc colmap_errors_test.cc camera_projection_test.cc bundler_test.cc
          ply_test.cc normals_test.cc model_statistics_test.cc
  DEPS sextant::sfm sextant_testing opencv_core opencv_calib3d opencv_imgcodecs
  NEEDS_DATA ColmapQuarterFountain.* Strecha/SceneTest.* ModelStatistics.SharedScenes)
