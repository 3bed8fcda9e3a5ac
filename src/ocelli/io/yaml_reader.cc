#include "ocelli/io/yaml_reader.h"

#include <filesystem>
#include <sstream>

#include "ocelli/util/input_file.h"

namespace ocelli {

namespace fs = std::filesystem;

Result<YAML::Node> LoadYamlFile(const std::string& path) {
  if (Status s = CheckInputFile(path); !s.ok()) return s;
  try {
    YAML::Node root = YAML::LoadFile(path);
    if (!root.IsMap())
      return Status::InvalidArgument(path + ": expected a YAML mapping of settings");
    return root;
  } catch (const YAML::Exception& e) {
    return Status::InvalidArgument(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

void YamlReader::Fail(const YAML::Node& at, const std::string& key, const std::string& what) {
  if (!ok()) return;
  std::ostringstream os;
  os << file_;
  if (at.IsDefined() && at.Mark().line >= 0) os << ":" << at.Mark().line + 1;
  os << ": " << (key.empty() ? "" : key + ": ") << what;
  error_ = os.str();
}

std::string YamlReader::Join(const std::string& path, const std::string& key) {
  if (path.empty()) return key;
  if (path.back() == '.') return path + key;
  return path + "." + key;
}

YAML::Node YamlReader::Child(const YAML::Node& map, const std::string& path,
                             const std::string& key) {
  used_.insert(Join(path, key));
  // yaml-cpp throws BadSubscript for a key looked up in a scalar or a list ("stream: on"
  // where a mapping belongs).
  if (!map.IsMap()) {
    if (map.IsDefined() && !map.IsNull()) {
      const std::string at =
          !path.empty() && path.back() == '.' ? path.substr(0, path.size() - 1) : path;
      Fail(map, at, "expected a mapping");
    }
    return YAML::Node();
  }
  return map[key];
}

void YamlReader::GetPath(const YAML::Node& map, const std::string& path, const std::string& key,
                         std::string* out, bool required) {
  Get(map, path, key, out, required);
  if (ok() && !out->empty() && out->rfind("builtin:", 0) != 0 && fs::path(*out).is_relative()) {
    *out = (fs::path(file_).parent_path() / *out).lexically_normal().string();
  }
}

void YamlReader::GetStrings(const YAML::Node& map, const std::string& path, const std::string& key,
                            std::vector<std::string>* out) {
  if (!ok()) return;
  const YAML::Node n = Child(map, path, key);
  if (!n.IsDefined() || n.IsNull()) return;
  if (n.IsScalar()) {
    *out = {n.Scalar()};
    return;
  }
  Get(map, path, key, out);
}

void YamlReader::GetVec3(const YAML::Node& map, const std::string& path, const std::string& key,
                         Eigen::Vector3d* out, bool required) {
  if (!ok()) return;
  const YAML::Node n = Child(map, path, key);
  if (!n.IsDefined() || n.IsNull()) {
    if (required) Fail(map, Join(path, key), "missing key");
    return;
  }
  Vec3FromNode(n, Join(path, key), out);
}

void YamlReader::Vec3FromNode(const YAML::Node& n, const std::string& path, Eigen::Vector3d* out) {
  if (!ok()) return;
  if (!n.IsSequence() || n.size() != 3) return Fail(n, path, "expected a list of 3 numbers");
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) {
    try {
      if (!n[k].IsScalar()) throw YAML::Exception(n.Mark(), "");
      v[k] = n[k].as<double>();
    } catch (const YAML::Exception&) {
      return Fail(n, path, "expected a list of 3 numbers");
    }
  }
  if (!v.allFinite()) return Fail(n, path, "must be finite");
  *out = v;
}

bool YamlReader::CheckKeys(const YAML::Node& map, const std::string& path,
                           const std::set<std::string>& allowed) {
  if (!ok()) return false;
  if (!map.IsMap()) {
    Fail(map, path, "expected a mapping");
    return false;
  }
  for (const auto& kv : map) {
    // YAML allows a list or a mapping as a key ("? [a, b]: ..."); none of ours is one,
    // and as<std::string> would throw on it.
    if (!kv.first.IsScalar()) {
      Fail(kv.first, path,
           std::string("a key must be a name, not ") +
               (kv.first.IsSequence() ? "a list" : "a mapping"));
      return false;
    }
    const std::string key = kv.first.Scalar();
    if (!allowed.count(key)) {
      std::string list;
      for (const std::string& a : allowed) list += (list.empty() ? "" : ", ") + a;
      Fail(kv.first, Join(path, key), "unknown key (expected one of: " + list + ")");
      return false;
    }
  }
  return true;
}

void YamlReader::CheckUnknown(const YAML::Node& map, const std::string& path) {
  if (!ok() || !map.IsMap()) return;
  for (const auto& kv : map) {
    if (!kv.first.IsScalar()) {
      return Fail(kv.first, path,
                  std::string("a key must be a name, not ") +
                      (kv.first.IsSequence() ? "a list" : "a mapping"));
    }
    const std::string key = Join(path, kv.first.Scalar());
    if (used_.count(key) == 0) return Fail(kv.first, key, "unknown key");
  }
}

std::string YamlReader::Text(const YAML::Node& n) {
  if (n.IsScalar()) return n.Scalar();
  std::ostringstream os;
  os << n;
  return os.str();
}

}  // namespace ocelli
