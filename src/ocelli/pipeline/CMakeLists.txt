# ocelli_pipeline: the tracker's stages (camera side: detect + 2-D track; main side:
# reconstruct + 3-D track) wired together, and the evaluation against truth.
ocelli_add_library(NAME pipeline
  SRCS camera_stage.cc main_stage.cc tracker.cc evaluation.cc
  DEPS ocelli_capture ocelli_bodies ocelli_recon ocelli_track ocelli_detect ocelli_sim ocelli_io
       ocelli_scene ocelli_camera ocelli_util nlohmann_json::nlohmann_json)
ocelli_add_test(NAME pipeline/evaluation_test SRCS evaluation_test.cc DEPS ocelli_pipeline)
ocelli_add_test(NAME pipeline/tracker_test SRCS tracker_test.cc DEPS ocelli_pipeline)
