ocelli_add_library(NAME camera
  SRCS camera_models.cc camera.cc rig.cc
  DEPS ocelli_geometry ocelli_util Eigen3::Eigen Ceres::ceres opencv_core)
