ocelli_add_library(NAME calib
  SRCS correspondences.cc calibration_result.cc zhang.cc tsai.cc tsai_willson.cc board_detector.cc
       rig_calibration.cc residual_plot.cc board_views.cc board_print.cc
       wand_calibration.cc wand_coverage_plot.cc world_frame.cc
  DEPS ocelli_scene ocelli_io ocelli_camera ocelli_geometry ocelli_util Eigen3::Eigen Ceres::ceres
       nlohmann_json::nlohmann_json PkgConfig::CMINPACK PkgConfig::CAIRO opencv_core opencv_imgproc opencv_calib3d opencv_imgcodecs)

ocelli_add_test(NAME calib/zhang_test SRCS zhang_test.cc
  DEPS ocelli_calib opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d)
ocelli_add_test(NAME calib/tsai_test SRCS tsai_test.cc DEPS ocelli_calib)
ocelli_add_test(NAME calib/board_print_test SRCS board_print_test.cc
  DEPS ocelli_calib opencv_core opencv_imgcodecs)
ocelli_add_test(NAME calib/board_detector_test SRCS board_detector_test.cc
  DEPS ocelli_calib ocelli_sim opencv_core opencv_imgcodecs)
ocelli_add_test(NAME calib/rig_calibration_test SRCS rig_calibration_test.cc
  DEPS ocelli_calib ocelli_sim opencv_core)
ocelli_add_test(NAME calib/wand_calibration_test SRCS wand_calibration_test.cc
  DEPS ocelli_calib ocelli_sim opencv_core opencv_imgcodecs)
