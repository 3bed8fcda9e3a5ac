ocelli_add_library(NAME surface SRCS mesh_from_points.cc probe_surface.cc
  DEPS ocelli_util Eigen3::Eigen CGAL::CGAL)
ocelli_add_test(NAME surface/mesh_from_points_test SRCS mesh_from_points_test.cc
  DEPS ocelli_surface)
ocelli_add_test(NAME surface/probe_surface_test SRCS probe_surface_test.cc
  DEPS ocelli_surface ocelli_sim)
