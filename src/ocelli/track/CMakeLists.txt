# ocelli_track: motion models, the papers' best-first search (best_first_search.h) and the
# association built on it, 2-D tracks.
# Only detect/detection.h (a plain struct, header-only) is used from detect, so the
# library does not link ocelli_detect; the scenario test below does.
set(OCELLI_TRACK_DEPS ocelli_util Eigen3::Eigen)
ocelli_add_library(NAME track
  SRCS motion_model.cc association.cc tracker2d.cc benchmark.cc
  DEPS ${OCELLI_TRACK_DEPS})
ocelli_add_test(NAME track/motion_model_test SRCS motion_model_test.cc DEPS ocelli_track)
ocelli_add_test(NAME track/association_test SRCS association_test.cc DEPS ocelli_track)
ocelli_add_test(NAME track/best_first_search_test SRCS best_first_search_test.cc DEPS ocelli_track)
ocelli_add_test(NAME track/tracker2d_test SRCS tracker2d_test.cc DEPS ocelli_track)
# End to end on rendered scenarios (simulator + detector), once both layers build.
if(TARGET ocelli_sim AND TARGET ocelli_detect)
  ocelli_add_test(NAME track/scenario_tracking_test SRCS scenario_tracking_test.cc
    DEPS ocelli_track ocelli_sim ocelli_detect)
endif()
ocelli_add_test(NAME track/benchmark_test SRCS benchmark_test.cc DEPS ocelli_track)
