# ocelli_probe: the stylus as a coordinate measuring machine over a tracked rigid body:
# pivot calibration of its tip, touch points (dwells or commands), geometric fits of
# planes, spheres, cylinders and circles with the tip ball compensated, and the
# distances and angles between them (docs/probe.md).
ocelli_add_library(NAME probe
  SRCS stylus.cc pivot_calibration.cc touch_points.cc feature_fits.cc
  DEPS ocelli_io ocelli_geometry ocelli_util Eigen3::Eigen Ceres::ceres)
ocelli_add_test(NAME probe/pivot_calibration_test SRCS pivot_calibration_test.cc
  DEPS ocelli_probe)
ocelli_add_test(NAME probe/touch_points_test SRCS touch_points_test.cc DEPS ocelli_probe)
ocelli_add_test(NAME probe/feature_fits_test SRCS feature_fits_test.cc DEPS ocelli_probe)
