ocelli_add_library(NAME pipeline
  SRCS camera_stage.cc main_stage.cc tracker.cc run_tracking.cc evaluation.cc
  DEPS ocelli_capture ocelli_recon ocelli_track ocelli_detect ocelli_sim ocelli_io
       ocelli_camera ocelli_util nlohmann_json::nlohmann_json)
ocelli_add_test(NAME pipeline/evaluation_test SRCS evaluation_test.cc DEPS ocelli_pipeline)
ocelli_add_test(NAME pipeline/tracker_test SRCS tracker_test.cc
  DEPS ocelli_pipeline ocelli_sim opencv_imgcodecs opencv_videoio)
