# ocelli_app: the applications over the engine (like COLMAP's controllers): the
# single-process tracker run (`ocelli track`), the cluster's node/main/demo runs and
# their config files, the pipeline's stages in the cluster's roles, folder detection.
ocelli_add_library(NAME app
  SRCS run_outputs.cc run_tracking.cc folder_detection.cc pipeline_roles.cc cluster_config.cc cluster_run.cc
       tracker_config.cc body_define.cc
  DEPS ocelli_cluster ocelli_stream ocelli_pipeline ocelli_bodies ocelli_capture ocelli_detect ocelli_sim ocelli_io
       ocelli_camera ocelli_util yaml-cpp nlohmann_json::nlohmann_json opencv_imgcodecs)
ocelli_add_test(NAME app/run_tracking_test SRCS run_tracking_test.cc
  DEPS ocelli_app opencv_imgcodecs opencv_videoio)
ocelli_add_test(NAME app/folder_detection_test SRCS folder_detection_test.cc DEPS ocelli_app)
ocelli_add_test(NAME app/cluster_run_test SRCS cluster_run_test.cc DEPS ocelli_app)
ocelli_add_test(NAME app/cluster_config_test SRCS cluster_config_test.cc DEPS ocelli_app)
ocelli_add_test(NAME app/tracker_config_test SRCS tracker_config_test.cc DEPS ocelli_app)
ocelli_add_test(NAME app/probe_pipeline_test SRCS probe_pipeline_test.cc
  DEPS ocelli_app ocelli_surface)
ocelli_add_test(NAME app/body_tracking_test SRCS body_tracking_test.cc DEPS ocelli_app)
# The stylus probe end to end (rendered images to fitted features, ~10 s of 2 cores).
ocelli_add_test(NAME app/stylus_pipeline_test SRCS stylus_pipeline_test.cc
  DEPS ocelli_app ocelli_probe)
set_tests_properties(app/stylus_pipeline_test PROPERTIES TIMEOUT 300 RESOURCE_LOCK cpu_heavy)
