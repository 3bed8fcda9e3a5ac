ocelli_add_library(NAME surface SRCS mesh_from_points.cc
  DEPS ocelli_util Eigen3::Eigen CGAL::CGAL)
ocelli_add_test(NAME surface/mesh_from_points_test SRCS mesh_from_points_test.cc
  DEPS ocelli_surface)
