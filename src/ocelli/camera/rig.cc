#include "ocelli/camera/rig.h"

#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <sstream>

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

std::string Where(const std::string& path, int index, const cv::FileNode& cam) {
  std::ostringstream os;
  os << path << ": camera ";
  if (!cam["id"].empty() && cam["id"].isInt()) {
    os << static_cast<int>(cam["id"]);
  } else {
    os << "#" << index;
  }
  return os.str();
}

Status ReadMatrix(const cv::FileNode& node, const std::string& where, const char* key, int rows,
                  int cols, cv::Mat* out) {
  if (node[key].empty()) {
    return Status::InvalidArgument(where + ": missing key '" + key + "'");
  }
  // OpenCV allocates rows x cols as the file says before it looks at the data: a
  // mistyped "cols" made it ask for 64 GiB. The header is checked against the data first.
  const cv::FileNode mat = node[key];
  if (!mat.isMap() || !mat["rows"].isInt() || !mat["cols"].isInt() || !mat["data"].isSeq()) {
    return Status::InvalidArgument(where + ": key '" + key +
                                   "' is not a matrix (!!opencv-matrix with rows, cols, dt, data)");
  }
  const int file_rows = static_cast<int>(mat["rows"]);
  const int file_cols = static_cast<int>(mat["cols"]);
  if (file_rows < 1 || file_rows > kMaxMatrixSide || file_cols < 1 || file_cols > kMaxMatrixSide ||
      mat["data"].size() != static_cast<size_t>(file_rows) * static_cast<size_t>(file_cols)) {
    std::ostringstream os;
    os << where << ": key '" << key << "': rows " << file_rows << " x cols " << file_cols
       << " does not match its " << mat["data"].size() << " values (at most " << kMaxMatrixSide
       << " rows and cols)";
    return Status::InvalidArgument(os.str());
  }
  cv::Mat m;
  try {
    mat >> m;
  } catch (const cv::Exception& e) {
    return Status::InvalidArgument(where + ": key '" + key + "' is not a matrix");
  }
  if (m.empty()) return Status::InvalidArgument(where + ": key '" + key + "' is not a matrix");
  if ((rows > 0 && m.rows != rows) || (cols > 0 && m.cols != cols)) {
    std::ostringstream os;
    os << where << ": key '" << key << "' must be " << (rows > 0 ? std::to_string(rows) : "N")
       << "x" << (cols > 0 ? std::to_string(cols) : "N") << ", got " << m.rows << "x" << m.cols;
    return Status::InvalidArgument(os.str());
  }
  m.convertTo(*out, CV_64F);
  for (int r = 0; r < out->rows; ++r) {
    for (int c = 0; c < out->cols; ++c) {
      if (!std::isfinite(out->at<double>(r, c))) {
        return Status::InvalidArgument(where + ": key '" + key +
                                       "' has a value that is not finite");
      }
    }
  }
  return Status::Ok();
}

Status ReadCamera(const cv::FileNode& node, const std::string& path, int index, Camera* cam) {
  const std::string where = Where(path, index, node);
  if (!node.isMap()) return Status::InvalidArgument(where + ": entry is not a mapping");
  if (node["id"].empty() || !node["id"].isInt()) {
    return Status::InvalidArgument(where + ": missing or non-integer key 'id'");
  }
  cam->camera_id = CameraId(static_cast<int>(node["id"]));
  if (node["model"].empty() || !node["model"].isString()) {
    return Status::InvalidArgument(where + ": missing key 'model'");
  }
  const std::string model = static_cast<std::string>(node["model"]);
  if (!CameraModelFromName(model, &cam->model_id)) {
    return Status::InvalidArgument(where + ": unknown model '" + model +
                                   "' (pinhole, zhang, zhang_inverse, opencv, tsai)");
  }
  for (const char* key : {"image_width", "image_height"}) {
    if (node[key].empty() || !node[key].isInt() || static_cast<int>(node[key]) <= 0) {
      return Status::InvalidArgument(where + ": missing or non-positive key '" + key + "'");
    }
  }
  cam->width = static_cast<int>(node["image_width"]);
  cam->height = static_cast<int>(node["image_height"]);

  cv::Mat K, T;
  if (Status s = ReadMatrix(node, where, "camera_matrix", 3, 3, &K); !s.ok()) return s;
  if (Status s = ReadMatrix(node, where, "cam_from_world", 4, 4, &T); !s.ok()) return s;
  Eigen::Matrix4d Te;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) Te(r, c) = T.at<double>(r, c);
  const Eigen::Matrix3d R = Te.topLeftCorner<3, 3>();
  if ((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0) {
    return Status::InvalidArgument(where + ": cam_from_world's rotation is not a rotation");
  }
  cam->cam_from_world = Rigid3d::FromMatrix4(Te);

  const auto& names = CameraModelParamNames(cam->model_id);
  cam->params.assign(names.size(), 0.0);
  const cv::FileNode pnode = node["parameters"];
  if (!pnode.empty()) {
    if (!pnode.isMap()) return Status::InvalidArgument(where + ": 'parameters' is not a mapping");
    for (size_t i = 0; i < names.size(); ++i) {
      const std::string name(names[i]);
      if (pnode[name].empty() || (!pnode[name].isReal() && !pnode[name].isInt())) {
        return Status::InvalidArgument(where + ": missing key 'parameters." + name + "'");
      }
      cam->params[i] = static_cast<double>(pnode[name]);
      if (!std::isfinite(cam->params[i])) {
        return Status::InvalidArgument(where + ": 'parameters." + name + "' is not finite");
      }
    }
  } else {
    // From the OpenCV keys.
    cv::Mat d;
    if (!node["distortion_coefficients"].empty()) {
      if (Status s = ReadMatrix(node, where, "distortion_coefficients", 0, 0, &d); !s.ok()) {
        return s;
      }
      d = d.reshape(1, 1);
    }
    auto dist = [&](int i) { return i < d.cols ? d.at<double>(0, i) : 0.0; };
    const double fx = K.at<double>(0, 0), fy = K.at<double>(1, 1), s = K.at<double>(0, 1);
    const double cx = K.at<double>(0, 2), cy = K.at<double>(1, 2);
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
  Rig rig;
  try {
    cv::FileStorage fs(path, cv::FileStorage::READ);
    if (!fs.isOpened()) return Status::InvalidArgument(path + ": cannot be read as YAML");
    const cv::FileNode cams = fs["cameras"];
    if (cams.empty() || !cams.isSeq()) {
      return Status::InvalidArgument(path + ": missing key 'cameras' (a sequence)");
    }
    int index = 0;
    for (auto it = cams.begin(); it != cams.end(); ++it, ++index) {
      Camera cam;
      if (Status s = ReadCamera(*it, path, index, &cam); !s.ok()) return s;
      if (rig.IndexOf(cam.camera_id) >= 0) {
        return Status::InvalidArgument(path + ": camera " + std::to_string(cam.camera_id.value) +
                                       ": duplicate id");
      }
      rig.cameras.push_back(std::move(cam));
    }
    if (const cv::FileNode wf = fs["world_frame"]; wf.isString()) rig.world_frame = wf.string();
  } catch (const cv::Exception& e) {
    // OpenCV's parser says where (line) in its message.
    return Status::InvalidArgument(path + ": " + e.err);
  } catch (const std::exception& e) {
    // Its parser also lets standard exceptions through: std::length_error for an empty
    // key (": t d d", found by the rig fuzzer).
    return Status::InvalidArgument(path + ": cannot be read as YAML (" + e.what() + ")");
  }
  if (rig.cameras.empty()) return Status::InvalidArgument(path + ": 'cameras' is empty");
  if (rig.cameras.size() > static_cast<size_t>(kMaxCameras)) {
    return Status::InvalidArgument(path + ": " + std::to_string(rig.cameras.size()) +
                                   " cameras, at most " + std::to_string(kMaxCameras));
  }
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
