// The CSV files of docs/file-formats.md:
//   truth.csv       frame,time_s,marker,x_mm,y_mm,z_mm
//   tracks.csv      frame,time_s,id,x_mm,y_mm,z_mm,n_cameras,residual_px
//   detections.csv  frame,camera,u_px,v_px,radius_px,score
//   bodies.csv      frame,time_s,body,x_mm,y_mm,z_mm,qw,qx,qy,qz,rmse_mm,n_markers
//                   (and bodies_truth.csv, the simulator's, in the same columns)
// Readers check the header and every field and name file and line on error.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "ocelli/util/status.h"

namespace ocelli {

struct TruthRow {
  int64_t frame = 0;
  double time_s = 0;
  int64_t marker = 0;
  Eigen::Vector3d p_mm = Eigen::Vector3d::Zero();
};

struct TrackRow {
  int64_t frame = 0;
  double time_s = 0;
  int64_t id = 0;
  Eigen::Vector3d p_mm = Eigen::Vector3d::Zero();
  int n_cameras = 0;
  double residual_px = 0;
  // The triangulated point's standard deviation per axis (its covariance), mm.
  double sd_mm = 0;
  // The 3-D track's causal Kalman estimate (what a live run outputs) and the
  // Rauch-Tung-Striebel estimate over the whole recording: position (mm), velocity (mm/s),
  // their standard deviations per axis. Files of the older 8-column form read as zeros.
  struct Estimate {
    Eigen::Vector3d p_mm = Eigen::Vector3d::Zero();
    double sd_mm = 0;
    Eigen::Vector3d v_mm_per_s = Eigen::Vector3d::Zero();
    double v_sd_mm_per_s = 0;
  };
  Estimate filtered;
  Estimate smoothed;
};

// One rigid body in one frame set: world_from_body (translation mm, unit quaternion
// w,x,y,z), the RMS distance of its markers from the design (mm) and how many it was
// found with (0: predicted through an occlusion; in a truth file, the markers present).
struct BodyRow {
  int64_t frame = 0;
  double time_s = 0;
  std::string body;  // the body's name (no commas, quotes or spaces)
  Eigen::Vector3d p_mm = Eigen::Vector3d::Zero();
  Eigen::Vector4d q_wxyz = Eigen::Vector4d(1, 0, 0, 0);
  double rmse_mm = 0;
  int n_markers = 0;
};

struct DetectionRow {
  int64_t frame = 0;
  int64_t camera = 0;
  double u_px = 0, v_px = 0, radius_px = 0, score = 0;
};

Result<std::vector<TruthRow>> ReadTruthCsv(const std::string& path);
Result<std::vector<TrackRow>> ReadTracksCsv(const std::string& path);
Result<std::vector<DetectionRow>> ReadDetectionsCsv(const std::string& path);

Status WriteTruthCsv(const std::string& path, const std::vector<TruthRow>& rows);
Status WriteTracksCsv(const std::string& path, const std::vector<TrackRow>& rows);
// One tracks.csv line (no newline) and the header: what WriteTracksCsv writes and the
// live writer (track_files.h) appends.
std::string TrackCsvLine(const TrackRow& row);
std::string TracksCsvHeader();
Status WriteDetectionsCsv(const std::string& path, const std::vector<DetectionRow>& rows);

Result<std::vector<BodyRow>> ReadBodiesCsv(const std::string& path);
Status WriteBodiesCsv(const std::string& path, const std::vector<BodyRow>& rows);
std::string BodyCsvLine(const BodyRow& row);
std::string BodiesCsvHeader();

// Formats a double so that reading it back gives the same value (17 significant digits
// are not needed for mm; 10 decimals keep 1e-10 mm and make files diff-able).
std::string FormatDouble(double v);

}  // namespace ocelli
