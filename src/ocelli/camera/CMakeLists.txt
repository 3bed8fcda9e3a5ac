ocelli_add_library(NAME camera
  SRCS camera_models.cc camera.cc rig.cc sphere_image.cc
  DEPS ocelli_geometry ocelli_util Eigen3::Eigen Ceres::ceres opencv_core yaml-cpp)

ocelli_add_test(NAME camera/camera_test SRCS camera_test.cc
  DEPS ocelli_camera opencv_core opencv_calib3d)
ocelli_add_test(NAME camera/rig_test SRCS rig_test.cc DEPS ocelli_camera opencv_core)
