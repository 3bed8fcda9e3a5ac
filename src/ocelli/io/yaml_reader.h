// The strict YAML reader of every ocelli file (scenarios, the cluster's configs): typed
// values, required or optional keys, unknown keys refused (a typo must not be silently
// ignored), and every error naming the file, the line and the key path, e.g.
// "walk.yaml:14: bodies[0].trajectory.radius_mm: expected a number, got 'ten'".
// The first error wins; later calls are no-ops once one is recorded, so a reader can run
// through a whole file and report once.
//
// Key paths: a value's path is its parent's path joined with its key by "." ("" at the
// top); `path` arguments may also be given with the trailing "." ("trigger.").
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <cmath>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "ocelli/util/status.h"

namespace ocelli {

// Parses `path` as a YAML mapping. NotFound if there is no such file; InvalidArgument
// (with file:line) for a syntax error or a top level that is not a mapping.
Result<YAML::Node> LoadYamlFile(const std::string& path);

class YamlReader {
 public:
  // `file`: the name errors start with; relative paths (GetPath) are relative to its
  // folder.
  explicit YamlReader(std::string file) : file_(std::move(file)) {}

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  const std::string& file() const { return file_; }

  // "file:line: key: what" (the line of `at` when it has one).
  void Fail(const YAML::Node& at, const std::string& key, const std::string& what);
  void Fail(const std::string& key, const std::string& what) { Fail(YAML::Node(), key, what); }

  static std::string Join(const std::string& path, const std::string& key);
  static bool Has(const YAML::Node& map, const std::string& key) {
    return map[key].IsDefined() && !map[key].IsNull();
  }

  // The value at `key`, remembered as used (for CheckUnknown).
  YAML::Node Child(const YAML::Node& map, const std::string& path, const std::string& key);

  // A scalar of type T (bool, an integer, a floating point number that must be finite,
  // std::string) or a list of them. Absent: *out untouched, an error if `required`.
  template <typename T>
  void Get(const YAML::Node& map, const std::string& path, const std::string& key, T* out,
           bool required = false);
  // A path, made relative to the file's folder unless absolute (or `builtin:...`).
  void GetPath(const YAML::Node& map, const std::string& path, const std::string& key,
               std::string* out, bool required = false);
  // One string or a list of them.
  void GetStrings(const YAML::Node& map, const std::string& path, const std::string& key,
                  std::vector<std::string>* out);
  // [x, y, z], finite.
  void GetVec3(const YAML::Node& map, const std::string& path, const std::string& key,
               Eigen::Vector3d* out, bool required = false);
  void Vec3FromNode(const YAML::Node& n, const std::string& path, Eigen::Vector3d* out);

  // Refuses a key of `map` not in `allowed` (listing them); false if `map` is no mapping
  // or has such a key.
  bool CheckKeys(const YAML::Node& map, const std::string& path,
                 const std::set<std::string>& allowed);
  // Refuses the first key of `map` that no Child/Get asked for.
  void CheckUnknown(const YAML::Node& map, const std::string& path);

 private:
  template <typename T>
  static const char* Expected();
  static std::string Text(const YAML::Node& n);

  std::string file_;
  std::set<std::string> used_;
  std::string error_;
};

template <typename T>
const char* YamlReader::Expected() {
  if constexpr (std::is_same_v<T, bool>)
    return "true or false";
  else if constexpr (std::is_integral_v<T>)
    return "an integer";
  else if constexpr (std::is_floating_point_v<T>)
    return "a number";
  else if constexpr (std::is_same_v<T, std::string>)
    return "a string";
  else
    return "a list";
}

template <typename T>
void YamlReader::Get(const YAML::Node& map, const std::string& path, const std::string& key, T* out,
                     bool required) {
  if (!ok()) return;
  const YAML::Node n = Child(map, path, key);
  const std::string at = Join(path, key);
  if (!n.IsDefined() || n.IsNull()) {
    if (required) Fail(map, at, "missing key");
    return;
  }
  constexpr bool kScalar = std::is_arithmetic_v<T> || std::is_same_v<T, std::string>;
  if (kScalar && !n.IsScalar()) return Fail(n, at, std::string("expected ") + Expected<T>());
  if (!kScalar && !n.IsSequence()) return Fail(n, at, "expected a list");
  try {
    const T v = n.as<T>();
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(v)) return Fail(n, at, "must be finite");
    }
    *out = v;
  } catch (const YAML::Exception&) {
    Fail(n, at, std::string("expected ") + Expected<T>() + ", got '" + Text(n) + "'");
  }
}

}  // namespace ocelli
