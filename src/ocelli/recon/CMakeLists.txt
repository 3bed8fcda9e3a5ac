# ocelli_recon: multi-view correspondence (seed 000, section 6), triangulation (seed 001,
# section 4.3), 3-D marker tracks, and the reconstruction benchmark.
ocelli_add_library(NAME recon
  SRCS triangulate.cc synthetic.cc correspondence.cc reconstructor.cc marker_tracker.cc
       benchmark.cc
  DEPS ocelli_camera ocelli_geometry ocelli_track ocelli_util Eigen3::Eigen Ceres::ceres
       nlohmann_json::nlohmann_json)
ocelli_add_test(NAME recon/triangulate_test SRCS triangulate_test.cc DEPS ocelli_recon)
ocelli_add_test(NAME recon/correspondence_test SRCS correspondence_test.cc DEPS ocelli_recon)
ocelli_add_test(NAME recon/marker_tracker_test SRCS marker_tracker_test.cc DEPS ocelli_recon)
ocelli_add_test(NAME recon/reconstructor_test SRCS reconstructor_test.cc DEPS ocelli_recon)
if(TARGET recon_reconstructor_test)
  # The test replaces global operator new/delete (malloc/free) to count allocations.
  target_compile_options(recon_reconstructor_test PRIVATE -Wno-mismatched-new-delete)
endif()
