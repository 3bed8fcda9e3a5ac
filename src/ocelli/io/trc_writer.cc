#include "ocelli/io/trc_writer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <unordered_set>

#include "ocelli/util/atomic_file.h"

namespace ocelli {

namespace {

Status WriteTrcFile(const std::string& path, const std::string& name,
                    const std::vector<TrackRow>& rows, double frame_rate_hz) {
  std::vector<int64_t> ids;
  std::unordered_set<int64_t> seen;
  std::map<int64_t, std::map<int64_t, const TrackRow*>> by_frame;  // frame -> id -> row
  for (const TrackRow& r : rows) {
    if (seen.insert(r.id).second) ids.push_back(r.id);
    by_frame[r.frame][r.id] = &r;
  }
  std::ofstream out(path);
  if (!out) return Status::IoError(name + ": cannot be opened for writing");
  const int64_t first = by_frame.empty() ? 0 : by_frame.begin()->first;
  const int64_t last = by_frame.empty() ? -1 : by_frame.rbegin()->first;
  const int64_t nframes = last - first + 1;
  out << "PathFileType\t4\t(X/Y/Z)\t" << std::filesystem::path(name).filename().string() << "\n";
  out << "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
         "\tOrigNumFrames\n";
  out << frame_rate_hz << "\t" << frame_rate_hz << "\t" << nframes << "\t" << ids.size() << "\tmm\t"
      << frame_rate_hz << "\t1\t" << nframes << "\n";
  out << "Frame#\tTime";
  for (int64_t id : ids) out << "\tM" << id << "\t\t";
  out << "\n\t";
  for (size_t k = 0; k < ids.size(); ++k) {
    out << "\tX" << k + 1 << "\tY" << k + 1 << "\tZ" << k + 1;
  }
  out << "\n\n";
  for (int64_t f = first; f <= last; ++f) {
    auto it = by_frame.find(f);
    double t = (f - first) / frame_rate_hz;
    if (it != by_frame.end() && !it->second.empty()) t = it->second.begin()->second->time_s;
    char tbuf[32];
    std::snprintf(tbuf, sizeof(tbuf), "%.6f", t);
    out << (f - first + 1) << "\t" << tbuf;
    for (int64_t id : ids) {
      const TrackRow* r = nullptr;
      if (it != by_frame.end()) {
        auto jt = it->second.find(id);
        if (jt != it->second.end()) r = jt->second;
      }
      if (r) {
        out << "\t" << FormatDouble(r->p_mm.x()) << "\t" << FormatDouble(r->p_mm.y()) << "\t"
            << FormatDouble(r->p_mm.z());
      } else {
        out << "\t\t\t";
      }
    }
    out << "\n";
  }
  out.close();
  if (!out) return Status::IoError(name + ": write failed (disk full?)");
  return Status::Ok();
}

}  // namespace

Status WriteTrc(const std::string& path, const std::vector<TrackRow>& rows, double frame_rate_hz) {
  if (!(frame_rate_hz > 0) || !std::isfinite(frame_rate_hz))
    return Status::InvalidArgument(path + ": frame rate must be positive");
  return WriteFileAtomically(
      path, [&](const std::string& tmp) { return WriteTrcFile(tmp, path, rows, frame_rate_hz); });
}

}  // namespace ocelli
