ocelli_add_library(NAME detect
  SRCS blob_detector.cc hough_detector.cc ellipse_fit.cc sphere_center.cc frame_set_detector.cc
  DEPS ocelli_scene ocelli_camera ocelli_geometry ocelli_util Eigen3::Eigen Ceres::ceres
       opencv_core opencv_imgproc Threads::Threads)
# The hot loops (chunk maxima, window sums) are written for the vectoriser; -O3 lets
# GCC use its full cost model on them (Release's -O2 only vectorises "very cheap" loops).
target_compile_options(ocelli_detect PRIVATE -O3)

ocelli_add_test(NAME detect/detect_test SRCS detect_test.cc
  DEPS ocelli_detect ocelli_sim opencv_imgproc opencv_imgcodecs)
