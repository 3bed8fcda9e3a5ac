#include "ocelli/calib/tsai_willson.h"

#include <cminpack.h>

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <functional>
#include <string>

#include "ocelli/calib/tsai.h"

namespace ocelli {

namespace {

// Willson's cal_main.h: the lmdif settings of every stage.
constexpr double kFtol = 1e-5;
constexpr double kXtol = 1e-7;
constexpr double kGtol = 0.0;
constexpr double kEpsfcn = 1e-16;  // below machine epsilon: lmdif steps by sqrt(eps)
constexpr int kMode = 1;           // variables scaled internally
constexpr double kFactor = 100.0;
constexpr double kEpsilon = 1e-8;  // his test for a vanishing stage-1 coefficient

// Willson's global state (camera parameters cp, calibration constants cc, and the work
// arrays Xd, Yd, r_squared, U) as one object, so each stage reads and leaves what his does.
class WillsonState {
 public:
  WillsonState(const ViewCorrespondences& v, const TsaiSensor& s, double cx, double cy, double sx)
      : v_(v), dpx_(s.dpx()), dpy_(s.dpy()), cx_(cx), cy_(cy), sx_(sx) {
    const size_t n = v.points.size();
    xd_.resize(n);
    yd_.resize(n);
    r2_.resize(n);
  }

  bool failed() const { return !error_.empty(); }
  const std::string& error() const { return error_; }
  void Fail(const std::string& e) {
    if (error_.empty()) error_ = e;
  }

  // --- Radial alignment (stage 1) --------------------------------------------------------
  void ComputeXdYd() {
    for (size_t i = 0; i < xd_.size(); ++i) {
      xd_[i] = dpx_ * (v_.pixels[i].x() - cx_) / sx_;
      yd_[i] = dpy_ * (v_.pixels[i].y() - cy_);
      r2_[i] = xd_[i] * xd_[i] + yd_[i] * yd_[i];
    }
  }

  // Xd, Yd corrected by the current kappa1 (Willson's distorted_to_undistorted_sensor_coord).
  void RemoveDistortion() {
    for (size_t i = 0; i < xd_.size(); ++i) {
      const double s = 1 + kappa1_ * (xd_[i] * xd_[i] + yd_[i] * yd_[i]);
      xd_[i] *= s;
      yd_[i] *= s;
      r2_[i] = xd_[i] * xd_[i] + yd_[i] * yd_[i];
    }
  }

  // The linear system of the radial alignment constraint, 5 (coplanar) or 7 unknowns.
  void ComputeU(bool coplanar) {
    const int n = static_cast<int>(xd_.size()), k = coplanar ? 5 : 7;
    Eigen::MatrixXd M(n, k);
    Eigen::VectorXd b(n);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d& p = v_.points[i];
      if (coplanar) {
        M.row(i) << yd_[i] * p.x(), yd_[i] * p.y(), yd_[i], -xd_[i] * p.x(), -xd_[i] * p.y();
      } else {
        M.row(i) << yd_[i] * p.x(), yd_[i] * p.y(), yd_[i] * p.z(), yd_[i], -xd_[i] * p.x(),
            -xd_[i] * p.y(), -xd_[i] * p.z();
      }
      b(i) = xd_[i];
    }
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(M);
    if (qr.rank() < k) {
      Fail(coplanar ? "the radial alignment system is singular (points through the image centre?)"
                    : "the radial alignment system is singular (are the points coplanar?)");
      return;
    }
    const Eigen::VectorXd a = qr.solve(b);
    for (int j = 0; j < k; ++j) u_[j] = a(j);
  }

  int FarPoint() const {
    int far = 0;
    double d = 0;
    for (size_t i = 0; i < r2_.size(); ++i) {
      if (r2_[i] > d) {
        d = r2_[i];
        far = static_cast<int>(i);
      }
    }
    return far;
  }

  void CoplanarTxTy() {
    const double r1p = u_[0], r2p = u_[1], r4p = u_[3], r5p = u_[4];
    double ty2;
    if (std::abs(r1p) < kEpsilon && std::abs(r2p) < kEpsilon) {
      ty2 = 1 / (r4p * r4p + r5p * r5p);
    } else if (std::abs(r4p) < kEpsilon && std::abs(r5p) < kEpsilon) {
      ty2 = 1 / (r1p * r1p + r2p * r2p);
    } else if (std::abs(r1p) < kEpsilon && std::abs(r4p) < kEpsilon) {
      ty2 = 1 / (r2p * r2p + r5p * r5p);
    } else if (std::abs(r2p) < kEpsilon && std::abs(r5p) < kEpsilon) {
      ty2 = 1 / (r1p * r1p + r4p * r4p);
    } else {
      const double sr = r1p * r1p + r2p * r2p + r4p * r4p + r5p * r5p;
      const double d = r1p * r5p - r4p * r2p;
      ty2 = (sr - std::sqrt(sr * sr - 4 * d * d)) / (2 * d * d);
    }
    const int k = FarPoint();
    double ty = std::sqrt(ty2);
    const Eigen::Vector3d& p = v_.points[k];
    const double x = u_[0] * ty * p.x() + u_[1] * ty * p.y() + u_[2] * ty;
    const double y = u_[3] * ty * p.x() + u_[4] * ty * p.y() + ty;
    if (std::signbit(x) != std::signbit(xd_[k]) || std::signbit(y) != std::signbit(yd_[k]))
      ty = -ty;
    tx_ = u_[2] * ty;
    ty_ = ty;
  }

  void CoplanarR() {
    const double r1 = u_[0] * ty_, r2 = u_[1] * ty_, r4 = u_[3] * ty_, r5 = u_[4] * ty_;
    const double r3 = std::sqrt(std::max(0.0, 1 - r1 * r1 - r2 * r2));
    double r6 = std::sqrt(std::max(0.0, 1 - r4 * r4 - r5 * r5));
    if (!std::signbit(r1 * r4 + r2 * r5)) r6 = -r6;
    r_ = {r1, r2, r3, r4, r5, r6, r2 * r6 - r3 * r5, r3 * r4 - r1 * r6, r1 * r5 - r2 * r4};
    SolveRpy();
  }

  void NonCoplanarTxTy() {
    const double ty2 = 1 / (u_[4] * u_[4] + u_[5] * u_[5] + u_[6] * u_[6]);
    const int k = FarPoint();
    double ty = std::sqrt(ty2);
    const Eigen::Vector3d& p = v_.points[k];
    const double x = u_[0] * ty * p.x() + u_[1] * ty * p.y() + u_[2] * ty * p.z() + u_[3] * ty;
    const double y = u_[4] * ty * p.x() + u_[5] * ty * p.y() + u_[6] * ty * p.z() + ty;
    if (std::signbit(x) != std::signbit(xd_[k]) || std::signbit(y) != std::signbit(yd_[k]))
      ty = -ty;
    tx_ = u_[3] * ty;
    ty_ = ty;
  }

  void NonCoplanarSx() {
    sx_ = std::sqrt(u_[0] * u_[0] + u_[1] * u_[1] + u_[2] * u_[2]) * std::abs(ty_);
  }

  // Angles from the stage-1 rows, then an orthonormal R from the angles.
  void NonCoplanarBetterR() {
    const double r1 = u_[0] * ty_ / sx_, r2 = u_[1] * ty_ / sx_, r3 = u_[2] * ty_ / sx_;
    const double r4 = u_[4] * ty_, r5 = u_[5] * ty_, r6 = u_[6] * ty_;
    const double r7 = r2 * r6 - r3 * r5;
    rz_ = std::atan2(r4, r1);
    const double sg = std::sin(rz_), cg = std::cos(rz_);
    ry_ = std::atan2(-r7, r1 * cg + r4 * sg);
    rx_ = std::atan2(r3 * sg - r6 * cg, r5 * cg - r2 * sg);
    ApplyRpy();
  }

  // Willson's solve_RPY_transform: the angles read from r (not re-orthonormalised).
  void SolveRpy() {
    rz_ = std::atan2(r_[3], r_[0]);
    const double sg = std::sin(rz_), cg = std::cos(rz_);
    ry_ = std::atan2(-r_[6], r_[0] * cg + r_[3] * sg);
    rx_ = std::atan2(r_[2] * sg - r_[5] * cg, r_[4] * cg - r_[1] * sg);
  }

  void ApplyRpy() {
    const Eigen::Matrix3d R = WillsonRotation(rx_, ry_, rz_);
    for (int k = 0; k < 9; ++k) r_[k] = R(k / 3, k % 3);
  }

  // f and Tz ignoring distortion; kappa1 reset to 0 (the assumption made).
  void ApproximateFTz() {
    const int n = static_cast<int>(xd_.size());
    Eigen::MatrixXd M(n, 2);
    Eigen::VectorXd b(n);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d& p = v_.points[i];
      M(i, 0) = r_[3] * p.x() + r_[4] * p.y() + r_[5] * p.z() + ty_;
      M(i, 1) = -yd_[i];
      b(i) = (r_[6] * p.x() + r_[7] * p.y() + r_[8] * p.z()) * yd_[i];
    }
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(M);
    if (qr.rank() < 2) {
      Fail("f and Tz: singular system");
      return;
    }
    const Eigen::Vector2d a = qr.solve(b);
    f_ = a(0);
    tz_ = a(1);
    kappa1_ = 0;
  }

  // ApproximateFTz, and with the other root of the rotation's third column if f < 0.
  void ApproximateFTzWithFlip() {
    ApproximateFTz();
    if (f_ < 0) {
      r_[2] = -r_[2];
      r_[5] = -r_[5];
      r_[6] = -r_[6];
      r_[7] = -r_[7];
      SolveRpy();
      ApproximateFTz();
      if (f_ < 0) Fail("f < 0 for both roots of the rotation: a handedness problem with the data");
    }
  }

  // Undistorted sensor-plane residual of point i for the camera-frame point (xc, yc, zc)
  // and the measured (xd, yd) corrected by kappa1.
  static double Residual(double f, double xc, double yc, double zc, double xd, double yd,
                         double kappa1) {
    const double s = 1 + kappa1 * (xd * xd + yd * yd);
    return std::hypot(f * xc / zc - xd * s, f * yc / zc - yd * s);
  }

  Eigen::Vector3d CamPoint(const std::array<double, 9>& r, double tx, double ty, double tz,
                           size_t i) const {
    const Eigen::Vector3d& p = v_.points[i];
    return {r[0] * p.x() + r[1] * p.y() + r[2] * p.z() + tx,
            r[3] * p.x() + r[4] * p.y() + r[5] * p.z() + ty,
            r[6] * p.x() + r[7] * p.y() + r[8] * p.z() + tz};
  }

  size_t size() const { return xd_.size(); }

  const ViewCorrespondences& v_;
  const double dpx_, dpy_;
  double cx_, cy_, sx_;               // cp.Cx, cp.Cy, cp.sx
  std::array<double, 9> r_ = {};      // cc.r1 .. r9
  double rx_ = 0, ry_ = 0, rz_ = 0;   // cc.Rx, Ry, Rz
  double tx_ = 0, ty_ = 0, tz_ = 0;   // cc.Tx, Ty, Tz
  double f_ = 0, kappa1_ = 0;         // cc.f, cc.kappa1
  std::vector<double> xd_, yd_, r2_;  // Xd, Yd, r_squared
  std::array<double, 7> u_ = {};      // U
  std::string error_;
};

// One lmdif run with Willson's settings. fn(x, residuals) returns false to abort.
struct LmdifRun {
  int info = 0;
  int nfev = 0;
};

LmdifRun Lmdif(int m, std::vector<double>* x,
               const std::function<bool(const double*, double*)>& fn) {
  const int n = static_cast<int>(x->size());
  std::vector<double> fvec(m), diag(n), fjac(static_cast<size_t>(m) * n), qtf(n), wa1(n), wa2(n),
      wa3(n), wa4(m);
  std::vector<int> ipvt(n);
  auto trampoline = [](void* p, int, int, const double* xx, double* fv, int) -> int {
    const auto& f = *static_cast<const std::function<bool(const double*, double*)>*>(p);
    return f(xx, fv) ? 0 : -1;
  };
  LmdifRun run;
  run.info = lmdif(trampoline, const_cast<std::function<bool(const double*, double*)>*>(&fn), m, n,
                   x->data(), fvec.data(), kFtol, kXtol, kGtol, 1000 * n, kEpsfcn, diag.data(),
                   kMode, kFactor, 0, &run.nfev, fjac.data(), m, ipvt.data(), qtf.data(),
                   wa1.data(), wa2.data(), wa3.data(), wa4.data());
  return run;
}

}  // namespace

Result<WillsonTsaiResult> CalibrateTsaiWillson(const ViewCorrespondences& view, bool coplanar,
                                               const TsaiSensor& sensor, double cx0, double cy0,
                                               double sx0, bool full) {
  if (std::string e = sensor.Validate(); !e.empty())
    return Status::InvalidArgument("tsai sensor: " + e);
  const int m = static_cast<int>(view.points.size());
  if (m != static_cast<int>(view.pixels.size())) {
    return Status::InvalidArgument(view.name + ": points and pixels differ in number");
  }
  if (m < (coplanar ? 6 : 8)) {
    return Status::InvalidArgument(view.name + ": too few points for Tsai's method (" +
                                   std::to_string(m) + ")");
  }
  WillsonState s(view, sensor, cx0, cy0, sx0);
  WillsonTsaiResult out;
  auto record = [&](const LmdifRun& r) {
    out.lmdif_info.push_back(r.info);
    out.lmdif_evaluations.push_back(r.nfev);
  };
  auto failed = [&]() -> Status {
    return Status::Degenerate(view.name + ": Tsai (Willson's stages): " + s.error());
  };

  // Three-parameter stage: radial alignment with the image centre fixed, then f, Tz,
  // kappa1 by lmdif with R, Tx, Ty (and Xd, Yd) held.
  s.ComputeXdYd();
  s.ComputeU(coplanar);
  if (s.failed()) return failed();
  if (coplanar) {
    s.CoplanarTxTy();
    s.CoplanarR();
  } else {
    s.NonCoplanarTxTy();
    s.NonCoplanarSx();
    s.ComputeXdYd();  // with the new sx
    s.NonCoplanarBetterR();
  }
  s.ApproximateFTzWithFlip();
  if (s.failed()) return failed();
  {
    std::vector<double> x = {s.f_, s.tz_, s.kappa1_};
    record(Lmdif(m, &x, [&](const double* p, double* err) {
      for (size_t i = 0; i < s.size(); ++i) {
        const Eigen::Vector3d c = s.CamPoint(s.r_, s.tx_, s.ty_, p[1], i);
        err[i] = WillsonState::Residual(p[0], c.x(), c.y(), c.z(), s.xd_[i], s.yd_[i], p[2]);
      }
      return true;
    }));
    s.f_ = x[0];
    s.tz_ = x[1];
    s.kappa1_ = x[2];
  }
  out.basic_f = s.f_;
  out.basic_kappa1 = s.kappa1_;
  out.basic_tz = s.tz_;
  out.basic_sx = s.sx_;
  // The basic result as a rotation (the stage used the raw rows). The stages after it
  // start from the angles (or re-derive the rows), so rebuilding r here changes nothing.
  s.ApplyRpy();
  out.basic_R = WillsonRotation(s.rx_, s.ry_, s.rz_);
  out.basic_T = Eigen::Vector3d(s.tx_, s.ty_, s.tz_);
  if (full && coplanar) {
    // Five parameters (f, Tz, kappa1, Cx, Cy): R, Tx, Ty re-derived at every evaluation
    // from the radial alignment with the trial image centre, the distortion removed late
    // (in the residual) and then early (from Xd, Yd before the radial alignment; the
    // flip test in between resets kappa1, as his does).
    auto five_parameter_stage = [&](bool early) {
      std::vector<double> x = {s.f_, s.tz_, s.kappa1_, s.cx_, s.cy_};
      record(Lmdif(m, &x, [&](const double* p, double* err) {
        if (early) s.kappa1_ = p[2];
        s.cx_ = p[3];
        s.cy_ = p[4];
        s.ComputeXdYd();
        if (early) s.RemoveDistortion();
        s.ComputeU(true);
        s.CoplanarTxTy();
        s.CoplanarR();
        s.ApproximateFTzWithFlip();
        if (s.failed()) return false;
        for (size_t i = 0; i < s.size(); ++i) {
          const Eigen::Vector3d c = s.CamPoint(s.r_, s.tx_, s.ty_, p[1], i);
          err[i] = WillsonState::Residual(p[0], c.x(), c.y(), c.z(), s.xd_[i], s.yd_[i],
                                          early ? 0.0 : p[2]);
        }
        return true;
      }));
      s.f_ = x[0];
      s.tz_ = x[1];
      s.kappa1_ = x[2];
      s.cx_ = x[3];
      s.cy_ = x[4];
    };
    five_parameter_stage(false);
    if (s.failed()) return failed();
    five_parameter_stage(true);
    if (s.failed()) return failed();
  }

  if (full) {
    // Everything but the image centre (non-coplanar: with sx), then everything. The
    // residual corrects the measurement with the trial kappa1, Cx, Cy, sx.
    auto pose_stage = [&](bool with_centre) {
      std::vector<double> x = {s.rx_, s.ry_, s.rz_, s.tx_, s.ty_, s.tz_, s.kappa1_, s.f_};
      if (!coplanar) x.push_back(s.sx_);
      if (with_centre) {
        x.push_back(s.cx_);
        x.push_back(s.cy_);
      }
      const int base = coplanar ? 8 : 9;
      record(Lmdif(m, &x, [&](const double* p, double* err) {
        const Eigen::Matrix3d R = WillsonRotation(p[0], p[1], p[2]);
        std::array<double, 9> r;
        for (int k = 0; k < 9; ++k) r[k] = R(k / 3, k % 3);
        const double sx = coplanar ? s.sx_ : p[8];
        const double cx = with_centre ? p[base] : s.cx_, cy = with_centre ? p[base + 1] : s.cy_;
        for (size_t i = 0; i < s.size(); ++i) {
          const Eigen::Vector3d c = s.CamPoint(r, p[3], p[4], p[5], i);
          const double xd = s.dpx_ * (view.pixels[i].x() - cx) / sx;
          const double yd = s.dpy_ * (view.pixels[i].y() - cy);
          err[i] = WillsonState::Residual(p[7], c.x(), c.y(), c.z(), xd, yd, p[6]);
        }
        return true;
      }));
      s.rx_ = x[0];
      s.ry_ = x[1];
      s.rz_ = x[2];
      s.ApplyRpy();
      s.tx_ = x[3];
      s.ty_ = x[4];
      s.tz_ = x[5];
      s.kappa1_ = x[6];
      s.f_ = x[7];
      if (!coplanar) s.sx_ = x[8];
      if (with_centre) {
        s.cx_ = x[base];
        s.cy_ = x[base + 1];
      }
    };
    pose_stage(false);
    pose_stage(true);
  }

  out.f = s.f_;
  out.kappa1 = s.kappa1_;
  out.cx = s.cx_;
  out.cy = s.cy_;
  out.sx = s.sx_;
  out.angles = Eigen::Vector3d(s.rx_, s.ry_, s.rz_);
  out.R = WillsonRotation(s.rx_, s.ry_, s.rz_);
  out.T = Eigen::Vector3d(s.tx_, s.ty_, s.tz_);
  if (!full) {
    out.R = out.basic_R;
    out.T = out.basic_T;
  }
  for (double v : {out.f, out.kappa1, out.cx, out.cy, out.sx, out.T.x(), out.T.y(), out.T.z()}) {
    if (!std::isfinite(v))
      return Status::Degenerate(view.name + ": Tsai (Willson's stages) diverged");
  }
  if (!(out.f > 0)) return Status::Degenerate(view.name + ": Tsai (Willson's stages) gives f <= 0");
  return out;
}

}  // namespace ocelli
