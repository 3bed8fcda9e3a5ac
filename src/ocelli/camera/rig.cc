#include "ocelli/camera/rig.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <sstream>
#include <system_error>

#include "ocelli/util/atomic_file.h"
#include "ocelli/util/input_file.h"
#include "ocelli/util/limits.h"

namespace ocelli {

const Camera* Rig::Find(CameraId id) const {
  const int i = IndexOf(id);
  return i < 0 ? nullptr : &cameras[i];
}

int Rig::IndexOf(CameraId id) const {
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].camera_id == id) return static_cast<int>(i);
  }
  return -1;
}

namespace {

// The largest matrix a rig file holds is 4x4 (cam_from_world); distortion vectors have
// at most 14 coefficients (OpenCV's rational + thin prism + tilted model).
constexpr int kMaxMatrixSide = 16;
// A rig of kMaxCameras cameras is ~100 KB; anything far larger is not a rig.
constexpr std::uintmax_t kMaxRigFileBytes = 16u << 20;

// The file is parsed with yaml-cpp, not cv::FileStorage: OpenCV 4.6's YAML parser does
// not return on some malformed files (a 52-byte one found by fuzz/rig_yaml_fuzzer),
// and a reader of user files must end. OpenCV's dialect is plain YAML to yaml-cpp: the
// "%YAML:1.0" line is an unknown directive it skips, "!!opencv-matrix" a tag.

// A scalar as T (int, double, std::string); false, *out untouched, for anything else
// (absent, a list, "ten" for a number, 2^40 for an int).
template <typename T>
bool As(const YAML::Node& n, T* out) {
  if (!n.IsDefined() || !n.IsScalar()) return false;
  try {
    *out = n.as<T>();
    return true;
  } catch (const YAML::Exception&) {
    return false;
  }
}

bool Has(const YAML::Node& map, const char* key) {
  return map.IsMap() && map[key].IsDefined() && !map[key].IsNull();
}

std::string Where(const std::string& path, int index, const YAML::Node& cam) {
  std::ostringstream os;
  os << path << ": camera ";
  int id = 0;
  if (cam.IsMap() && As<int>(cam["id"], &id)) {
    os << id;
  } else {
    os << "#" << index;
  }
  return os.str();
}

// An OpenCV matrix node ({rows, cols, dt, data}, row-major), `rows` x `cols` when they
// are positive.
Status ReadMatrix(const YAML::Node& node, const std::string& where, const char* key, int rows,
                  int cols, Eigen::MatrixXd* out) {
  if (!Has(node, key)) return Status::InvalidArgument(where + ": missing key '" + key + "'");
  const YAML::Node mat = node[key];
  int file_rows = 0, file_cols = 0;
  if (!mat.IsMap() || !As<int>(mat["rows"], &file_rows) || !As<int>(mat["cols"], &file_cols) ||
      !mat["data"].IsSequence()) {
    return Status::InvalidArgument(where + ": key '" + key +
                                   "' is not a matrix (!!opencv-matrix with rows, cols, dt, data)");
  }
  if (file_rows < 1 || file_rows > kMaxMatrixSide || file_cols < 1 || file_cols > kMaxMatrixSide ||
      mat["data"].size() != static_cast<size_t>(file_rows) * static_cast<size_t>(file_cols)) {
    std::ostringstream os;
    os << where << ": key '" << key << "': rows " << file_rows << " x cols " << file_cols
       << " does not match its " << mat["data"].size() << " values (at most " << kMaxMatrixSide
       << " rows and cols)";
    return Status::InvalidArgument(os.str());
  }
  if ((rows > 0 && file_rows != rows) || (cols > 0 && file_cols != cols)) {
    std::ostringstream os;
    os << where << ": key '" << key << "' must be " << (rows > 0 ? std::to_string(rows) : "N")
       << "x" << (cols > 0 ? std::to_string(cols) : "N") << ", got " << file_rows << "x"
       << file_cols;
    return Status::InvalidArgument(os.str());
  }
  out->resize(file_rows, file_cols);
  const YAML::Node data = mat["data"];
  for (int i = 0; i < file_rows * file_cols; ++i) {
    double v = 0;
    if (!As<double>(data[i], &v)) {
      return Status::InvalidArgument(where + ": key '" + key + "' is not a matrix (value " +
                                     std::to_string(i + 1) + " is not a number)");
    }
    if (!std::isfinite(v)) {
      return Status::InvalidArgument(where + ": key '" + key + "' has a value that is not finite");
    }
    (*out)(i / file_cols, i % file_cols) = v;
  }
  return Status::Ok();
}

Status ReadCamera(const YAML::Node& node, const std::string& path, int index, Camera* cam) {
  const std::string where = Where(path, index, node);
  if (!node.IsMap()) return Status::InvalidArgument(where + ": entry is not a mapping");
  int id = 0;
  if (!As<int>(node["id"], &id)) {
    return Status::InvalidArgument(where + ": missing or non-integer key 'id'");
  }
  cam->camera_id = CameraId(id);
  std::string model;
  if (!Has(node, "model") || !As<std::string>(node["model"], &model)) {
    return Status::InvalidArgument(where + ": missing key 'model'");
  }
  if (!CameraModelFromName(model, &cam->model_id)) {
    return Status::InvalidArgument(where + ": unknown model '" + model +
                                   "' (pinhole, zhang, zhang_inverse, opencv, tsai)");
  }
  int size[2] = {0, 0};
  const char* size_keys[2] = {"image_width", "image_height"};
  for (int k = 0; k < 2; ++k) {
    if (!As<int>(node[size_keys[k]], &size[k]) || size[k] <= 0) {
      return Status::InvalidArgument(where + ": missing or non-positive key '" + size_keys[k] +
                                     "'");
    }
  }
  cam->width = size[0];
  cam->height = size[1];

  Eigen::MatrixXd K, T;
  if (Status s = ReadMatrix(node, where, "camera_matrix", 3, 3, &K); !s.ok()) return s;
  if (Status s = ReadMatrix(node, where, "cam_from_world", 4, 4, &T); !s.ok()) return s;
  const Eigen::Matrix4d Te = T;
  const Eigen::Matrix3d R = Te.topLeftCorner<3, 3>();
  if ((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0) {
    return Status::InvalidArgument(where + ": cam_from_world's rotation is not a rotation");
  }
  cam->cam_from_world = Rigid3d::FromMatrix4(Te);

  const auto& names = CameraModelParamNames(cam->model_id);
  cam->params.assign(names.size(), 0.0);
  if (Has(node, "parameters")) {
    const YAML::Node pnode = node["parameters"];
    if (!pnode.IsMap()) return Status::InvalidArgument(where + ": 'parameters' is not a mapping");
    for (size_t i = 0; i < names.size(); ++i) {
      const std::string name(names[i]);
      if (!As<double>(pnode[name], &cam->params[i])) {
        return Status::InvalidArgument(where + ": missing key 'parameters." + name + "'");
      }
      if (!std::isfinite(cam->params[i])) {
        return Status::InvalidArgument(where + ": 'parameters." + name + "' is not finite");
      }
    }
  } else {
    // From the OpenCV keys.
    Eigen::MatrixXd d;
    if (Has(node, "distortion_coefficients")) {
      if (Status s = ReadMatrix(node, where, "distortion_coefficients", 0, 0, &d); !s.ok()) {
        return s;
      }
    }
    // Row-major order, whatever the shape (OpenCV writes 1xN or Nx1).
    auto dist = [&](int i) { return i < d.size() ? d(i / d.cols(), i % d.cols()) : 0.0; };
    const double fx = K(0, 0), fy = K(1, 1), s = K(0, 1);
    const double cx = K(0, 2), cy = K(1, 2);
    switch (cam->model_id) {
      case CameraModelId::kPinhole:
        cam->params = {fx, fy, cx, cy};
        break;
      case CameraModelId::kOpenCV:
        cam->params = {fx, fy, cx, cy, dist(0), dist(1), dist(2), dist(3), dist(4)};
        break;
      case CameraModelId::kZhang:
        cam->params = {fx, fy, s, cx, cy, dist(0), dist(1)};
        break;
      default:
        return Status::InvalidArgument(where + ": model '" + model +
                                       "' needs the key 'parameters'");
    }
  }
  if (std::string e = cam->Validate(); !e.empty()) return Status::InvalidArgument(where + ": " + e);
  return Status::Ok();
}

cv::Mat ToCv(const Eigen::MatrixXd& m) {
  cv::Mat out(static_cast<int>(m.rows()), static_cast<int>(m.cols()), CV_64F);
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) out.at<double>(r, c) = m(r, c);
  return out;
}

}  // namespace

Result<Rig> ReadRig(const std::string& path) {
  if (Status s = CheckInputFile(path); !s.ok()) return s;
  std::error_code ec;
  const std::uintmax_t bytes = std::filesystem::file_size(path, ec);
  if (!ec && bytes > kMaxRigFileBytes) {
    return Status::InvalidArgument(path + ": " + std::to_string(bytes) +
                                   " bytes, too large for a rig file (at most " +
                                   std::to_string(kMaxRigFileBytes >> 20) + " MiB)");
  }
  Rig rig;
  try {
    const YAML::Node root = YAML::LoadFile(path);
    if (!Has(root, "cameras") || !root["cameras"].IsSequence()) {
      return Status::InvalidArgument(path + ": missing key 'cameras' (a sequence)");
    }
    const YAML::Node cams = root["cameras"];
    if (cams.size() > static_cast<size_t>(kMaxCameras)) {
      return Status::InvalidArgument(path + ": " + std::to_string(cams.size()) +
                                     " cameras, at most " + std::to_string(kMaxCameras));
    }
    for (size_t index = 0; index < cams.size(); ++index) {
      Camera cam;
      if (Status s = ReadCamera(cams[index], path, static_cast<int>(index), &cam); !s.ok()) {
        return s;
      }
      if (rig.IndexOf(cam.camera_id) >= 0) {
        return Status::InvalidArgument(path + ": camera " + std::to_string(cam.camera_id.value) +
                                       ": duplicate id");
      }
      rig.cameras.push_back(std::move(cam));
    }
    if (Has(root, "world_frame") && !As<std::string>(root["world_frame"], &rig.world_frame)) {
      return Status::InvalidArgument(path + ": 'world_frame' is not a string");
    }
  } catch (const YAML::ParserException& e) {
    return Status::InvalidArgument(path + ":" + std::to_string(e.mark.line + 1) +
                                   ": not YAML: " + e.msg);
  } catch (const YAML::Exception& e) {
    return Status::InvalidArgument(path + ": cannot be read as YAML (" + e.msg + ")");
  }
  if (rig.cameras.empty()) return Status::InvalidArgument(path + ": 'cameras' is empty");
  return rig;
}

static Status WriteRigTo(std::string* text, const std::string& path, const Rig& rig);

Status WriteRig(const std::string& path, const Rig& rig) {
  // Validate everything before the file is opened, so a bad rig never leaves a
  // half-written file behind.
  for (const Camera& cam : rig.cameras) {
    if (std::string e = cam.Validate(); !e.empty()) {
      return Status::InvalidArgument(path + ": camera " + std::to_string(cam.camera_id.value) +
                                     ": " + e);
    }
  }
  // Composed in memory (FileStorage does not report a failed write to its file), then
  // through a temporary file renamed into place, every write checked: a full disk never
  // leaves a partial or empty rig.
  std::string text;
  if (Status s = WriteRigTo(&text, path, rig); !s.ok()) return s;
  return WriteTextFileAtomically(path, text);
}

static Status WriteRigTo(std::string* text, const std::string& path, const Rig& rig) {
  try {
    cv::FileStorage fs(
        ".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) return Status::Internal(path + ": cannot compose the YAML");
    fs << "cameras"
       << "[";
    for (const Camera& cam : rig.cameras) {
      fs << "{";
      fs << "id" << static_cast<int>(cam.camera_id.value);
      fs << "model" << std::string(CameraModelName(cam.model_id));
      fs << "image_width" << cam.width << "image_height" << cam.height;
      fs << "camera_matrix" << ToCv(cam.CalibrationMatrix());
      const std::vector<double> d = cam.OpenCVDistortion();
      if (!d.empty()) fs << "distortion_coefficients" << cv::Mat(d, true).reshape(1, 1);
      fs << "cam_from_world" << ToCv(cam.cam_from_world.ToMatrix4());
      fs << "parameters"
         << "{";
      const auto& names = CameraModelParamNames(cam.model_id);
      for (size_t i = 0; i < names.size(); ++i) fs << std::string(names[i]) << cam.params[i];
      fs << "}";
      fs << "}";
    }
    fs << "]";
    if (!rig.world_frame.empty()) fs << "world_frame" << rig.world_frame;
    *text = fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    return Status::IoError(path + ": " + e.err);
  }
  return Status::Ok();
}

}  // namespace ocelli
