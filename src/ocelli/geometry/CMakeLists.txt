add_library(ocelli_geometry INTERFACE)
target_link_libraries(ocelli_geometry INTERFACE Eigen3::Eigen ocelli_util)
