#include "ocelli/calib/correspondences.h"

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "ocelli/util/atomic_file.h"
#include "ocelli/util/input_file.h"
#include "ocelli/util/string_util.h"

namespace ocelli {
namespace {

bool ParseDouble(const std::string& s, double* out) {
  const std::string t = Trim(s);
  if (t.empty()) return false;
  char* end = nullptr;
  *out = std::strtod(t.c_str(), &end);
  return end == t.c_str() + t.size() && std::isfinite(*out);
}

// Reads whitespace-separated numbers of one line; false if a token is not a number.
bool ParseNumbers(const std::string& line, std::vector<double>* out) {
  out->clear();
  std::istringstream is(line);
  std::string tok;
  while (is >> tok) {
    double v;
    if (!ParseDouble(tok, &v)) return false;
    out->push_back(v);
  }
  return true;
}

std::string At(const std::string& path, int line) { return path + ":" + std::to_string(line); }

}  // namespace

namespace {
constexpr int kMaxViewNumber = 1'000'000;
}  // namespace

Result<std::vector<ViewCorrespondences>> ReadCorrespondencesCsv(const std::string& path) {
  if (Status s = CheckInputFile(path); !s.ok()) return s;
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot be opened");
  std::string line;
  int n = 0;
  if (!std::getline(in, line)) return Status::InvalidArgument(path + ": empty file");
  ++n;
  {
    std::vector<std::string> h = Split(Trim(line), ',');
    for (auto& f : h) f = Trim(f);
    if (h != std::vector<std::string>{"view", "x", "y", "z", "u", "v"}) {
      return Status::InvalidArgument(At(path, 1) + ": header must be 'view,x,y,z,u,v'");
    }
  }
  std::map<int, ViewCorrespondences> views;
  while (std::getline(in, line)) {
    ++n;
    if (Trim(line).empty()) continue;
    const std::vector<std::string> f = Split(Trim(line), ',');
    if (f.size() != 6) {
      return Status::InvalidArgument(At(path, n) + ": expected 6 fields, got " +
                                     std::to_string(f.size()));
    }
    double v[6];
    for (int k = 0; k < 6; ++k) {
      if (!ParseDouble(f[k], &v[k])) {
        return Status::InvalidArgument(At(path, n) + ": field " + std::to_string(k + 1) + " '" +
                                       Trim(f[k]) + "' is not a finite number");
      }
    }
    // A view is an index (a frame, an image): a bounded integer, so that it converts to
    // int exactly.
    if (v[0] != std::floor(v[0]) || v[0] < 0 || v[0] > kMaxViewNumber) {
      return Status::InvalidArgument(At(path, n) + ": view '" + Trim(f[0]) +
                                     "' is not an integer from 0 to " +
                                     std::to_string(kMaxViewNumber));
    }
    ViewCorrespondences& view = views[static_cast<int>(v[0])];
    view.points.emplace_back(v[1], v[2], v[3]);
    view.pixels.emplace_back(v[4], v[5]);
  }
  std::vector<ViewCorrespondences> out;
  for (auto& [id, view] : views) {
    view.view = id;
    view.name = "view " + std::to_string(id);
    out.push_back(std::move(view));
  }
  if (out.empty()) return Status::InvalidArgument(path + ": no correspondences");
  return out;
}

Status WriteCorrespondencesCsv(const std::string& path,
                               const std::vector<ViewCorrespondences>& views) {
  std::ostringstream out;  // then atomically, every write checked
  out << "view,x,y,z,u,v\n";
  out.precision(17);
  for (const ViewCorrespondences& v : views) {
    for (size_t k = 0; k < v.points.size(); ++k) {
      out << v.view << "," << v.points[k].x() << "," << v.points[k].y() << "," << v.points[k].z()
          << "," << v.pixels[k].x() << "," << v.pixels[k].y() << "\n";
    }
  }
  return WriteTextFileAtomically(path, out.str());
}

namespace {

// Zhang's layout: lines of 8 numbers (4 points of one square).
Result<std::vector<Eigen::Vector2d>> ReadZhangPairs(const std::string& path) {
  if (Status s = CheckInputFile(path); !s.ok()) return s;
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot be opened");
  std::vector<Eigen::Vector2d> pts;
  std::string line;
  std::vector<double> nums;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!ParseNumbers(line, &nums)) {
      return Status::InvalidArgument(At(path, n) + ": not a list of numbers");
    }
    if (nums.empty()) continue;
    if (nums.size() % 2 != 0) {
      return Status::InvalidArgument(At(path, n) + ": odd number of values (" +
                                     std::to_string(nums.size()) + ")");
    }
    for (size_t k = 0; k < nums.size(); k += 2) pts.emplace_back(nums[k], nums[k + 1]);
  }
  if (pts.empty()) return Status::InvalidArgument(path + ": no points");
  return pts;
}

}  // namespace

Result<std::vector<ViewCorrespondences>> ReadZhangData(const std::string& model_path,
                                                       const std::vector<std::string>& data_paths) {
  Result<std::vector<Eigen::Vector2d>> model = ReadZhangPairs(model_path);
  if (!model.ok()) return model.status();
  std::vector<ViewCorrespondences> views;
  for (size_t i = 0; i < data_paths.size(); ++i) {
    Result<std::vector<Eigen::Vector2d>> data = ReadZhangPairs(data_paths[i]);
    if (!data.ok()) return data.status();
    if (data->size() != model->size()) {
      return Status::InvalidArgument(data_paths[i] + ": " + std::to_string(data->size()) +
                                     " points, but " + model_path + " has " +
                                     std::to_string(model->size()));
    }
    ViewCorrespondences v;
    v.view = static_cast<int>(i);
    v.name = data_paths[i].substr(data_paths[i].find_last_of('/') + 1);
    for (size_t k = 0; k < model->size(); ++k) {
      v.points.emplace_back((*model)[k].x(), (*model)[k].y(), 0.0);
      v.pixels.push_back((*data)[k]);
    }
    views.push_back(std::move(v));
  }
  return views;
}

Result<ViewCorrespondences> ReadWillsonCd(const std::string& path) {
  if (Status s = CheckInputFile(path); !s.ok()) return s;
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot be opened");
  ViewCorrespondences v;
  v.name = path.substr(path.find_last_of('/') + 1);
  std::string line;
  std::vector<double> nums;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!ParseNumbers(line, &nums)) {
      return Status::InvalidArgument(At(path, n) + ": not a list of numbers");
    }
    if (nums.empty()) continue;
    if (nums.size() != 5) {
      return Status::InvalidArgument(At(path, n) + ": expected 'xw yw zw Xf Yf', got " +
                                     std::to_string(nums.size()) + " values");
    }
    v.points.emplace_back(nums[0], nums[1], nums[2]);
    v.pixels.emplace_back(nums[3], nums[4]);
  }
  if (v.points.empty()) return Status::InvalidArgument(path + ": no points");
  return v;
}

}  // namespace ocelli
