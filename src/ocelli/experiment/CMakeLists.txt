# The papers' experiments (accuracy table, tracking runs), as reports.
ocelli_add_library(NAME experiment
  SRCS accuracy.cc paper_tracking.cc calibrated_rig.cc
  DEPS ocelli_pipeline ocelli_capture ocelli_calib ocelli_recon ocelli_sim ocelli_camera ocelli_util
       opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json)
ocelli_add_test(NAME experiment/accuracy_test SRCS accuracy_test.cc DEPS ocelli_experiment)
ocelli_add_test(NAME experiment/paper_tracking_test SRCS paper_tracking_test.cc
  DEPS ocelli_experiment)
