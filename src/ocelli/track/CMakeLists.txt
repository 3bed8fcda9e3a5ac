# ocelli_track: motion models, best-first association (seed 000, section 5), 2-D tracks.
set(OCELLI_TRACK_DEPS ocelli_util Eigen3::Eigen)
if(TARGET ocelli_detect)
  list(APPEND OCELLI_TRACK_DEPS ocelli_detect)  # detection.h; header-only until detect builds
endif()
ocelli_add_library(NAME track
  SRCS motion_model.cc association.cc tracker2d.cc benchmark.cc
  DEPS ${OCELLI_TRACK_DEPS})
ocelli_add_test(NAME track/motion_model_test SRCS motion_model_test.cc DEPS ocelli_track)
ocelli_add_test(NAME track/association_test SRCS association_test.cc DEPS ocelli_track)
ocelli_add_test(NAME track/tracker2d_test SRCS tracker2d_test.cc DEPS ocelli_track)
