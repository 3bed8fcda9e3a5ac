# ocelli_bodies: rigid bodies above the 3-D markers: definitions (YAML, design checks),
# identification by distance pattern, 6-DoF pose (Kabsch, then the reprojection error),
# prediction through short occlusions.
ocelli_add_library(NAME bodies
  SRCS body_definition.cc body_identifier.cc body_tracker.cc
  DEPS ocelli_recon ocelli_scene ocelli_camera ocelli_geometry ocelli_io ocelli_util
       Eigen3::Eigen)
ocelli_add_test(NAME bodies/body_definition_test SRCS body_definition_test.cc
  DEPS ocelli_bodies)
ocelli_add_test(NAME bodies/body_tracker_test SRCS body_tracker_test.cc
  DEPS ocelli_bodies ocelli_sim)
