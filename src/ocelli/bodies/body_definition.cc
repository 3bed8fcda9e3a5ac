#include "ocelli/bodies/body_definition.h"

#include <Eigen/Eigenvalues>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

#include "ocelli/io/yaml_reader.h"
#include "ocelli/util/atomic_file.h"

namespace ocelli {
namespace {

// Depth-first: a[k] -> b[map[k]], each new pair checked against all assigned ones.
bool Extend(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
            double threshold, bool skip_identity, std::vector<int>* map, std::vector<char>* used) {
  const size_t k = map->size();
  if (k == a.size()) {
    if (!skip_identity) return true;
    for (size_t i = 0; i < k; ++i)
      if ((*map)[i] != static_cast<int>(i)) return true;
    return false;
  }
  for (size_t j = 0; j < b.size(); ++j) {
    if ((*used)[j]) continue;
    bool fits = true;
    for (size_t i = 0; i < k && fits; ++i) {
      const double da = (a[k] - a[i]).norm(), db = (b[j] - b[(*map)[i]]).norm();
      fits = std::abs(da - db) < threshold;
    }
    if (!fits) continue;
    map->push_back(static_cast<int>(j));
    (*used)[j] = 1;
    if (Extend(a, b, threshold, skip_identity, map, used)) return true;
    map->pop_back();
    (*used)[j] = 0;
  }
  return false;
}

std::string Join(const std::vector<int>& v) {
  std::ostringstream os;
  for (size_t i = 0; i < v.size(); ++i) os << (i ? "," : "") << v[i];
  return os.str();
}

}  // namespace

std::string BodyDesignOptions::Validate() const {
  if (!(distinct_factor > 0)) return "distinct_factor must be > 0";
  if (!(min_marker_distance_mm >= 0)) return "min_marker_distance_mm must be >= 0";
  if (!(min_off_line_mm > 0)) return "min_off_line_mm must be > 0";
  if (max_markers < 3) return "max_markers must be >= 3";
  return "";
}

std::vector<int> FindDistanceEmbedding(const std::vector<Eigen::Vector3d>& a,
                                       const std::vector<Eigen::Vector3d>& b, double threshold_mm,
                                       bool skip_identity) {
  std::vector<int> map;
  std::vector<char> used(b.size(), 0);
  if (a.size() > b.size()) return {};
  if (Extend(a, b, threshold_mm, skip_identity, &map, &used)) return map;
  return {};
}

std::string CheckBodyDesign(const BodyDefinition& body, const BodyDesignOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) return "design options: " + e;
  const std::string who = body.name.empty() ? std::string("a body without a name") : body.name;
  if (body.name.empty()) return "a body needs a name";
  for (char c : body.name) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.')
      return "body name '" + body.name + "': letters, digits, '-', '_' and '.' only";
  }
  const int n = static_cast<int>(body.markers_mm.size());
  if (n < 3) return who + ": " + std::to_string(n) + " markers, a rigid body needs at least 3";
  if (n > options.max_markers)
    return who + ": " + std::to_string(n) + " markers, at most " +
           std::to_string(options.max_markers);
  if (!(body.tolerance_mm > 0) || !std::isfinite(body.tolerance_mm))
    return who + ": tolerance_mm must be a positive number";
  char buf[256];
  for (int i = 0; i < n; ++i) {
    if (!body.markers_mm[i].allFinite())
      return who + ": marker " + std::to_string(i) + " is not finite";
    for (int j = i + 1; j < n; ++j) {
      const double d = (body.markers_mm[i] - body.markers_mm[j]).norm();
      if (d < options.min_marker_distance_mm) {
        std::snprintf(buf, sizeof(buf), "%s: markers %d and %d are %.2f mm apart, at least %.2f",
                      who.c_str(), i, j, d, options.min_marker_distance_mm);
        return buf;
      }
    }
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : body.markers_mm) mean += p;
  mean /= n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : body.markers_mm) cov += (p - mean) * (p - mean).transpose();
  cov /= n;
  // Eigenvalues ascending: the spread off the best line is the sum of the two smallest.
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues();
  const double off_line = std::sqrt(std::max(ev(0) + ev(1), 0.0));
  if (off_line < options.min_off_line_mm) {
    std::snprintf(buf, sizeof(buf),
                  "%s: the markers are (nearly) collinear: %.2f mm RMS off their line, at least "
                  "%.2f (the rotation about the line could not be measured)",
                  who.c_str(), off_line, options.min_off_line_mm);
    return buf;
  }
  const double threshold = options.distinct_factor * 2 * body.tolerance_mm;
  const std::vector<int> sym =
      FindDistanceEmbedding(body.markers_mm, body.markers_mm, threshold, true);
  if (!sym.empty()) {
    std::snprintf(buf, sizeof(buf),
                  "%s: the design is symmetric: markers 0..%d reordered as [%s] keep every "
                  "distance within %.2f mm, so the identifier could not tell them apart "
                  "(move one marker)",
                  who.c_str(), n - 1, Join(sym).c_str(), threshold);
    return buf;
  }
  return "";
}

std::string CheckBodySet(const std::vector<BodyDefinition>& bodies,
                         const BodyDesignOptions& options) {
  std::set<std::string> names;
  for (const BodyDefinition& b : bodies) {
    if (std::string e = CheckBodyDesign(b, options); !e.empty()) return e;
    if (!names.insert(b.name).second) return "body name '" + b.name + "' given twice";
  }
  for (size_t i = 0; i < bodies.size(); ++i) {
    for (size_t j = i + 1; j < bodies.size(); ++j) {
      const BodyDefinition *a = &bodies[i], *b = &bodies[j];
      if (a->markers_mm.size() > b->markers_mm.size()) std::swap(a, b);
      const double threshold = options.distinct_factor * (a->tolerance_mm + b->tolerance_mm);
      const std::vector<int> map =
          FindDistanceEmbedding(a->markers_mm, b->markers_mm, threshold, false);
      if (!map.empty()) {
        char buf[256];
        std::snprintf(buf, sizeof(buf),
                      "%s and %s are too similar: %s's markers fit %s's markers [%s] with "
                      "every distance within %.2f mm (change one design)",
                      a->name.c_str(), b->name.c_str(), a->name.c_str(), b->name.c_str(),
                      Join(map).c_str(), threshold);
        return buf;
      }
    }
  }
  return "";
}

Result<std::vector<BodyDefinition>> ReadBodiesYaml(const std::string& path) {
  Result<YAML::Node> root = LoadYamlFile(path);
  if (!root.ok()) return root.status();
  YamlReader r(path);
  std::vector<BodyDefinition> bodies;
  if (!r.CheckKeys(*root, "", {"bodies"})) return Status::InvalidArgument(r.error());
  const YAML::Node list = r.Child(*root, "", "bodies");
  if (!list.IsDefined() || !list.IsSequence()) {
    r.Fail(*root, "bodies", "expected a list of bodies");
    return Status::InvalidArgument(r.error());
  }
  for (size_t i = 0; i < list.size() && r.ok(); ++i) {
    const std::string at = "bodies[" + std::to_string(i) + "].";
    const YAML::Node b = list[i];
    if (!r.CheckKeys(b, at, {"name", "markers_mm", "tolerance_mm"})) break;
    BodyDefinition def;
    r.Get(b, at, "name", &def.name, true);
    r.Get(b, at, "tolerance_mm", &def.tolerance_mm);
    const YAML::Node m = r.Child(b, at, "markers_mm");
    if (!m.IsDefined() || !m.IsSequence()) {
      r.Fail(b, at + "markers_mm", "expected a list of [x, y, z]");
      break;
    }
    for (size_t k = 0; k < m.size() && r.ok(); ++k) {
      Eigen::Vector3d p;
      r.Vec3FromNode(m[k], at + "markers_mm[" + std::to_string(k) + "]", &p);
      def.markers_mm.push_back(p);
    }
    if (!r.ok()) break;
    if (std::string e = CheckBodyDesign(def); !e.empty()) r.Fail(b, at + "name", e);
    bodies.push_back(def);
  }
  if (!r.ok()) return Status::InvalidArgument(r.error());
  if (std::string e = CheckBodySet(bodies); !e.empty())
    return Status::InvalidArgument(path + ": " + e);
  return bodies;
}

std::string BodiesYamlText(const std::vector<BodyDefinition>& bodies) {
  std::ostringstream os;
  os << "# ocelli rigid bodies (docs/bodies.md): marker centres in the body frame, mm\n";
  os << "bodies:\n";
  char buf[128];
  for (const BodyDefinition& b : bodies) {
    os << "  - name: " << b.name << "\n";
    std::snprintf(buf, sizeof(buf), "%.6g", b.tolerance_mm);
    os << "    tolerance_mm: " << buf << "\n";
    os << "    markers_mm:\n";
    for (const Eigen::Vector3d& p : b.markers_mm) {
      std::snprintf(buf, sizeof(buf), "      - [%.4f, %.4f, %.4f]\n", p.x(), p.y(), p.z());
      os << buf;
    }
  }
  return os.str();
}

Status WriteBodiesYaml(const std::string& path, const std::vector<BodyDefinition>& bodies) {
  return WriteTextFileAtomically(path, BodiesYamlText(bodies));
}

}  // namespace ocelli
