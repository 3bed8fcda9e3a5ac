#include "ocelli/probe/touch_points.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "ocelli/util/atomic_file.h"
#include "ocelli/util/input_file.h"
#include "ocelli/util/string_util.h"

namespace ocelli {
namespace {

bool Finite(double v) { return std::isfinite(v); }

// The mean tip and shaft over poses [a, b].
TouchPoint Average(const std::vector<StylusPose>& poses, const std::vector<Eigen::Vector3d>& tips,
                   int a, int b) {
  TouchPoint t;
  t.n_poses = b - a + 1;
  Eigen::Vector3d shaft = Eigen::Vector3d::Zero();
  for (int i = a; i <= b; ++i) {
    t.tip_mm += tips[i];
    shaft += poses[i].world_from_body.translation - tips[i];
  }
  t.tip_mm /= t.n_poses;
  t.shaft_dir = shaft.norm() > 0 ? Eigen::Vector3d(shaft.normalized()) : Eigen::Vector3d::Zero();
  double ss = 0;
  for (int i = a; i <= b; ++i) ss += (tips[i] - t.tip_mm).squaredNorm();
  t.sd_mm = std::sqrt(ss / t.n_poses);
  t.time_s = 0.5 * (poses[a].time_s + poses[b].time_s);
  t.duration_s = poses[b].time_s - poses[a].time_s;
  return t;
}

Status CheckOrder(const std::vector<StylusPose>& poses) {
  for (size_t i = 1; i < poses.size(); ++i) {
    if (!(poses[i].time_s > poses[i - 1].time_s)) {
      return Status::InvalidArgument("poses out of time order at frame " +
                                     std::to_string(poses[i].frame));
    }
  }
  return Status::Ok();
}

}  // namespace

std::string DwellOptions::Validate() const {
  if (!(dwell_speed_mm_per_s > 0 && Finite(dwell_speed_mm_per_s)))
    return "dwell_speed_mm_per_s must be > 0";
  if (!(dwell_s > 0 && Finite(dwell_s))) return "dwell_s must be > 0";
  if (!(speed_window_s > 0 && Finite(speed_window_s))) return "speed_window_s must be > 0";
  if (!(trim_s >= 0 && 2 * trim_s < dwell_s)) return "trim_s must be >= 0 and < dwell_s / 2";
  if (!(max_gap_s > 0 && Finite(max_gap_s))) return "max_gap_s must be > 0";
  return "";
}

std::vector<Eigen::Vector3d> TipPositions(const std::vector<StylusPose>& poses,
                                          const StylusTip& tip) {
  std::vector<Eigen::Vector3d> tips;
  tips.reserve(poses.size());
  for (const StylusPose& p : poses) tips.push_back(tip.TipInWorld(p.world_from_body));
  return tips;
}

Result<std::vector<TouchPoint>> TouchPointsFromDwells(const std::vector<StylusPose>& poses,
                                                      const StylusTip& tip, const DwellOptions& o) {
  if (std::string e = o.Validate(); !e.empty()) return Status::InvalidArgument(e);
  if (Status s = CheckOrder(poses); !s.ok()) return s;
  const int n = static_cast<int>(poses.size());
  const std::vector<Eigen::Vector3d> tips = TipPositions(poses, tip);
  // Speed over the window around each pose (poses within it, not across a gap).
  std::vector<char> slow(n, 0);
  const double h = 0.5 * o.speed_window_s;
  for (int i = 0, lo = 0, hi = 0; i < n; ++i) {
    while (poses[i].time_s - poses[lo].time_s > h + 1e-9) ++lo;
    hi = std::max(hi, i);
    while (hi + 1 < n && poses[hi + 1].time_s - poses[i].time_s <= h + 1e-9) ++hi;
    const double dt = poses[hi].time_s - poses[lo].time_s;
    if (hi == lo || dt < 0.5 * o.speed_window_s) continue;  // too few poses to tell
    slow[i] = (tips[hi] - tips[lo]).norm() / dt < o.dwell_speed_mm_per_s;
  }
  std::vector<TouchPoint> out;
  for (int i = 0; i < n;) {
    if (!slow[i]) {
      ++i;
      continue;
    }
    int j = i;
    while (j + 1 < n && slow[j + 1] && poses[j + 1].time_s - poses[j].time_s <= o.max_gap_s) ++j;
    if (poses[j].time_s - poses[i].time_s >= o.dwell_s) {
      int a = i, b = j;
      while (a < b && poses[a].time_s < poses[i].time_s + o.trim_s) ++a;
      while (b > a && poses[b].time_s > poses[j].time_s - o.trim_s) --b;
      TouchPoint t = Average(poses, tips, a, b);
      t.index = static_cast<int>(out.size());
      out.push_back(t);
    }
    i = j + 1;
  }
  return out;
}

Result<std::vector<TouchPoint>> TouchPointsAtTimes(const std::vector<StylusPose>& poses,
                                                   const StylusTip& tip,
                                                   const std::vector<double>& times_s,
                                                   double window_s) {
  if (!(window_s >= 0 && Finite(window_s)))
    return Status::InvalidArgument("the command window must be >= 0 s");
  if (Status s = CheckOrder(poses); !s.ok()) return s;
  const std::vector<Eigen::Vector3d> tips = TipPositions(poses, tip);
  std::vector<TouchPoint> out;
  for (double t : times_s) {
    // Poses in [t - window, t] (a hair of slack for times printed with few digits).
    const auto end = std::upper_bound(poses.begin(), poses.end(), t + 1e-6,
                                      [](double v, const StylusPose& p) { return v < p.time_s; });
    auto begin = end;
    while (begin != poses.begin() && (begin - 1)->time_s >= t - window_s - 1e-6) --begin;
    if (begin == end) {
      std::ostringstream os;
      os << "no stylus pose in the " << window_s << " s before t = " << t << " s";
      return Status::InvalidArgument(os.str());
    }
    TouchPoint p = Average(poses, tips, static_cast<int>(begin - poses.begin()),
                           static_cast<int>(end - poses.begin()) - 1);
    p.index = static_cast<int>(out.size());
    out.push_back(p);
  }
  return out;
}

Result<std::vector<TouchPoint>> TouchPointsAtFrames(const std::vector<StylusPose>& poses,
                                                    const StylusTip& tip,
                                                    const std::vector<int64_t>& frames,
                                                    double window_s) {
  std::map<int64_t, double> time_of;
  for (const StylusPose& p : poses) time_of[p.frame] = p.time_s;
  std::vector<double> times;
  for (int64_t f : frames) {
    auto it = time_of.find(f);
    if (it == time_of.end())
      return Status::InvalidArgument("no stylus pose at frame " + std::to_string(f));
    times.push_back(it->second);
  }
  return TouchPointsAtTimes(poses, tip, times, window_s);
}

std::string TouchesCsvHeader() {
  return "touch,time_s,x_mm,y_mm,z_mm,sd_mm,n_poses,duration_s,shaft_x,shaft_y,shaft_z";
}

Status WriteTouchesCsv(const std::string& path, const std::vector<TouchPoint>& touches) {
  std::ostringstream os;
  os << TouchesCsvHeader() << "\n";
  for (const TouchPoint& t : touches) {
    os << t.index << "," << FormatDouble(t.time_s) << "," << FormatDouble(t.tip_mm.x()) << ","
       << FormatDouble(t.tip_mm.y()) << "," << FormatDouble(t.tip_mm.z()) << ","
       << FormatDouble(t.sd_mm) << "," << t.n_poses << "," << FormatDouble(t.duration_s) << ","
       << FormatDouble(t.shaft_dir.x()) << "," << FormatDouble(t.shaft_dir.y()) << ","
       << FormatDouble(t.shaft_dir.z()) << "\n";
  }
  return WriteTextFileAtomically(path, os.str());
}

Result<std::vector<TouchPoint>> ReadTouchesCsv(const std::string& path) {
  if (Status s = CheckInputFile(path); !s.ok()) return s;
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot be opened");
  std::string line;
  if (!std::getline(in, line)) return Status::InvalidArgument(path + ":1: empty file");
  const std::vector<std::string> header = Split(Trim(line), ',');
  std::map<std::string, int> col;
  for (size_t i = 0; i < header.size(); ++i) col[Trim(header[i])] = static_cast<int>(i);
  auto find = [&](std::initializer_list<const char*> names) {
    for (const char* n : names)
      if (col.count(n)) return col[n];
    return -1;
  };
  const int cx = find({"x_mm", "x"}), cy = find({"y_mm", "y"}), cz = find({"z_mm", "z"});
  if (cx < 0 || cy < 0 || cz < 0) {
    return Status::InvalidArgument(path + ":1: the header must name x_mm, y_mm, z_mm (or x, y, z)");
  }
  const int ct = find({"time_s"}), csd = find({"sd_mm"}), cn = find({"n_poses"}),
            cd = find({"duration_s"}), csx = find({"shaft_x"}), csy = find({"shaft_y"}),
            csz = find({"shaft_z"});
  std::vector<TouchPoint> out;
  int lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string t = Trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::vector<std::string> f = Split(t, ',');
    if (f.size() != header.size()) {
      return Status::InvalidArgument(path + ":" + std::to_string(lineno) + ": expected " +
                                     std::to_string(header.size()) + " fields, got " +
                                     std::to_string(f.size()));
    }
    auto real = [&](int c, double* v) -> Status {
      if (c < 0) return Status::Ok();
      const std::string s = Trim(f[c]);
      char* end = nullptr;
      errno = 0;
      *v = std::strtod(s.c_str(), &end);
      if (s.empty() || *end != '\0' || errno != 0 || !std::isfinite(*v)) {
        return Status::InvalidArgument(path + ":" + std::to_string(lineno) + ": field '" +
                                       Trim(header[c]) + "' is not a finite number: '" + s + "'");
      }
      return Status::Ok();
    };
    TouchPoint p;
    p.index = static_cast<int>(out.size());
    double n_poses = 1, sx = 0, sy = 0, sz = 0;
    for (auto [c, v] :
         {std::pair{cx, &p.tip_mm.x()}, std::pair{cy, &p.tip_mm.y()}, std::pair{cz, &p.tip_mm.z()},
          std::pair{ct, &p.time_s}, std::pair{csd, &p.sd_mm}, std::pair{cn, &n_poses},
          std::pair{cd, &p.duration_s}, std::pair{csx, &sx}, std::pair{csy, &sy},
          std::pair{csz, &sz}}) {
      if (Status s = real(c, v); !s.ok()) return s;
    }
    p.n_poses = static_cast<int>(n_poses);
    p.shaft_dir = Eigen::Vector3d(sx, sy, sz);
    out.push_back(p);
  }
  if (out.empty()) return Status::InvalidArgument(path + ": no points");
  return out;
}

}  // namespace ocelli
