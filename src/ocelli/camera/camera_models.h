// Camera models: the mapping between a point in camera coordinates and a pixel.
//
// Conventions (for every model):
//   - camera frame: x right, y down, z forward (OpenCV); a point p_in_cam = (x, y, z).
//   - pixels: (u, v) of the image as captured (distorted), origin at the centre of the
//     top-left pixel, u to the right, v down.
//   - ImgFromCam(p_in_cam) -> (u, v); CamFromImg(u, v) -> (x/z, y/z), the normalised
//     undistorted ray through the pixel.
//   - Every model is a struct with kNumParams, kName, a templated ImgFromCam (so Ceres
//     can autodiff it) and CamFromImg (closed form where it exists, else iterated to
//     1e-10 px). To add a model: write the struct, add it to CameraModelId and to the
//     switch in OCELLI_CAMERA_MODEL_CASES below.
//
// Parameter layouts:
//   pinhole        fx, fy, cx, cy
//   zhang          alpha, beta, gamma, u0, v0, k1, k2
//                  Zhang (2000) eq. (11): distortion from ideal to real normalised
//                  coordinates, x_d = x (1 + k1 r^2 + k2 r^4), then
//                  u = u0 + alpha x_d + gamma y_d, v = v0 + beta y_d.
//   zhang_inverse  alpha, beta, gamma, u0, v0, k1, k2
//                  The papers' "modified radial model" (Uttamang & Sangveraphunsiri 2007):
//                  the same polynomial mapping real (distorted) to ideal coordinates,
//                  x = x_d (1 + k1 r_d^2 + k2 r_d^4), so CamFromImg (the reconstruction
//                  direction) is closed form and ImgFromCam is iterated.
//   opencv         fx, fy, cx, cy, k1, k2, p1, p2, k3 (Brown-Conrady, as cv::projectPoints)
//   tsai           f_mm, kappa1, cx, cy, sx, dx_mm, dy_mm, ncx, nfx
//                  Tsai (1987) as implemented by Willson (tsai-3.0b3): sensor plane in mm,
//                  undistorted X_u = f x/z; distorted X_d with X_u = X_d (1 + kappa1 r_d^2),
//                  r_d^2 = X_d^2 + Y_d^2 (mm^2); pixel X_f = sx X_d / dpx + cx,
//                  Y_f = Y_d / dpy + cy, with dpx = dx ncx / nfx and dpy = dy.
//                  dx, dy, ncx, nfx are sensor constants, fixed during calibration.
#pragma once

#include <cmath>
#include <string_view>
#include <vector>

namespace ocelli {

enum class CameraModelId { kPinhole = 0, kZhang = 1, kZhangInverse = 2, kOpenCV = 3, kTsai = 4 };

namespace camera_internal {

// Solves r = rd * (1 + a rd^2 + b rd^4) for rd >= 0 by Newton's method, starting at r.
// Templated so Ceres Jets flow through (derivatives are those of the converged root).
template <typename T>
T InvertRadialPolynomial(const T& r, const T& a, const T& b) {
  using std::abs;
  T rd = r;
  for (int it = 0; it < 50; ++it) {
    const T rd2 = rd * rd;
    const T f = rd * (T(1) + a * rd2 + b * rd2 * rd2) - r;
    const T df = T(1) + T(3) * a * rd2 + T(5) * b * rd2 * rd2;
    const T step = f / df;
    rd = rd - step;
    if (abs(step) < T(1e-15) * (T(1) + abs(rd))) break;
  }
  return rd;
}

// Undoes a forward distortion `distort` (normalised -> normalised distorted) by Newton
// with a numeric Jacobian: finds (x, y) with distort(x, y) = (xd, yd).
template <typename Distort>
void UndistortIterative(const Distort& distort, double xd, double yd, double* x, double* y) {
  double ux = xd, uy = yd;
  for (int it = 0; it < 100; ++it) {
    double dx0, dy0;
    distort(ux, uy, &dx0, &dy0);
    const double rx = dx0 - xd, ry = dy0 - yd;
    const double h = 1e-7;
    double ax, ay, bx, by;
    distort(ux + h, uy, &ax, &ay);
    distort(ux, uy + h, &bx, &by);
    const double j00 = (ax - dx0) / h, j10 = (ay - dy0) / h;
    const double j01 = (bx - dx0) / h, j11 = (by - dy0) / h;
    const double det = j00 * j11 - j01 * j10;
    if (std::abs(det) < 1e-300) break;
    const double sx = (j11 * rx - j01 * ry) / det;
    const double sy = (-j10 * rx + j00 * ry) / det;
    ux -= sx;
    uy -= sy;
    if (std::abs(sx) + std::abs(sy) < 1e-16) break;
  }
  *x = ux;
  *y = uy;
}

}  // namespace camera_internal

struct PinholeModel {
  static constexpr CameraModelId kId = CameraModelId::kPinhole;
  static constexpr int kNumParams = 4;
  static constexpr std::string_view kName = "pinhole";

  template <typename T>
  static void ImgFromCam(const T* p, const T& x, const T& y, const T& z, T* u, T* v) {
    *u = p[0] * x / z + p[2];
    *v = p[1] * y / z + p[3];
  }
  static void CamFromImg(const double* p, double u, double v, double* x, double* y) {
    *x = (u - p[2]) / p[0];
    *y = (v - p[3]) / p[1];
  }
};

struct ZhangModel {
  static constexpr CameraModelId kId = CameraModelId::kZhang;
  static constexpr int kNumParams = 7;
  static constexpr std::string_view kName = "zhang";

  template <typename T>
  static void Distort(const T* p, const T& x, const T& y, T* xd, T* yd) {
    const T r2 = x * x + y * y;
    const T s = T(1) + p[5] * r2 + p[6] * r2 * r2;
    *xd = x * s;
    *yd = y * s;
  }
  template <typename T>
  static void ImgFromCam(const T* p, const T& x, const T& y, const T& z, T* u, T* v) {
    T xd, yd;
    Distort(p, x / z, y / z, &xd, &yd);
    *u = p[3] + p[0] * xd + p[2] * yd;
    *v = p[4] + p[1] * yd;
  }
  static void CamFromImg(const double* p, double u, double v, double* x, double* y) {
    const double yd = (v - p[4]) / p[1];
    const double xd = (u - p[3] - p[2] * yd) / p[0];
    // Radial only: the direction is kept, so invert the radius in closed-form Newton.
    const double rd = std::sqrt(xd * xd + yd * yd);
    if (rd < 1e-300) {
      *x = xd;
      *y = yd;
      return;
    }
    // rd = r (1 + k1 r^2 + k2 r^4): the same polynomial as InvertRadialPolynomial.
    const double r = camera_internal::InvertRadialPolynomial(rd, p[5], p[6]);
    *x = xd * r / rd;
    *y = yd * r / rd;
  }
};

struct ZhangInverseModel {
  static constexpr CameraModelId kId = CameraModelId::kZhangInverse;
  static constexpr int kNumParams = 7;
  static constexpr std::string_view kName = "zhang_inverse";

  template <typename T>
  static void ImgFromCam(const T* p, const T& x, const T& y, const T& z, T* u, T* v) {
    using std::sqrt;
    const T xn = x / z, yn = y / z;
    const T r2 = xn * xn + yn * yn;
    T xd = xn, yd = yn;
    if (r2 > T(0)) {
      const T r = sqrt(r2);
      const T rd = camera_internal::InvertRadialPolynomial(r, p[5], p[6]);
      xd = xn * rd / r;
      yd = yn * rd / r;
    }
    *u = p[3] + p[0] * xd + p[2] * yd;
    *v = p[4] + p[1] * yd;
  }
  static void CamFromImg(const double* p, double u, double v, double* x, double* y) {
    const double yd = (v - p[4]) / p[1];
    const double xd = (u - p[3] - p[2] * yd) / p[0];
    const double r2 = xd * xd + yd * yd;
    const double s = 1 + p[5] * r2 + p[6] * r2 * r2;
    *x = xd * s;
    *y = yd * s;
  }
};

struct OpenCVModel {
  static constexpr CameraModelId kId = CameraModelId::kOpenCV;
  static constexpr int kNumParams = 9;
  static constexpr std::string_view kName = "opencv";

  template <typename T>
  static void Distort(const T* p, const T& x, const T& y, T* xd, T* yd) {
    const T k1 = p[4], k2 = p[5], p1 = p[6], p2 = p[7], k3 = p[8];
    const T r2 = x * x + y * y;
    const T radial = T(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
    *xd = x * radial + T(2) * p1 * x * y + p2 * (r2 + T(2) * x * x);
    *yd = y * radial + p1 * (r2 + T(2) * y * y) + T(2) * p2 * x * y;
  }
  template <typename T>
  static void ImgFromCam(const T* p, const T& x, const T& y, const T& z, T* u, T* v) {
    T xd, yd;
    Distort(p, x / z, y / z, &xd, &yd);
    *u = p[0] * xd + p[2];
    *v = p[1] * yd + p[3];
  }
  static void CamFromImg(const double* p, double u, double v, double* x, double* y) {
    const double xd = (u - p[2]) / p[0], yd = (v - p[3]) / p[1];
    camera_internal::UndistortIterative(
        [p](double a, double b, double* c, double* d) { Distort(p, a, b, c, d); }, xd, yd, x, y);
  }
};

struct TsaiModel {
  static constexpr CameraModelId kId = CameraModelId::kTsai;
  static constexpr int kNumParams = 9;
  static constexpr std::string_view kName = "tsai";
  // Indices of the parameters, for readability where they are used by name.
  enum { kF = 0, kKappa1, kCx, kCy, kSx, kDx, kDy, kNcx, kNfx };

  template <typename T>
  static void ImgFromCam(const T* p, const T& x, const T& y, const T& z, T* u, T* v) {
    using std::sqrt;
    const T xu = p[kF] * x / z, yu = p[kF] * y / z;
    const T ru = sqrt(xu * xu + yu * yu);
    T xd = xu, yd = yu;
    if (ru > T(0)) {
      const T rd = camera_internal::InvertRadialPolynomial(ru, p[kKappa1], T(0));
      xd = xu * rd / ru;
      yd = yu * rd / ru;
    }
    const T dpx = p[kDx] * p[kNcx] / p[kNfx];
    *u = p[kSx] * xd / dpx + p[kCx];
    *v = yd / p[kDy] + p[kCy];
  }
  static void CamFromImg(const double* p, double u, double v, double* x, double* y) {
    const double dpx = p[kDx] * p[kNcx] / p[kNfx];
    const double xd = (u - p[kCx]) * dpx / p[kSx];
    const double yd = (v - p[kCy]) * p[kDy];
    const double s = 1 + p[kKappa1] * (xd * xd + yd * yd);
    *x = xd * s / p[kF];
    *y = yd * s / p[kF];
  }
};

#define OCELLI_CAMERA_MODEL_CASES(MACRO) \
  MACRO(PinholeModel)                    \
  MACRO(ZhangModel)                      \
  MACRO(ZhangInverseModel)               \
  MACRO(OpenCVModel)                     \
  MACRO(TsaiModel)

int CameraModelNumParams(CameraModelId id);
// Names of the parameters in layout order (as written in rig files).
const std::vector<std::string_view>& CameraModelParamNames(CameraModelId id);
std::string_view CameraModelName(CameraModelId id);
// Accepts the names above; false if unknown.
bool CameraModelFromName(std::string_view name, CameraModelId* id);

// Dispatch on a runtime model id; templated on the scalar for autodiff.
template <typename T>
void CameraModelImgFromCam(CameraModelId id, const T* params, const T& x, const T& y, const T& z,
                           T* u, T* v) {
  switch (id) {
#define OCELLI_CASE(M)                    \
  case M::kId:                            \
    M::ImgFromCam(params, x, y, z, u, v); \
    return;
    OCELLI_CAMERA_MODEL_CASES(OCELLI_CASE)
#undef OCELLI_CASE
  }
}

void CameraModelCamFromImg(CameraModelId id, const double* params, double u, double v, double* x,
                           double* y);

}  // namespace ocelli
