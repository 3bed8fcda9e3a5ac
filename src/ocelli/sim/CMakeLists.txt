# ocelli_sim: scenarios, trajectories, the renderer, and the synthetic data (rigs,
# observations, rendered frames) every layer's tests and benchmarks are made of.
ocelli_add_library(NAME sim
  SRCS render.cc trajectory.cc scenario.cc scenario_yaml.cc builtin_scenarios.cc synthetic.cc
       board_views.cc probe_parts.cc stylus_scenarios.cc
  DEPS ocelli_scene ocelli_io ocelli_camera ocelli_geometry ocelli_util Eigen3::Eigen opencv_core
       opencv_imgproc opencv_imgcodecs yaml-cpp)

ocelli_add_test(NAME sim/render_test SRCS render_test.cc
  DEPS ocelli_sim opencv_calib3d opencv_imgproc)
ocelli_add_test(NAME sim/scenario_test SRCS scenario_test.cc
  DEPS ocelli_sim opencv_calib3d opencv_imgproc opencv_imgcodecs)
ocelli_add_test(NAME sim/synthetic_test SRCS synthetic_test.cc DEPS ocelli_sim)
