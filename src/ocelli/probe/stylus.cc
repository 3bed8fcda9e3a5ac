#include "ocelli/probe/stylus.h"

#include <iomanip>
#include <set>
#include <sstream>

#include "ocelli/io/yaml_reader.h"
#include "ocelli/util/atomic_file.h"

namespace ocelli {

Result<std::vector<StylusPose>> StylusPosesFromRows(const std::vector<BodyRow>& rows,
                                                    const std::string& body, double max_rmse_mm) {
  std::vector<StylusPose> poses;
  std::set<std::string> names;
  for (const BodyRow& r : rows) {
    names.insert(r.body);
    if (r.body != body || r.n_markers == 0 || !(r.rmse_mm <= max_rmse_mm)) continue;
    const Eigen::Quaterniond q(r.q_wxyz[0], r.q_wxyz[1], r.q_wxyz[2], r.q_wxyz[3]);
    poses.push_back({r.frame, r.time_s, Rigid3d(q, r.p_mm)});
  }
  if (poses.empty()) {
    std::string found;
    for (const std::string& n : names) found += (found.empty() ? "" : ", ") + n;
    return Status::InvalidArgument("no measured pose of body '" + body +
                                   "' (bodies: " + (found.empty() ? "none" : found) + ")");
  }
  return poses;
}

Result<StylusTip> ReadStylusTipYaml(const std::string& path) {
  Result<YAML::Node> root = LoadYamlFile(path);
  if (!root.ok()) return root.status();
  YamlReader r(path);
  StylusTip tip;
  r.Get(*root, "", "body", &tip.body, true);
  r.GetVec3(*root, "", "tip_in_body_mm", &tip.tip_in_body_mm, true);
  r.Get(*root, "", "tip_radius_mm", &tip.tip_radius_mm);
  r.GetVec3(*root, "", "pivot_in_world_mm", &tip.pivot_in_world_mm);
  r.Get(*root, "", "residual_rms_mm", &tip.residual_rms_mm);
  r.Get(*root, "", "residual_max_mm", &tip.residual_max_mm);
  r.Get(*root, "", "poses", &tip.poses);
  r.CheckUnknown(*root, "");
  if (r.ok() && !(tip.tip_radius_mm >= 0))
    r.Fail((*root)["tip_radius_mm"], "tip_radius_mm", "must be >= 0");
  if (!r.ok()) return Status::InvalidArgument(r.error());
  return tip;
}

std::string StylusTipYamlText(const StylusTip& tip) {
  std::ostringstream os;
  os << std::setprecision(10);
  auto vec = [&](const Eigen::Vector3d& v) {
    os << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  };
  os << "# ocelli stylus tip (docs/probe.md): the tip ball's centre in the body frame, mm\n";
  os << "body: " << tip.body << "\n";
  os << "tip_in_body_mm: ";
  vec(tip.tip_in_body_mm);
  os << "\ntip_radius_mm: " << tip.tip_radius_mm << "\n";
  os << "# from the pivot calibration: where the tip was held, and how well the poses agree\n";
  os << "pivot_in_world_mm: ";
  vec(tip.pivot_in_world_mm);
  os << "\nresidual_rms_mm: " << tip.residual_rms_mm << "\n";
  os << "residual_max_mm: " << tip.residual_max_mm << "\n";
  os << "poses: " << tip.poses << "\n";
  return os.str();
}

Status WriteStylusTipYaml(const std::string& path, const StylusTip& tip) {
  return WriteTextFileAtomically(path, StylusTipYamlText(tip));
}

}  // namespace ocelli
