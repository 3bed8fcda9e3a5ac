#include "ocelli/camera/camera_models.h"

#include "ocelli/util/check.h"

namespace ocelli {

int CameraModelNumParams(CameraModelId id) {
  switch (id) {
#define OCELLI_CASE(M) \
  case M::kId:         \
    return M::kNumParams;
    OCELLI_CAMERA_MODEL_CASES(OCELLI_CASE)
#undef OCELLI_CASE
  }
  OCELLI_CHECK_MSG(false, "unknown camera model " << static_cast<int>(id));
}

std::string_view CameraModelName(CameraModelId id) {
  switch (id) {
#define OCELLI_CASE(M) \
  case M::kId:         \
    return M::kName;
    OCELLI_CAMERA_MODEL_CASES(OCELLI_CASE)
#undef OCELLI_CASE
  }
  OCELLI_CHECK_MSG(false, "unknown camera model " << static_cast<int>(id));
}

const std::vector<std::string_view>& CameraModelParamNames(CameraModelId id) {
  static const std::vector<std::string_view> kPinhole = {"fx", "fy", "cx", "cy"};
  static const std::vector<std::string_view> kZhang = {"alpha", "beta", "gamma", "u0",
                                                       "v0",    "k1",   "k2"};
  static const std::vector<std::string_view> kOpenCV = {"fx", "fy", "cx", "cy", "k1",
                                                        "k2", "p1", "p2", "k3"};
  static const std::vector<std::string_view> kTsai = {"f_mm",  "kappa1", "cx",  "cy", "sx",
                                                      "dx_mm", "dy_mm",  "ncx", "nfx"};
  switch (id) {
    case CameraModelId::kPinhole:
      return kPinhole;
    case CameraModelId::kZhang:
    case CameraModelId::kZhangInverse:
      return kZhang;
    case CameraModelId::kOpenCV:
      return kOpenCV;
    case CameraModelId::kTsai:
      return kTsai;
  }
  OCELLI_CHECK_MSG(false, "unknown camera model " << static_cast<int>(id));
}

bool CameraModelFromName(std::string_view name, CameraModelId* id) {
#define OCELLI_CASE(M)    \
  if (name == M::kName) { \
    *id = M::kId;         \
    return true;          \
  }
  OCELLI_CAMERA_MODEL_CASES(OCELLI_CASE)
#undef OCELLI_CASE
  return false;
}

void CameraModelCamFromImg(CameraModelId id, const double* params, double u, double v, double* x,
                           double* y) {
  switch (id) {
#define OCELLI_CASE(M)                 \
  case M::kId:                         \
    M::CamFromImg(params, u, v, x, y); \
    return;
    OCELLI_CAMERA_MODEL_CASES(OCELLI_CASE)
#undef OCELLI_CASE
  }
  OCELLI_CHECK_MSG(false, "unknown camera model " << static_cast<int>(id));
}

}  // namespace ocelli
