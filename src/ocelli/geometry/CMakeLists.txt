# ocelli_geometry: rigid transforms, rays, triangulation, the small point LM.
# Camera-free (geometry sits below camera); recon/triangulate.h binds it to Camera.
ocelli_add_library(NAME geometry
  SRCS triangulation.cc
  DEPS Eigen3::Eigen ocelli_util)
ocelli_add_test(NAME geometry/triangulation_test SRCS triangulation_test.cc DEPS ocelli_geometry)
