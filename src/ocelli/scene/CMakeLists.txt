# ocelli_scene: the plain data types that cross layers (header-only): a detection in an
# image, a frame set of 2-D observations, a 3-D marker, a rigid body's pose, the calibration board.
ocelli_add_library(NAME scene DEPS ocelli_util Eigen3::Eigen)
