ocelli_add_library(NAME sim
  SRCS render.cc trajectory.cc scenario.cc scenario_yaml.cc builtin_scenarios.cc benchmark.cc
  DEPS ocelli_camera ocelli_geometry ocelli_util Eigen3::Eigen opencv_core opencv_imgproc
       opencv_imgcodecs yaml-cpp)

ocelli_add_test(NAME sim/render_test SRCS render_test.cc
  DEPS ocelli_sim opencv_calib3d opencv_imgproc)
ocelli_add_test(NAME sim/scenario_test SRCS scenario_test.cc
  DEPS ocelli_sim opencv_calib3d opencv_imgproc opencv_imgcodecs)
