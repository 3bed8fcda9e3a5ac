// The papers' tracking experiments (Bamrungthai & Sangveraphunsiri, figures 10-18;
// Sangveraphunsiri et al., figures 9-15) as one report: a sphere, or three 50 mm apart,
// carried along the robot arm's motions (an s-curve along y, circles of 100 mm in XY, YZ
// and ZX at 0.05 rad/s, helices of 100 mm radius and 200 mm along X, Y and Z), seen by the
// papers' four cameras at their 12 frame sets/s, tracked by the whole pipeline; measured
// against true position and velocity, plotted with gnuplot.
//
// Writes into out_dir: report.md (the runs beside the papers' figures, the error table),
// errors.csv, and per run <run>.csv (time series), <run>_path.png (the 3-D path, true and
// measured), <run>_position.png and <run>_velocity.png (x, y, z over time, true solid,
// measured as points) and <run>_error.png (position and velocity error over time).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "ocelli/util/status.h"

namespace ocelli {

struct PaperTrackingOptions {
  std::string out_dir;
  double fps = 12;          // the papers' frame sets per second
  int64_t max_frames = -1;  // per run; < 0: the whole motion (tests shorten it)
  // Runs by scenario name (paper-<motion>-<n>); empty: all 14.
  std::vector<std::string> runs;
  uint64_t seed = 1;
  std::string gnuplot = "/usr/bin/gnuplot";
  std::ostream* progress = nullptr;  // a progress bar, or nothing
  // The accuracy table (Table 1) beside the runs: the true rig's, and the rig calibrated
  // from the rendered paper-board images by Zhang and by Tsai (experiment/calibrated_rig.h).
  bool accuracy_table = true;
};

// One calibration's accuracy rows: 4 cameras, then the mean over the 3- and 2-camera
// subsets (LM triangulation, mm).
struct PaperAccuracyColumn {
  std::string calibration;  // "true rig", "Zhang", "Tsai"
  double rms_px = 0;        // the calibration's reprojection RMS (0 for the true rig)
  double mean4_mm = 0, max4_mm = 0;
  double mean3_mm = 0, mean2_mm = 0;
  std::string error;  // the calibration failed: why (figures 0)
};

struct PaperRunErrors {
  std::string run;
  int markers = 0;
  int64_t frames = 0;
  double coverage = 0;  // truth samples with a measured marker within 20 mm
  double position_mean_mm = 0, position_sd_mm = 0, position_max_mm = 0;
  double velocity_mean_mm_per_s = 0, velocity_sd_mm_per_s = 0, velocity_max_mm_per_s = 0;
  int64_t id_switches = 0;
};

struct PaperTrackingReport {
  std::vector<PaperRunErrors> runs;
  std::vector<PaperAccuracyColumn> accuracy;
  nlohmann::json ToJson() const;
};

Result<PaperTrackingReport> RunPaperTrackingExperiment(const PaperTrackingOptions& options);

}  // namespace ocelli
