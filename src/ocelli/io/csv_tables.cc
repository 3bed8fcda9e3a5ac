#include "ocelli/io/csv_tables.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "ocelli/util/atomic_file.h"
#include "ocelli/util/input_file.h"
#include "ocelli/util/limits.h"
#include "ocelli/util/string_util.h"

namespace ocelli {
namespace {

// Reads a CSV with a known header; calls parse(fields, line_number) per data row.
template <typename Row, typename Parse>
Result<std::vector<Row>> ReadTable(const std::string& path, const std::string& header,
                                   Parse parse) {
  if (Status s = CheckInputFile(path); !s.ok()) return s;
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot be opened");
  std::string line;
  if (!std::getline(in, line)) return Status::InvalidArgument(path + ": empty file");
  if (Trim(line) != header) {
    return Status::InvalidArgument(path + ":1: header must be '" + header + "', got '" +
                                   Trim(line) + "'");
  }
  const size_t ncols = Split(header, ',').size();
  std::vector<Row> rows;
  int lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string t = Trim(line);
    if (t.empty() || t[0] == '#') continue;
    std::vector<std::string> f = Split(t, ',');
    if (f.size() != ncols) {
      return Status::InvalidArgument(path + ":" + std::to_string(lineno) + ": expected " +
                                     std::to_string(ncols) + " fields, got " +
                                     std::to_string(f.size()));
    }
    Row row;
    std::string error;
    if (!parse(f, &row, &error)) {
      return Status::InvalidArgument(path + ":" + std::to_string(lineno) + ": " + error);
    }
    rows.push_back(row);
  }
  return rows;
}

bool ParseInt(const std::string& s, const char* name, int64_t* out, std::string* error) {
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0' || errno != 0) {
    *error = std::string("field '") + name + "' is not an integer: '" + s + "'";
    return false;
  }
  *out = v;
  return true;
}

// A frame number or a camera id: 0 <= v < limit.
bool ParseIndex(const std::string& s, const char* name, int64_t limit, int64_t* out,
                std::string* error) {
  if (!ParseInt(s, name, out, error)) return false;
  if (*out < 0) {
    *error = std::string("field '") + name + "' is negative: " + s;
    return false;
  }
  if (*out >= limit) {
    *error = std::string("field '") + name + "' is " + s + ", beyond the limit " +
             std::to_string(limit - 1);
    return false;
  }
  return true;
}

bool ParseReal(const std::string& s, const char* name, double* out, std::string* error) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !std::isfinite(v)) {
    *error = std::string("field '") + name + "' is not a finite number: '" + s + "'";
    return false;
  }
  *out = v;
  return true;
}

// Atomically: a failed write leaves no file, or the old one.
Status WriteLines(const std::string& path, const std::string& header,
                  const std::vector<std::string>& lines) {
  return WriteFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp);
    if (!out) return Status::IoError(path + ": cannot be opened for writing");
    out << header << "\n";
    for (const std::string& l : lines) out << l << "\n";
    out.close();
    if (!out) return Status::IoError(path + ": write failed (disk full?)");
    return Status::Ok();
  });
}

constexpr const char* kTruthHeader = "frame,time_s,marker,x_mm,y_mm,z_mm";
constexpr const char* kBodiesHeader =
    "frame,time_s,body,x_mm,y_mm,z_mm,qw,qx,qy,qz,rmse_mm,n_markers";
constexpr const char* kTracksHeaderV1 = "frame,time_s,id,x_mm,y_mm,z_mm,n_cameras,residual_px";
// The first 8 columns are those of the older form, unchanged.
constexpr const char* kTracksHeader =
    "frame,time_s,id,x_mm,y_mm,z_mm,n_cameras,residual_px,sd_mm,"
    "filtered_x_mm,filtered_y_mm,filtered_z_mm,filtered_sd_mm,"
    "filtered_vx_mm_per_s,filtered_vy_mm_per_s,filtered_vz_mm_per_s,filtered_v_sd_mm_per_s,"
    "smoothed_x_mm,smoothed_y_mm,smoothed_z_mm,smoothed_sd_mm,"
    "smoothed_vx_mm_per_s,smoothed_vy_mm_per_s,smoothed_vz_mm_per_s,smoothed_v_sd_mm_per_s";
constexpr const char* kDetectionsHeader = "frame,camera,u_px,v_px,radius_px,score";

}  // namespace

std::string FormatDouble(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.10f", v);
  // Trim trailing zeros for readability, keep at least one decimal.
  std::string s(buf);
  const size_t dot = s.find('.');
  if (dot != std::string::npos) {
    size_t last = s.find_last_not_of('0');
    if (last == dot) last++;
    s.erase(last + 1);
  }
  if (s == "-0.0") s = "0.0";
  return s;
}

Result<std::vector<TruthRow>> ReadTruthCsv(const std::string& path) {
  return ReadTable<TruthRow>(
      path, kTruthHeader, [](const std::vector<std::string>& f, TruthRow* r, std::string* e) {
        return ParseIndex(f[0], "frame", kMaxFrames, &r->frame, e) &&
               ParseReal(f[1], "time_s", &r->time_s, e) &&
               ParseInt(f[2], "marker", &r->marker, e) &&
               ParseReal(f[3], "x_mm", &r->p_mm.x(), e) &&
               ParseReal(f[4], "y_mm", &r->p_mm.y(), e) && ParseReal(f[5], "z_mm", &r->p_mm.z(), e);
      });
}

Result<std::vector<TrackRow>> ReadTracksCsv(const std::string& path) {
  std::string header;
  {
    std::ifstream in(path);
    std::getline(in, header);
  }
  const bool v1 = Trim(header) == kTracksHeaderV1;
  return ReadTable<TrackRow>(
      path, v1 ? kTracksHeaderV1 : kTracksHeader,
      [v1](const std::vector<std::string>& f, TrackRow* r, std::string* e) {
        int64_t n = 0;
        bool ok = ParseInt(f[0], "frame", &r->frame, e) &&
                  ParseReal(f[1], "time_s", &r->time_s, e) && ParseInt(f[2], "id", &r->id, e) &&
                  ParseReal(f[3], "x_mm", &r->p_mm.x(), e) &&
                  ParseReal(f[4], "y_mm", &r->p_mm.y(), e) &&
                  ParseReal(f[5], "z_mm", &r->p_mm.z(), e) && ParseInt(f[6], "n_cameras", &n, e) &&
                  ParseReal(f[7], "residual_px", &r->residual_px, e);
        r->n_cameras = static_cast<int>(n);
        if (v1 || !ok) return ok;
        ok = ParseReal(f[8], "sd_mm", &r->sd_mm, e);
        size_t i = 9;
        for (TrackRow::Estimate* est : {&r->filtered, &r->smoothed}) {
          for (int a = 0; a < 3 && ok; ++a) ok = ParseReal(f[i++], "position", &est->p_mm[a], e);
          ok = ok && ParseReal(f[i++], "position sd", &est->sd_mm, e);
          for (int a = 0; a < 3 && ok; ++a)
            ok = ParseReal(f[i++], "velocity", &est->v_mm_per_s[a], e);
          ok = ok && ParseReal(f[i++], "velocity sd", &est->v_sd_mm_per_s, e);
        }
        return ok;
      });
}

Result<std::vector<DetectionRow>> ReadDetectionsCsv(const std::string& path) {
  return ReadTable<DetectionRow>(
      path, kDetectionsHeader,
      [](const std::vector<std::string>& f, DetectionRow* r, std::string* e) {
        return ParseIndex(f[0], "frame", kMaxFrames, &r->frame, e) &&
               ParseIndex(f[1], "camera", int64_t{1} << 31, &r->camera, e) &&
               ParseReal(f[2], "u_px", &r->u_px, e) && ParseReal(f[3], "v_px", &r->v_px, e) &&
               ParseReal(f[4], "radius_px", &r->radius_px, e) &&
               ParseReal(f[5], "score", &r->score, e);
      });
}

Status WriteTruthCsv(const std::string& path, const std::vector<TruthRow>& rows) {
  std::vector<std::string> lines;
  lines.reserve(rows.size());
  for (const TruthRow& r : rows) {
    lines.push_back(std::to_string(r.frame) + "," + FormatDouble(r.time_s) + "," +
                    std::to_string(r.marker) + "," + FormatDouble(r.p_mm.x()) + "," +
                    FormatDouble(r.p_mm.y()) + "," + FormatDouble(r.p_mm.z()));
  }
  return WriteLines(path, kTruthHeader, lines);
}

std::string TracksCsvHeader() { return kTracksHeader; }

std::string TrackCsvLine(const TrackRow& r) {
  std::string l = std::to_string(r.frame) + "," + FormatDouble(r.time_s) + "," +
                  std::to_string(r.id) + "," + FormatDouble(r.p_mm.x()) + "," +
                  FormatDouble(r.p_mm.y()) + "," + FormatDouble(r.p_mm.z()) + "," +
                  std::to_string(r.n_cameras) + "," + FormatDouble(r.residual_px);
  l += "," + FormatDouble(r.sd_mm);
  for (const TrackRow::Estimate* est : {&r.filtered, &r.smoothed}) {
    for (int a = 0; a < 3; ++a) l += "," + FormatDouble(est->p_mm[a]);
    l += "," + FormatDouble(est->sd_mm);
    for (int a = 0; a < 3; ++a) l += "," + FormatDouble(est->v_mm_per_s[a]);
    l += "," + FormatDouble(est->v_sd_mm_per_s);
  }
  return l;
}

Status WriteTracksCsv(const std::string& path, const std::vector<TrackRow>& rows) {
  std::vector<std::string> lines;
  lines.reserve(rows.size());
  for (const TrackRow& r : rows) lines.push_back(TrackCsvLine(r));
  return WriteLines(path, kTracksHeader, lines);
}

Status WriteDetectionsCsv(const std::string& path, const std::vector<DetectionRow>& rows) {
  std::vector<std::string> lines;
  lines.reserve(rows.size());
  for (const DetectionRow& r : rows) {
    lines.push_back(std::to_string(r.frame) + "," + std::to_string(r.camera) + "," +
                    FormatDouble(r.u_px) + "," + FormatDouble(r.v_px) + "," +
                    FormatDouble(r.radius_px) + "," + FormatDouble(r.score));
  }
  return WriteLines(path, kDetectionsHeader, lines);
}

std::string BodiesCsvHeader() { return kBodiesHeader; }

std::string BodyCsvLine(const BodyRow& r) {
  std::string l = std::to_string(r.frame) + "," + FormatDouble(r.time_s) + "," + r.body;
  for (int a = 0; a < 3; ++a) l += "," + FormatDouble(r.p_mm[a]);
  for (int a = 0; a < 4; ++a) l += "," + FormatDouble(r.q_wxyz[a]);
  l += "," + FormatDouble(r.rmse_mm) + "," + std::to_string(r.n_markers);
  return l;
}

Status WriteBodiesCsv(const std::string& path, const std::vector<BodyRow>& rows) {
  std::vector<std::string> lines;
  lines.reserve(rows.size());
  for (const BodyRow& r : rows) lines.push_back(BodyCsvLine(r));
  return WriteLines(path, kBodiesHeader, lines);
}

Result<std::vector<BodyRow>> ReadBodiesCsv(const std::string& path) {
  return ReadTable<BodyRow>(path, kBodiesHeader,
                            [](const std::vector<std::string>& f, BodyRow* r, std::string* e) {
                              int64_t n = 0;
                              bool ok = ParseIndex(f[0], "frame", kMaxFrames, &r->frame, e) &&
                                        ParseReal(f[1], "time_s", &r->time_s, e);
                              if (ok && f[2].empty()) {
                                *e = "body: empty name";
                                return false;
                              }
                              r->body = f[2];
                              for (int a = 0; a < 3 && ok; ++a)
                                ok = ParseReal(f[3 + a], "position", &r->p_mm[a], e);
                              for (int a = 0; a < 4 && ok; ++a)
                                ok = ParseReal(f[6 + a], "quaternion", &r->q_wxyz[a], e);
                              ok = ok && ParseReal(f[10], "rmse_mm", &r->rmse_mm, e) &&
                                   ParseIndex(f[11], "n_markers", 1 << 20, &n, e);
                              r->n_markers = static_cast<int>(n);
                              return ok;
                            });
}

}  // namespace ocelli
