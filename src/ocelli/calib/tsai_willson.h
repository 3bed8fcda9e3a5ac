// Reg Willson's staged Tsai calibration (Tsai-method-v3.0b3, 1995), stage for stage, so
// that his published answers are reproduced, including where his optimiser stops.
//
// His full optimisation is not one least-squares solve but a chain of MINPACK lmdif runs
// (forward-difference Jacobian; ftol 1e-5, xtol 1e-7, gtol 0, epsfcn 1e-16, mode 1,
// factor 100, maxfev 1000 n), each started where the previous one ended, on one residual
// per point: the distance in the undistorted sensor plane (mm) between the projection
// f x_c / z_c and the distortion-corrected measurement. The stages:
//   coplanar:     three-parameter (f, Tz, kappa1 after the radial alignment stage with
//                 the image centre fixed), five-parameter with late distortion removal
//                 (f, Tz, kappa1, Cx, Cy; R, Tx, Ty re-derived from the radial alignment
//                 at every evaluation), five-parameter with early distortion removal,
//                 everything but the image centre, everything;
//   non-coplanar: three-parameter (after the radial alignment, which gives sx), all
//                 but the image centre (with sx), everything.
// The five-parameter stages leave R, Tx, Ty at lmdif's last evaluation, and the next
// stage starts there: we keep that too. lmdif is cminpack's (a faithful C port of
// MINPACK), so the sequence of trial points is MINPACK's.
//
// ftol = 1e-5 stops these runs early in the long f-Tz valley of Willson's data (the cost
// keeps falling by parts in 10^4): calibrate.h's Ceres optimisation, started from here,
// reaches the true minimum. Both are offered (TsaiOptions::solver, refine).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "ocelli/calib/correspondences.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct TsaiSensor;

struct WillsonTsaiResult {
  double f = 0, kappa1 = 0, cx = 0, cy = 0, sx = 1;
  Eigen::Vector3d angles = Eigen::Vector3d::Zero();  // Rx, Ry, Rz (radians)
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();   // WillsonRotation(angles)
  Eigen::Vector3d T = Eigen::Vector3d::Zero();
  // The three-parameter stage (Willson's basic calibration, image centre fixed).
  double basic_f = 0, basic_kappa1 = 0, basic_tz = 0, basic_sx = 1;
  Eigen::Matrix3d basic_R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d basic_T = Eigen::Vector3d::Zero();
  std::vector<int> lmdif_info;         // MINPACK's info of each stage run
  std::vector<int> lmdif_evaluations;  // function evaluations of each
};

// One view; coplanar data lie on z = 0. (cx0, cy0): the image centre of the radial
// alignment stage (Willson's camera constants; his Photometrics Star I: 258, 204);
// sx0: the scale factor the stage starts from (1). full = false stops after the
// three-parameter stage. Errors: Degenerate for a singular linear stage or a target
// behind the camera (his "possible handedness problem"), InvalidArgument for bad input.
Result<WillsonTsaiResult> CalibrateTsaiWillson(const ViewCorrespondences& view, bool coplanar,
                                               const TsaiSensor& sensor, double cx0, double cy0,
                                               double sx0 = 1.0, bool full = true);

}  // namespace ocelli
