# ocelli_recon: multi-view correspondence, triangulation (linear least squares, then
# Levenberg-Marquardt on the reprojection error), 3-D marker tracks.
ocelli_add_library(NAME recon
  SRCS triangulate.cc correspondence.cc reconstructor.cc marker_tracker.cc
  DEPS ocelli_scene ocelli_camera ocelli_geometry ocelli_track ocelli_util Eigen3::Eigen
       Ceres::ceres)
ocelli_add_test(NAME recon/triangulate_test SRCS triangulate_test.cc DEPS ocelli_recon ocelli_sim)
ocelli_add_test(NAME recon/correspondence_test SRCS correspondence_test.cc
  DEPS ocelli_recon ocelli_sim)
ocelli_add_test(NAME recon/marker_tracker_test SRCS marker_tracker_test.cc
  DEPS ocelli_recon ocelli_sim)
ocelli_add_test(NAME recon/reconstructor_test SRCS reconstructor_test.cc
  DEPS ocelli_recon ocelli_sim)
# The test replaces global operator new/delete (malloc/free) to count allocations.
target_compile_options(recon_reconstructor_test PRIVATE -Wno-mismatched-new-delete)
