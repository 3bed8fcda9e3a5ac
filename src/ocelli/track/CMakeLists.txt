# ocelli_track: motion models, the papers' best-first search (best_first_search.h) and the
# association built on it, 2-D tracks.
ocelli_add_library(NAME track
  SRCS motion_model.cc association.cc tracker2d.cc rts_smoother.cc
  DEPS ocelli_scene ocelli_util Eigen3::Eigen)
ocelli_add_test(NAME track/motion_model_test SRCS motion_model_test.cc DEPS ocelli_track)
ocelli_add_test(NAME track/association_test SRCS association_test.cc DEPS ocelli_track)
ocelli_add_test(NAME track/best_first_search_test SRCS best_first_search_test.cc DEPS ocelli_track)
ocelli_add_test(NAME track/tracker2d_test SRCS tracker2d_test.cc DEPS ocelli_track)
ocelli_add_test(NAME track/rts_smoother_test SRCS rts_smoother_test.cc DEPS ocelli_track)
# End to end on rendered scenarios (simulator + detector, both below track).
ocelli_add_test(NAME track/scenario_tracking_test SRCS scenario_tracking_test.cc
  DEPS ocelli_track ocelli_sim ocelli_detect)
